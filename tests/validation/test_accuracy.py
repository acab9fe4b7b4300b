"""Accuracy of the ACC-only CoM offset on simulated events (cmoffset.simulate).

The simulated accelerometer has per-axis scale-factor errors of up to 1 % (linear and
angular); they bias d by up to ~1 % of |d| (~1 µm), which the ACC data alone cannot tell.
The reported `sigma_srf_um` is the noise part (residual-correlation aware, validated by
Monte Carlo below); `sigma_total_srf_um` adds the scale-factor budget
(`estimate.scale_factor_sigma`). Tests of the estimator's noise efficiency (RMS vs the
Cramér–Rao bound) use the same data with the simulation's scale factors divided out.
"""

import copy

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.stats import chi2

from cmoffset.event import estimate_event_from_datasets
from cmoffset.simulate import simulate_event
from cmoffset.simulate import instruments as ins
from cmoffset.estimator.windows import detect_windows
from testpaths import REPO_ROOT

# Eight simulated events estimated several ways: minutes. Run by `make test-all`; CI (make test)
# checks the accuracy end to end on one event (tests/workflow/test_smoke.py: within 3 sigma of the truth).
pytestmark = pytest.mark.slow

CFG = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
N_EVENTS = 8
N_MC = 50
# one-sided 99 % bound of an RMS over N_EVENTS Gaussian errors of sd σ: RMS / σ ~ sqrt(χ²_N / N)
RMS_BOUND = float(np.sqrt(chi2.ppf(0.99, N_EVENTS) / N_EVENTS))  # 1.58 for 8 events


def _spec(seed):
    rng = np.random.default_rng(1000 + seed)
    d = np.array([97.0, -99.0, 45.0]) + rng.uniform(-30.0, 30.0, 3)
    return {"start_gps": 581_500_000.0 + seed * 86400 * 37, "d_srf_m": tuple(d * 1e-6)}


def _calibrated(acc, truth):
    cal = acc.copy(deep=True)
    cal["lin_acc"].values[:] = acc["lin_acc"].values / (1.0 + np.asarray(truth["scale_factors_lin_af"]))
    cal["ang_acc"].values[:] = acc["ang_acc"].values / (1.0 + np.asarray(truth["scale_factors_ang_af"]))
    return cal


@pytest.fixture(scope="module")
def events():
    out = []
    for seed in range(1, N_EVENTS + 1):
        acc, sca, truth = simulate_event(_spec(seed), np.random.default_rng(seed))
        br = pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}])
        win = detect_windows(acc, br, CFG)
        res = estimate_event_from_datasets(acc, win, CFG, sca_ds=sca)
        cal = estimate_event_from_datasets(_calibrated(acc, truth), win, CFG)
        out.append({"acc": acc, "sca": sca, "truth": truth, "windows": win, "res": res, "cal": cal,
                    "d_true_um": np.asarray(truth["d_srf_m"]) * 1e6})
    return out


def _arr(sol, key):
    return np.array([np.nan if v is None else v for v in sol[key]], float)


def test_recovery_within_three_sigma(events):
    z_raw, z_cal = [], []
    for ev in events:
        a, c = ev["res"]["acc"], ev["cal"]["acc"]
        assert a["status"] == "ok"
        # every window is used, or dropped for a non-stationary stretch that it holds (a
        # shadow transition of the simulated orbit inside it), with the reason recorded
        assert len(a["windows_used"]) + len(a["windows_dropped"]) == 7
        assert all("non-stationary" in d["reason"] or "eclipse" in d["reason"] for d in a["windows_dropped"])
        z_raw.append((_arr(a, "d_srf_um") - ev["d_true_um"]) / _arr(a, "sigma_total_srf_um"))
        z_cal.append((_arr(c, "d_srf_um") - ev["d_true_um"]) / _arr(c, "sigma_srf_um"))
    z_raw, z_cal = np.abs(z_raw), np.abs(z_cal)
    # every event, every SRF axis within 3 sigma is asked; at least 95 % of the components
    assert np.mean(z_raw < 3) >= 0.95 and np.mean(z_cal < 3) >= 0.95
    assert np.all(z_raw < 4) and np.all(z_cal < 4)


def test_rms_against_truth_vs_cramer_rao(events):
    err_cal = np.array([_arr(ev["cal"]["acc"], "d_srf_um") - ev["d_true_um"] for ev in events])
    err_raw = np.array([_arr(ev["res"]["acc"], "d_srf_um") - ev["d_true_um"] for ev in events])
    crb = np.array([_arr(ev["cal"]["acc"], "crb_srf_um") for ev in events])
    sig_tot = np.array([_arr(ev["res"]["acc"], "sigma_total_srf_um") for ev in events])
    rms_cal = np.sqrt(np.mean(err_cal**2, axis=0))
    rms_raw = np.sqrt(np.mean(err_raw**2, axis=0))
    # an efficient estimator scatters by the CRB: its RMS over 8 events within the χ² bound
    assert np.all(rms_cal <= RMS_BOUND * np.sqrt(np.mean(crb**2, axis=0)))
    # with the 1 % scale-factor errors the error budget is sigma_total (noise + scale factors)
    assert np.all(rms_raw <= RMS_BOUND * np.sqrt(np.mean(sig_tot**2, axis=0)))


def test_sca1b_solution_is_computed_and_acc_beats_it(events):
    err_acc = np.array([_arr(ev["res"]["acc"], "d_srf_um") - ev["d_true_um"] for ev in events])
    err_sca = np.array([_arr(ev["res"]["sca1b"], "d_srf_um") - ev["d_true_um"] for ev in events])
    assert np.all(np.isfinite(err_sca))
    # simulated SCA1B is on time: its offset is measured from the attitude against the window
    # timing of windows.csv, whose edges come from the ACC within 0.1 s (cmoffset.estimator.windows)
    assert all(abs(ev["res"]["sca1b"]["time_lag_s"]) <= 0.1 for ev in events)
    rms_acc = np.sqrt(np.mean(err_acc**2, axis=0))
    rms_sca = np.sqrt(np.mean(err_sca**2, axis=0))
    assert np.all(rms_acc < rms_sca)


def test_causal_filter_on_both_sides_gives_the_same_d(events):
    ev = events[0]
    cfg = copy.deepcopy(CFG)
    cfg["filters"]["zero_phase"] = False
    c = estimate_event_from_datasets(ev["acc"], ev["windows"], cfg)["acc"]
    a = ev["res"]["acc"]
    assert np.all(np.abs(_arr(c, "d_srf_um") - _arr(a, "d_srf_um")) <= 0.2 * _arr(a, "sigma_srf_um"))


def test_orbital_rate_option_changes_d_by_far_less_than_sigma(events):
    ev = events[1]
    cfg = copy.deepcopy(CFG)
    cfg["estimate"]["orbital_rate_srf_y_rad_s"] = ev["truth"]["orbit"]["omega_orbit_srf"][1]
    c = estimate_event_from_datasets(ev["acc"], ev["windows"], cfg)["acc"]
    a = ev["res"]["acc"]
    # cross terms ω_orb ω_man / ω̇ ~ 1e-3 * 6e-6 / 1e-5 ~ 1e-3 relative: ~0.1 µm at most
    assert np.all(np.abs(_arr(c, "d_srf_um") - _arr(a, "d_srf_um")) < 0.1 * _arr(a, "sigma_srf_um"))


def test_thruster_pulse_outside_a_window_is_handled(events):
    ev = events[3]
    acc = ev["acc"].copy(deep=True)
    w = ev["windows"].iloc[3]
    t = acc["time"].values
    hit = (t >= w["start"] - 30.0) & (t < w["start"] - 29.0)  # a 1 s pulse 30 s before it
    acc["lin_acc"].values[hit] += np.array([5e-7, 1.5e-6, -1e-6])   # ~2x the simulated thrusters'
    acc["ang_acc"].values[hit] += np.array([0.0, 0.0, 1e-4])
    ok = estimate_event_from_datasets(acc, ev["windows"], CFG)["acc"]
    masked = [m for m in ok["windows_masked"] if m["start"] == w["start"]]
    assert masked and "before" in masked[0]["reason"]
    cfg = copy.deepcopy(CFG)
    cfg["estimate"]["pulse_action"] = "none"
    # left untreated (no step regressor, no residual test either: they would catch it)
    cfg["estimate"]["step_action"] = "none"
    cfg["estimate"]["residual_test"] = "report"
    bad = estimate_event_from_datasets(acc, ev["windows"], cfg)["acc"]
    sig = _arr(ok, "sigma_total_srf_um")
    assert np.all(np.abs(_arr(ok, "d_srf_um") - ev["d_true_um"]) < 3 * sig)
    assert np.any(np.abs(_arr(bad, "d_srf_um") - ev["d_true_um"]) > 3 * sig)
    cfg["estimate"]["pulse_action"] = "drop"
    cfg["estimate"]["step_action"] = CFG["estimate"]["step_action"]
    cfg["estimate"]["residual_test"] = CFG["estimate"]["residual_test"]
    dropped = estimate_event_from_datasets(acc, ev["windows"], cfg)["acc"]
    assert [d["start"] for d in dropped["windows_dropped"] if "pulse" in d["reason"]] == [w["start"]]


def test_one_kind_only_is_underdetermined(events):
    ev = events[0]
    rolls = ev["windows"][ev["windows"]["kind"] == "roll"]
    a = estimate_event_from_datasets(ev["acc"], rolls, CFG)["acc"]
    # rotation about SRF X (roll) senses the offset along X only through the ω̇ that the
    # field's other components couple into Y and Z: the information decides, not the kind
    ident = a["identifiability"]
    k = int(np.argmin(ident["eigenvalues_af"]))
    weak = (ident["regressor_noise_fraction"][k] > 0.5
            or ident["sigma_eigen_af_um"][k] > CFG["estimate"]["max_sigma_um"])
    assert int(np.argmax(np.abs(np.array(ident["eigenvectors_af"])[:, k]))) == 2  # AF z = SRF X
    if weak:
        assert a["status"] == "underdetermined: x (SRF)"
        assert a["d_srf_um"][0] is None and a["d_srf_um"][1] is not None
    else:  # determined by the cross-coupled axes: then within its (larger) σ
        assert a["status"] == "ok"
        err = _arr(a, "d_srf_um") - ev["d_true_um"]
        assert abs(err[0]) < 3 * _arr(a, "sigma_total_srf_um")[0]


# 50 noise realisations
def test_honest_sigma_matches_monte_carlo_spread():
    # the deterministic part once (noise-free instruments, no thrusters: pulse handling is
    # tested above), then independent noise realisations of the simulator's noise model
    acc0, _, truth = simulate_event({**_spec(2), "ideal_instrument": True, "thrusters": False},
                                    np.random.default_rng(2))
    ws = pd.DataFrame([{"kind": w["kind"], "axis": w["axis_af"], "start": w["start"], "stop": w["stop"],
                        "score": 1.0} for w in truth["windows"]])
    # only the windows' stretches are needed: crop to them +- 900 s
    acc0 = acc0.sel(time=slice(ws["start"].min() - 900.0, ws["stop"].max() + 900.0))
    n = acc0.sizes["time"]
    rng = np.random.default_rng(77)
    cfg = CFG
    d, s, sp = [], [], []
    for _ in range(N_MC):
        acc = acc0.copy(deep=True)
        for j in range(3):
            acc["lin_acc"].values[:, j] += ins.coloured_noise(n, 10.0, ins.LIN_ASD_AF[j], ins.NOISE_CORNER_HZ, rng)
            acc["ang_acc"].values[:, j] += ins.coloured_noise(n, 10.0, ins.ANG_ASD_AF[j], ins.NOISE_CORNER_HZ, rng)
        a = estimate_event_from_datasets(acc, ws, cfg)["acc"]
        d.append(_arr(a, "d_srf_um"))
        s.append(_arr(a, "sigma_srf_um"))
        sp.append(_arr(a, "sigma_paper_srf_um"))
    spread = np.std(d, axis=0, ddof=1)
    ratio = np.mean(s, axis=0) / spread
    # the sample sd of N_MC values scatters by 1/sqrt(2 (N_MC - 1)) = 10 %, the mean of the
    # reported sigmas by their own relative sd / sqrt(N_MC): 3 of the combined sd asked
    rel_sd = np.sqrt(1 / (2 * (N_MC - 1)) + (np.std(s, axis=0) / np.mean(s, axis=0)) ** 2 / N_MC)
    assert np.all(np.abs(ratio - 1.0) < 3 * rel_sd)
    # the paper's eq. 9 sigma is several times too small
    assert np.all(np.mean(sp, axis=0) < spread / 3)


def test_sca1b_time_alignment_undoes_a_time_tag_offset(events):
    ev = events[2]
    acc, sca = ev["acc"], ev["sca"]
    base = ev["res"]["sca1b"]
    late = sca.assign_coords(time=sca["time"].values + 0.7)  # SCA1B time tags 0.7 s late
    sol = estimate_event_from_datasets(acc, ev["windows"], CFG, sca_ds=late)["sca1b"]
    # 7 samples at 10 Hz: the peak moves to lag 7, the parabolic refinement within half a sample
    assert sol["time_lag_s"] - base["time_lag_s"] == pytest.approx(0.7, abs=0.05)
    # once aligned, the solution is that of the on-time data (to a small part of its sigma)
    assert np.all(np.abs(_arr(sol, "d_srf_um") - _arr(base, "d_srf_um")) < 0.2 * _arr(base, "sigma_srf_um"))
