"""Mission-level calibration of the ACC angular channels and the torquer-locked coupling
(cmoffset.mission.calibration and its parts), on the project's simulator and on pure arrays.

Simulated events are short (pad 300 s, the compact plan) and few: 6 with an injected angular
calibration error K (scales +3 / -3 / +2 %, misalignment |θ| = 1.3 mrad), 4 without. The
linear scale factors are set to zero in both, so that the only instrument error is the one
under test (the linear scales are outside what SCA1B can calibrate; their budget is in σ).
"""

import json

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.stats import chi2

from cmoffset.mission import calibration as cal
from cmoffset.mission import angular_scale as ang
from cmoffset.mission import calibrated_offset as cof
from cmoffset.mission import coupling as cpl
from cmoffset.mission import dipole as dip
from cmoffset.mission import event_design as evd
from cmoffset.estimator import filters as flt
from cmoffset.event import estimate_event_from_datasets
from cmoffset.estimator.prepare import prepare_event
from cmoffset.frames import srf_from_af_matrix
from cmoffset.simulate import simulate_event
from cmoffset.simulate.event import angular_gain_matrix, dipole_srf
from cmoffset.estimator.windows import detect_windows
from testpaths import REPO_ROOT

# ten simulated events and Monte Carlo draws: minutes; run by `make test-all`, not by `make test` (CI)
pytestmark = pytest.mark.slow

CFG = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
# K is injected at 3 %, five times the ACC scale budget (estimate.scale_factor_sigma): these tests are of
# the measured K and of acc_cal with it (mission.k_prior weak); its weighting against the budget, which
# would hold a poorly measured scale within the budget it does not meet here: test_budget_weighting.py
CFG["mission"]["k_prior"] = "weak"
T0 = 581_500_000.0
ANG_SCALE = (0.03, -0.03, 0.02)
ANG_MISALIGN_RAD = (1.0e-3, -0.5e-3, 0.7e-3)
N_K, N_CLEAN = 6, 4
# one-sided 99 % bound of an RMS over N Gaussian errors of sd σ: RMS/σ ~ sqrt(χ²_N / N);
# for N = 6 it is 1.67 (the "1.5 x CRB" acceptance bound is this for N ~ 10)
RMS_BOUND = float(np.sqrt(chi2.ppf(0.99, N_K) / N_K))


def _event(seed: int, inject: bool) -> dict:
    rng = np.random.default_rng(1000 + seed)
    d = np.array([97.0, -99.0, 45.0]) + rng.uniform(-30.0, 30.0, 3)
    spec = {"start_gps": T0 + seed * 86400 * 37, "d_srf_m": tuple(d * 1e-6), "pad_s": 300.0,
            "lin_scale_af": (0.0, 0.0, 0.0),
            "ang_scale_af": ANG_SCALE if inject else (0.0, 0.0, 0.0),
            "ang_misalign_af_rad": ANG_MISALIGN_RAD if inject else (0.0, 0.0, 0.0)}
    acc, sca, truth = simulate_event(spec, np.random.default_rng(seed))
    win = detect_windows(acc, pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}]), CFG)
    est = estimate_event_from_datasets(acc, win, CFG, sca_ds=sca)
    return {"filtered": prepare_event(acc, win, CFG), "estimate": est, "truth": truth,
            "time_all": acc["time"].values}


@pytest.fixture(scope="module")
def k_events():
    return [_event(s, True) for s in range(1, N_K + 1)]


@pytest.fixture(scope="module")
def clean_events():
    return [_event(s, False) for s in range(11, 11 + N_CLEAN)]


def _mission(events):
    return cal.calibrate_mission([(e["filtered"], e["estimate"]) for e in events], CFG)


def _arr(v):
    return np.array([np.nan if x is None else x for x in v], float)


# --- K ------------------------------------------------------------------------------------------


def test_injected_K_recovered_within_its_sigma(k_events):
    res = _mission(k_events)
    c = res["calibration"]
    K_true = angular_gain_matrix(ANG_SCALE, ANG_MISALIGN_RAD)
    assert np.allclose(k_events[0]["truth"]["ang_gain_matrix_af"], K_true)
    z = (c["K"] - K_true) / c["sigma_K"]
    # nine entries: each within 3 σ (the 1 - 0.27 % two-sided Gaussian quantile; 9 tries)
    assert np.all(np.abs(z) < 3.0), z
    # the roll (AF z = SRF X) and pitch (AF x = SRF Y) scales have SCA1B SNR of tens per
    # window: the data, not the prior, must determine them
    assert c["determined"][0, 0] and c["determined"][2, 2]
    assert c["n_windows"] >= 2 * N_K and c["dof"] > 0


def test_acc_cal_removes_the_bias_of_K(k_events):
    res = _mission(k_events)
    K_true = angular_gain_matrix(ANG_SCALE, ANG_MISALIGN_RAD)
    exact = {"K": K_true, "cov_k": np.zeros((9, 9))}
    err_acc, err_cal, err_exact, crb, sig_cal, z = [], [], [], [], [], []
    for e in k_events:
        d_true = np.asarray(e["truth"]["d_srf_m"]) * 1e6
        a = e["estimate"]["acc"]
        s = res["solutions"][e["estimate"]["event_id"]]
        err_acc.append(_arr(a["d_srf_um"]) - d_true)
        err_cal.append(np.asarray(s["d_srf_um"]) - d_true)
        err_exact.append(np.asarray(cof.calibrated_offset(e["filtered"], e["estimate"], exact, CFG)["d_srf_um"]) - d_true)
        crb.append(_arr(a["crb_srf_um"]))
        sig_cal.append(np.asarray(s["sigma_calibration_srf_um"]))
        z.append(err_cal[-1] / np.asarray(s["sigma_srf_um"]))

    def rms(v):
        return np.sqrt(np.mean(np.square(v), axis=0))

    # with the exact K the correction leaves an efficient estimate: RMS over 6 events within
    # the χ² bound of the CRB (the brief's 1.5 x CRB)
    assert np.all(rms(err_exact) <= RMS_BOUND * rms(crb)), (rms(err_exact), rms(crb))
    # with the estimated K its own error is one draw common to all events (a systematic of
    # sd σ_cal, from 12 roll and ~12 pitch windows here): the bound adds it to the CRB
    assert np.all(rms(err_cal) <= RMS_BOUND * np.sqrt(rms(crb) ** 2 + rms(sig_cal) ** 2)), (rms(err_cal), rms(crb))
    # the error was there: about (K - I) d ~ 3 % of |d_y| ~ 3 µm on SRF y, six CRBs
    assert rms(err_acc)[1] > RMS_BOUND * rms(crb)[1]
    # and the reported σ (noise + linear scale budget + K's uncertainty) covers every component
    assert np.all(np.abs(z) < 3.0)


@pytest.fixture(scope="module")
def k_events_12(k_events):
    """k_events and six more of the same mission (K injected)."""
    return k_events + [_event(s, True) for s in range(N_K + 1, 2 * N_K + 1)]


def test_acc_cal_with_the_estimated_K_of_twelve_events_meets_the_crb_bound(k_events_12):
    # the acceptance criterion with K estimated from the events themselves: RMS vs truth <= 1.5 x CRB;
    # 1.48 = sqrt(chi2_99%(12) / 12), the bound of an RMS over 12 efficient errors. K's own error is
    # one draw common to all events (sd sigma_cal, 0.4-0.6 CRB from 12 events' windows, measured),
    # inside that margin; from 6 events (sigma_cal ~ CRB on SRF Y) the criterion needs the exact K
    n = len(k_events_12)
    bound = float(np.sqrt(chi2.ppf(0.99, n) / n))
    res = _mission(k_events_12)
    err, crb = [], []
    for e in k_events_12:
        d_true = np.asarray(e["truth"]["d_srf_m"]) * 1e6
        err.append(np.asarray(res["solutions"][e["estimate"]["event_id"]]["d_srf_um"]) - d_true)
        crb.append(_arr(e["estimate"]["acc"]["crb_srf_um"]))
    rms_err, rms_crb = np.sqrt(np.mean(np.square(err), axis=0)), np.sqrt(np.mean(np.square(crb), axis=0))
    assert np.all(rms_err <= bound * rms_crb), (rms_err, rms_crb)


def test_without_injected_error_acc_cal_is_no_worse_than_acc(clean_events):
    res = _mission(clean_events)
    c = res["calibration"]
    assert np.all(np.abs(c["K"] - np.eye(3)) < 3.0 * c["sigma_K"])
    for e in clean_events:
        d_true = np.asarray(e["truth"]["d_srf_m"]) * 1e6
        a = e["estimate"]["acc"]
        s = res["solutions"][e["estimate"]["event_id"]]
        # the change is the calibration's uncertainty, nothing else
        shift = np.asarray(s["d_srf_um"]) - _arr(a["d_srf_um"])
        assert np.all(np.abs(shift) <= 3.0 * np.asarray(s["sigma_calibration_srf_um"]))
        err_cal = np.abs(np.asarray(s["d_srf_um"]) - d_true)
        err_acc = np.abs(_arr(a["d_srf_um"]) - d_true)
        assert np.all(err_cal <= err_acc + 3.0 * np.asarray(s["sigma_calibration_srf_um"]))


# --- the coupling -------------------------------------------------------------------------------


def _coupling_blocks(events, C):
    """Per event the joint-adjustment data with a coupling C m(t) added to the filtered linear
    channels (linear filter: F(a + C m) = F(a) + C F(m), exactly what the simulator's
    coupling option adds before the cascade) and the angular channels calibrated by the
    true K (the coupling is tested alone). m(t): the simulator's own dipole (the MAG1B
    torquer currents times their gain)."""
    fc = flt.filter_config(CFG)
    sos = flt.butterworth_cascade(fc["cascade"], 10.0)
    R = srf_from_af_matrix(CFG.get("af_to_srf"))
    Kinv = np.linalg.inv(angular_gain_matrix(ANG_SCALE, ANG_MISALIGN_RAD))
    out = []
    for e in events:
        tr = e["truth"]
        t_all = e["time_all"]
        m = dipole_srf(t_all, tr["windows"], 27.5, 12.0, tr["mtq_rise_s"])
        m_f_all = flt.filter_segments(m, [slice(0, t_all.size)], sos, fc["detrend"], True)
        f = e["filtered"]
        t = f["time"].values
        i = np.searchsorted(t_all, t)
        assert np.allclose(t_all[i], t)
        m_f = m_f_all[i]
        used = f["used"].values.astype(bool)
        win = f["window"].values
        idx = [int(np.argmin(np.abs(f.attrs["windows_start"] - w["start"])))
               for w in e["estimate"]["acc"]["windows_used"]]
        sel = used & np.isin(win, idx)
        lin = f["lin_acc_filtered"].values[sel] + m_f[sel] @ C.T @ R
        wd = f["ang_acc_filtered"].values[sel] @ Kinv.T
        out.append({"A": evd.angular_design_matrix(wd), "l": lin, "m_f": m_f[sel], "window": win[sel]})
    return out, R


def test_coupling_recovered_where_identifiable_and_flagged_where_not(k_events):
    # 2e-12 m/s² per A m² (the simulator test's value): 5.5e-11 m/s² at 27.5 A m², about
    # 5 µm of d on a 1e-5 rad/s² roll
    C = np.array([[0.0, 2e-12, 0.0], [0.0, 0.0, 0.0], [1e-12, 0.0, 0.0]])
    blocks, R = _coupling_blocks(k_events, C)
    # prior sd 1e-12 (2.75e-11 m/s² at full dipole, ~2.5 µm of d on a roll): "small"
    prior = 1e-12
    res = cpl.coupling_adjustment(blocks, CFG["estimate"]["weights_af"], R, prior_sigma=prior)
    det = res["determined"]
    z = (res["C"] - C) / res["sigma_C"]
    # into SRF X and Z (the sensitive AF z and y channels) the coupling is identifiable from
    # six events; into SRF Y (AF x: 10x the noise, weight 1/100) not all of it
    assert det[0].all() and det[2].all(), (res["sigma_C"], res["schur_eigenvalues_rel_prior"])
    assert not det[1].all()
    assert np.all(np.abs(z[det]) < 3.0), z
    # the flagged entries stay at the prior (C = 0 there) within their σ
    assert np.all(np.abs(res["C"][~det]) < 3.0 * res["sigma_C"][~det])
    # the offsets of the joint adjustment stay within 3σ of the truth
    for e, d, s in zip(k_events, res["d_af_m"], res["sigma_d_af_m"]):
        d_true_af = np.asarray(e["truth"]["d_af_m"])
        assert np.all(np.abs(d - d_true_af) < 3.0 * s)


# --- the coupling wired into acc_cal (the mission's adjustment of the workflow) ------------------

# the coupling of the test above, injected by the simulator into the linear channels of every event
C_INJECTED = ((0.0, 2e-12, 0.0), (0.0, 0.0, 0.0), (1e-12, 0.0, 0.0))


def _simulated_mag1b(e: dict):
    """The event's MAG1B torquer currents as the simulated mission writes them (1 Hz)."""
    from cmoffset.simulate.mission import _mag1b_dataset

    tr, t_all = e["truth"], e["time_all"]
    m = dipole_srf(t_all, tr["windows"], 27.5, 12.0, tr["mtq_rise_s"])
    signals = {"time": t_all, "m_srf": m, "b_srf_T": np.zeros_like(m)}
    return _mag1b_dataset({"signals": signals}, np.random.default_rng(0))


def _truth_filtered_dipole(e: dict) -> np.ndarray:
    """The simulator's own dipole through the cascade over the whole simulated stretch, on the
    filtered.nc grid (the reference of the regressor)."""
    fc = flt.filter_config(CFG)
    sos = flt.butterworth_cascade(fc["cascade"], 10.0)
    tr, t_all = e["truth"], e["time_all"]
    m = dipole_srf(t_all, tr["windows"], 27.5, 12.0, tr["mtq_rise_s"])
    m_f = flt.filter_segments(m, [slice(0, t_all.size)], sos, fc["detrend"], True)
    i = np.searchsorted(t_all, e["filtered"]["time"].values)
    assert np.allclose(t_all[i], e["filtered"]["time"].values)
    return m_f[i]


def _with_filtered_dipole(e: dict) -> dict:
    """filtered.nc with the coupling's regressor (dipole.DIPOLE_VARIABLE) from the event's
    MAG1B torquer currents on the ACC square wave (dipole.filtered_dipole)."""
    e["filtered"] = dip.filtered_dipole(e["filtered"], _simulated_mag1b(e), CFG)
    return e


def test_the_dipole_regressor_from_mag1b_on_the_acc_square_wave(k_events):
    e = k_events[0]
    f = dip.filtered_dipole(e["filtered"], _simulated_mag1b(e), CFG)
    got = f[dip.DIPOLE_VARIABLE].values
    ref = _truth_filtered_dipole(e)
    used = f["used"].values.astype(bool)
    # the ACC windows' edges are within 0.1 s of the truth (windows.py, the simulated mission)
    truth_starts = np.array([w["start"] for w in e["truth"]["windows"]])
    delta = np.max(np.abs(f.attrs["windows_start"][:, None] - truth_starts[None, :]).min(axis=1))
    assert delta <= 0.1
    # an edge off by δ: amplitude low by 2δ/(T/2) (cal-4), and the 83 mHz fundamental shifted by
    # 2π δ/T; relative in-window RMS error at most their sum at δ = 0.1 s (8.5 %)
    T, d = 12.0, 0.1
    rel = np.sqrt(np.mean(np.sum((got[used] - ref[used]) ** 2, axis=1)) / np.mean(np.sum(ref[used] ** 2, axis=1)))
    assert rel <= 2 * d / (T / 2) + 2 * np.pi * d / T, rel


@pytest.fixture(scope="module")
def coupling_events():
    """Six events with the K of k_events and the coupling C_INJECTED."""
    out = []
    for s in range(21, 21 + N_K):
        rng = np.random.default_rng(1000 + s)
        d = np.array([97.0, -99.0, 45.0]) + rng.uniform(-30.0, 30.0, 3)
        spec = {"start_gps": T0 + s * 86400 * 37, "d_srf_m": tuple(d * 1e-6), "pad_s": 300.0,
                "lin_scale_af": (0.0, 0.0, 0.0), "ang_scale_af": ANG_SCALE, "ang_misalign_af_rad": ANG_MISALIGN_RAD,
                "coupling_m_s2_per_Am2": C_INJECTED}
        acc, sca, truth = simulate_event(spec, np.random.default_rng(s))
        win = detect_windows(acc, pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}]), CFG)
        est = estimate_event_from_datasets(acc, win, CFG, sca_ds=sca)
        out.append(_with_filtered_dipole({"filtered": prepare_event(acc, win, CFG), "estimate": est, "truth": truth,
                                          "time_all": acc["time"].values}))
    return out


def test_acc_cal_removes_an_injected_coupling_where_identifiable(coupling_events):
    res = _mission(coupling_events)
    cp = res["coupling"]
    assert cp is not None and len(cp["event_ids"]) == N_K
    C = np.array(C_INJECTED)
    det = cp["determined"]
    z = (cp["C"] - C) / cp["sigma_C"]
    # which entries six events identify depends on their geometry (B turning from window to
    # window): some into SRF X or Z (the sensitive AF channels) must be, and are recovered within
    # 3σ there; the others stay at the prior (0) and the injected value lies within 3 prior σ
    # (2e-12 = 2σ), which acc_cal's σ carries
    assert det[[0, 2]].any(), cp["schur_eigenvalues_rel_prior"]
    assert np.all(np.abs(z[det]) < 3.0), z
    assert np.all(np.abs(cp["C"][~det] - C[~det]) < 3.0 * cp["sigma_C"][~det])
    err_acc, err_cal, bound, zs = [], [], [], []
    for e in coupling_events:
        d_true = np.asarray(e["truth"]["d_srf_m"]) * 1e6
        a = e["estimate"]["acc"]
        s = res["solutions"][e["estimate"]["event_id"]]
        err_acc.append(_arr(a["d_srf_um"]) - d_true)
        err_cal.append(np.asarray(s["d_srf_um"]) - d_true)
        # the CRB, and the calibration's own errors (K, C: one draw common to all events)
        bound.append(np.sqrt(_arr(a["crb_srf_um"]) ** 2 + np.square(s["sigma_calibration_srf_um"])
                             + np.square(s["sigma_coupling_srf_um"])))
        zs.append(err_cal[-1] / np.asarray(s["sigma_srf_um"]))

    def rms(v):
        return np.sqrt(np.mean(np.square(v), axis=0))

    # acc_cal: RMS over the six events within the χ² bound (RMS_BOUND, the 1.5) of CRB ⊕ σ_cal
    assert np.all(rms(err_cal) <= RMS_BOUND * rms(bound)), (rms(err_cal), rms(bound))
    # its σ (noise, linear scales, K, C) covers every component
    assert np.all(np.abs(zs) < 3.0), np.array(zs)
    # the injected errors were there in acc: beyond the bound on SRF X or Z (C: ~5 µm on a roll)
    assert np.any(rms(err_acc)[[0, 2]] > RMS_BOUND * rms(bound)[[0, 2]]), (rms(err_acc), rms(bound))


def test_without_the_dipole_in_filtered_nc_there_is_no_coupling_term(k_events):
    # k_events' filtered.nc hold no dipole: acc_cal as before, the coupling not estimated
    res = _mission(k_events)
    assert res["coupling"] is None
    s = next(iter(res["solutions"].values()))
    assert s["sigma_coupling_srf_um"] == [0.0, 0.0, 0.0] and s["coupling_shift_srf_um"] == [0.0, 0.0, 0.0]


# --- pure arrays --------------------------------------------------------------------------------


def _synthetic_pairs(rng, K, n_windows=40, snr=(8.0, 40.0)):
    """Windows like the simulator's: one dominant axis per window (|y| ~ 1e-5 rad/s²), off-axis
    parts of a few per cent; y noise from the SCA1B SNR, β noise 100 times smaller."""
    pairs = []
    for w in range(n_windows):
        main = w % 3
        y_true = rng.normal(0.0, 0.05e-5, 3)
        y_true[main] = rng.choice([-1.0, 1.0]) * rng.uniform(0.5e-5, 1.5e-5)
        sd_y = abs(y_true[main]) / rng.uniform(*snr) * np.ones(3)
        sd_b = sd_y / 100.0
        y = y_true + rng.normal(0.0, sd_y)
        beta = K @ y_true + rng.normal(0.0, sd_b)
        pairs.append({"beta_af": beta, "var_beta_af": sd_b**2, "y_af": y, "var_y_af": sd_y**2,
                      "snr_sca": float(np.max(np.abs(y) / sd_y)),
                      "snr_sca_expected": ang.sca_snr_expected(beta, sd_y**2), "kind": "x"})
    return pairs


def test_calibration_estimator_unbiased_and_its_sigma_honest():
    K = angular_gain_matrix(ANG_SCALE, ANG_MISALIGN_RAD)
    rng = np.random.default_rng(3)
    n_mc = 200
    est, sig = [], []
    for _ in range(n_mc):
        c = ang.angular_calibration(_synthetic_pairs(rng, K), min_sca_snr=0.0, scale_sigma=1.0,
                                    misalign_sigma_rad=1.0)
        est.append(c["K"].ravel())
        sig.append(c["sigma_K"].ravel())
    est, sig = np.array(est), np.array(sig)
    sd = est.std(axis=0, ddof=1)
    # unbiased: the mean within 3 standard errors (the errors-in-variables attenuation at
    # SNR 8-40 would be 1/SNR² ~ 0.1-1.5 %, up to ten standard errors)
    assert np.all(np.abs(est.mean(axis=0) - K.ravel()) < 3.0 * sd / np.sqrt(n_mc))
    # σ honest: the scatter over the draws / the mean formal σ within 3 sampling sd of 1
    # (a sd from n draws scatters by 1/sqrt(2 (n - 1)))
    assert np.all(np.abs(sd / sig.mean(axis=0) - 1.0) < 3.0 / np.sqrt(2 * (n_mc - 1)))


def test_uncorrected_normal_equations_would_be_attenuated():
    # the reason for the errors-in-variables correction, measured: N (not N_c) shrinks K
    K = np.eye(3)
    rng = np.random.default_rng(4)
    att = []
    for _ in range(100):
        p = _synthetic_pairs(rng, K, snr=(5.0, 6.0))
        b = np.array([q["beta_af"] for q in p]), np.array([q["var_beta_af"] for q in p])
        y = np.array([q["y_af"] for q in p]), np.array([q["var_y_af"] for q in p])
        Nc, rhs, N = ang.angular_calibration_normal_equations(b[0], b[1], y[0], y[1], K)
        att.append(np.diag(np.linalg.solve(N, rhs).reshape(3, 3)))
    # E[K̂_aa] ≈ 1 / (1 + 1/SNR²) = 0.97 at SNR 5.5: far below 1 against its standard error
    m = np.mean(att)
    assert m < 1.0 - 5.0 * np.std(att) / np.sqrt(np.size(att))


def test_trim_scale_ratio():
    r, s = cal.trim_scale_ratio(-20.6, 1.0, -20.0)
    assert r == pytest.approx(1.03) and s == pytest.approx(0.05)
    tab = pd.DataFrame({"axis": ["X", "X"], "estimated_um": [-20.6, 10.3], "sigma_um": [1.0, 1.0],
                        "commanded_interval_um": [-20.0, 10.0]})
    df, summary = cal.trim_scale_check(tab)
    # inverse-variance mean of 1.03 (σ 0.05) and 1.03 (σ 0.1)
    assert summary["X"]["ratio"] == pytest.approx(1.03)
    assert summary["X"]["sigma"] == pytest.approx(1.0 / np.sqrt(1 / 0.05**2 + 1 / 0.1**2))


# --- the aggregate's reading of the per-event results -------------------------------------------


def test_acc_cal_rows_from_the_per_event_results(k_events, tmp_path):
    from cmoffset.mission import aggregate as agg
    from cmoffset.mission import timeseries as ts
    from cmoffset.event import write_estimate_json
    from cmoffset.atomic import write_netcdf_atomic
    from cmoffset.timeutil import gps_to_iso

    rows = []
    for e in k_events:
        eid = e["estimate"]["event_id"]
        d = tmp_path / "events" / eid
        d.mkdir(parents=True)
        write_netcdf_atomic(e["filtered"], d / "filtered.nc")
        write_estimate_json(d / "estimate.json", e["estimate"])
        rows.append({"event_id": eid, "satellite": "C", "start_gps": e["truth"]["start"],
                     "stop_gps": e["truth"]["stop"], "start": gps_to_iso(e["truth"]["start"]),
                     "stop": gps_to_iso(e["truth"]["stop"])})
    index = pd.DataFrame(rows)
    cm = agg.cm_offsets_table(index, tmp_path)
    out, info = cal.acc_cal_rows(index, tmp_path, cm, CFG)
    sub = out[out["method"] == "acc_cal"]
    assert len(sub) == N_K and list(out.columns) == agg.CM_COLUMNS
    # the same numbers as the in-memory calibration (the files round-trip exactly)
    mem = _mission(k_events)["solutions"]
    for _, r in sub.iterrows():
        assert np.allclose(r[["x_um", "y_um", "z_um"]].to_numpy(float), mem[r["event_id"]]["d_srf_um"], rtol=1e-12)
    series, sinfo = ts.cm_timeseries_table(out, None, CFG)
    assert sinfo["C"]["method"] == "acc_cal" and sinfo["C"]["n_events"] == N_K
    assert list(series.columns) == ts.TS_COLUMNS and np.all(np.isfinite(series[["x_um", "sigma_x_um"]]))
    assert cal.calibration_summary_lines(info)[0].startswith("GRACE-FO C: angular calibration K")


def test_acc_cal_rows_take_the_coupling_regressor_from_the_events_mag1b(coupling_events, tmp_path):
    """The workflow's path: filtered.nc without the dipole, the event's MAG1B file listed in its
    inputs.json (as the fetch step records it); the aggregate builds the regressor itself."""
    from cmoffset.mission import aggregate as agg
    from cmoffset.atomic import write_netcdf_atomic
    from cmoffset.event import write_estimate_json
    from cmoffset.identity import file_identity
    from cmoffset.simulate.level1 import write_mag1b
    from cmoffset.timeutil import gps_to_iso

    rows = []
    for e in coupling_events:
        eid = e["estimate"]["event_id"]
        d = tmp_path / "events" / eid
        d.mkdir(parents=True)
        write_netcdf_atomic(e["filtered"].drop_vars(dip.DIPOLE_VARIABLE), d / "filtered.nc")
        write_estimate_json(d / "estimate.json", e["estimate"])
        mag = write_mag1b(d / "MAG1B.txt", _simulated_mag1b(e), satellite="C")
        (d / "inputs.json").write_text(json.dumps({"files": {"MAG1B": [str(mag)]},
                                                   "identities": {"MAG1B": [file_identity(mag)]}}))
        rows.append({"event_id": eid, "satellite": "C", "start_gps": e["truth"]["start"],
                     "stop_gps": e["truth"]["stop"], "start": gps_to_iso(e["truth"]["start"]),
                     "stop": gps_to_iso(e["truth"]["stop"])})
    index = pd.DataFrame(rows)
    out, info = cal.acc_cal_rows(index, tmp_path, agg.cm_offsets_table(index, tmp_path), CFG)
    assert info["C"]["coupling"] is not None and len(info["C"]["coupling"]["event_ids"]) == N_K
    # the same numbers as the in-memory adjustment: MAG1B currents are written with 16
    # significant digits (e15), so only float rounding separates the two
    mem = _mission(coupling_events)["solutions"]
    for _, r in out[out["method"] == "acc_cal"].iterrows():
        assert np.allclose(r[["x_um", "y_um", "z_um"]].to_numpy(float), mem[r["event_id"]]["d_srf_um"], rtol=1e-9)
    assert any("torquer coupling C" in line for line in cal.calibration_summary_lines(info))
    # a MAG1B file whose bytes changed since the fetch step recorded them is refused, by name
    from cmoffset.errors import Level1ChangedError

    with open(mag, "a") as fh:
        fh.write("\n")
    with pytest.raises(Level1ChangedError, match=mag.name):
        cal.acc_cal_rows(index, tmp_path, agg.cm_offsets_table(index, tmp_path), CFG)
