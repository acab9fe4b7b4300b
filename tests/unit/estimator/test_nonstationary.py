"""Eclipse transitions near a sub-manoeuvre: steps of the linear accelerations.

Entering or leaving Earth's shadow changes the solar-radiation pressure by a few 1e-8 m/s²
within ~10 s. The estimator finds such steps in the data (below the manoeuvre band), weighs
the bias each would leave in d, and adds it as a nuisance regressor (the fitted profile and
its time derivatives, band-passed like the data) or drops the window; a window whose
residuals are still inconsistent with the noise outside the windows is dropped. Injected
here: a raised-cosine step of 10 s and 3e-8 m/s² (not the estimator's own tanh profile)."""

import copy

import numpy as np
import pandas as pd
import pytest
import yaml

from cmoffset.event import estimate_event_from_datasets
from cmoffset.estimator.prepare import step_kernel
from cmoffset.simulate import simulate_event
from cmoffset.estimator.windows import detect_windows
from testpaths import REPO_ROOT

CFG = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
STEP_M_S2 = 3e-8
STEP_S = 10.0
DIRECTION_AF = np.array([0.3, -0.6, 0.74]) / np.linalg.norm([0.3, -0.6, 0.74])


def raised_cosine_step(t, t_mid, duration):
    x = np.clip((np.asarray(t) - t_mid) / duration + 0.5, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * x))


@pytest.fixture(scope="module")
def event():
    # simulated without solar-radiation pressure: the only steps are the injected ones
    acc, _, truth = simulate_event({"start_gps": 581_500_000.0 + 2 * 86400 * 37, "srp_m_s2": 0.0},
                                   np.random.default_rng(2))
    win = detect_windows(acc, pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}]), CFG)
    return acc, truth, win


def _with_step(acc, t_mid):
    out = acc.copy(deep=True)
    g = raised_cosine_step(out["time"].values, t_mid, STEP_S)
    out["lin_acc"].values[:] += STEP_M_S2 * g[:, None] * DIRECTION_AF[None, :]
    return out


def test_step_kernel_measures_a_step_and_ignores_a_slope():
    k = step_kernel(100)
    u = np.arange(-100, 101, dtype=float)
    assert k @ (0.5 * (1.0 + np.sign(u))) == pytest.approx(1.0, rel=1e-12)
    assert abs(k @ (3.0 + 0.01 * u + 1e-4 * u**2)) < 1e-12  # level, slope, curvature: nothing


@pytest.mark.parametrize("where", ["inside", "60 s before", "60 s after", "180 s before", "180 s after"])
def test_injected_eclipse_step_is_found_handled_and_recorded(event, where):
    acc, truth, win = event
    w = win.iloc[3]
    t_mid = {"inside": 0.5 * (w["start"] + w["stop"]), "60 s before": w["start"] - 60.0,
             "60 s after": w["stop"] + 60.0, "180 s before": w["start"] - 180.0,
             "180 s after": w["stop"] + 180.0}[where]
    d_true = np.asarray(truth["d_srf_m"]) * 1e6
    a = estimate_event_from_datasets(_with_step(acc, t_mid), win, CFG)["acc"]
    found = [tr for tr in a["transitions"] if abs(tr["t0"] - t_mid) < 2.0]
    assert len(found) == 1, a["transitions"]
    tr = found[0]
    # the fitted amplitude is the injected 3e-8 m/s² along DIRECTION_AF (to the fit's ~1 %)
    assert np.allclose(tr["amp_af_m_s2"], STEP_M_S2 * DIRECTION_AF, rtol=0, atol=0.05 * STEP_M_S2)
    # what it would do if ignored is recorded, and the action with it
    assert tr["max_bias_if_ignored_sigma"] is not None
    dropped_here = [d for d in a["windows_dropped"] if d["start"] == w["start"]]
    if tr["max_bias_if_ignored_sigma"] > CFG["estimate"]["step_max_bias_sigma"]:
        assert tr["action"] in ("nuisance regressor", "windows dropped")
        used = [u for u in a["windows_used"] if u["start"] == w["start"]]
        assert dropped_here or (used and used[0]["transitions"][0]["action"] == tr["action"])
    else:
        assert tr["action"].startswith("none needed")
    # σ stays honest: every component within 3 formal σ (noise and scale-factor budget)
    err = np.array(a["d_srf_um"], float) - d_true
    assert np.all(np.abs(err) < 3 * np.array(a["sigma_total_srf_um"], float)), (where, err)


def test_ignoring_an_in_window_step_would_bias_d(event):
    acc, truth, win = event
    w = win.iloc[3]
    bad = _with_step(acc, 0.5 * (w["start"] + w["stop"]))
    cfg = copy.deepcopy(CFG)
    cfg["estimate"]["step_action"] = "none"
    cfg["estimate"]["residual_test"] = "report"
    a = estimate_event_from_datasets(bad, win, cfg)["acc"]
    err = np.abs(np.array(a["d_srf_um"], float) - np.asarray(truth["d_srf_m"]) * 1e6)
    # the residual test sees the window (a p-value far below its threshold) ...
    p_thr = CFG["estimate"]["residual_p_value"] / (3 * len(a["windows_used"]))
    pw = {r["start"]: r["p_value"] for r in a["residual_rms_per_window"]}
    assert pw[w["start"]] < p_thr
    # ... and left in, the step biases d by more than 3 σ of the solution that handles it (its
    # own HAC σ grows with the transient in the residuals, so it is not the yardstick)
    ok = estimate_event_from_datasets(bad, win, CFG)["acc"]
    assert np.any(err > 3 * np.array(ok["sigma_total_srf_um"], float))


def test_the_bound_of_all_windows_holds_the_step_amplitudes_the_solution_regresses(event):
    acc, truth, win = event
    w = win.iloc[3]
    t_mid = 0.5 * (w["start"] + w["stop"])
    a = estimate_event_from_datasets(_with_step(acc, t_mid), win, CFG)["acc"]
    regressed = [tr for tr in a["transitions"] if tr["action"] == "nuisance regressor"]
    # the injected step, and any of the simulated Earth-radiation steps at the shadow transitions
    assert any(abs(tr["t0"] - t_mid) < 2.0 for tr in regressed)
    assert a["windows_dropped"] == [] and a["windows_downweighted"] == []
    info = a["information"]
    # every window used: the bound of all windows is that of the model the solution fits, the
    # steps' amplitudes (profile and derivatives, per AF axis) estimated with d
    n_amp = 3 * CFG["estimate"]["step_shape_terms"] * len(regressed)
    assert info["crb_model"] == f"d and {n_amp} step amplitudes (nuisance)"
    # the same model on the same windows: the bounds differ only by the samples the solution
    # masks (thruster pulses inside a window), which the bound of all windows counts; those carry
    # about their share of their window's information, so the two bounds differ by less than that
    # share (the Whittle information of a window with zeroed samples is not monotone in them: the
    # gap leaks in-band power, either way). Without the steps' amplitudes in it, the bound of all
    # windows would lie below by what they take.
    crb_all = np.array(info["crb_all_windows_srf_um"])
    crb_used = np.array(info["crb_used_srf_um"])
    n_win = sum(u["n_samples"] for u in a["windows_used"]) + sum(m["n_masked"] for m in a["windows_masked"])
    share = max([m["n_masked"] / (n_win / len(a["windows_used"])) for m in a["windows_masked"]], default=0.0)
    assert np.all(np.abs(crb_used / crb_all - 1) <= share), (crb_used / crb_all - 1, share)
