"""Robustness of the estimator on more than one simulated mission: windows dropped and down-weighted, information lost, RMS against the CRB.

For each simulated configuration (the demo's; the `harsh` overlay: inductive torquers,
eclipse transitions near windows, star-camera-only SCA1B, per-mission scale factors of 0.1-1 %;
`star_camera`: the demo's with star-camera-only SCA1B, the configuration of the SCA1B accuracy
target, <= 10 um per axis; `angular_scale`: the harsh mission with angular scale factors of a few
per cent, judged on ``acc_cal``; `angular_scale_small` and `angular_scale_fused`: the demo's with angular scales of 0.3 % and of 3 % and no
linear ones) this simulates N events in
memory with the project's simulator, finds the windows as the workflow's windows step does (with the log's
manoeuvre times and the MAG1B torquer bursts, ``--records``; none: the blind ACC scan alone), runs the
estimator as the workflow does, and prints per SRF axis:

* RMS(acc - truth) on all events and on the clean ones (no shadow transition within `--clean-margin-s` of a
  window) beside the mean Cramér-Rao bound (the target: within 1.5x), raw and with the mission's
  scale factors and misalignment removed (ACC-only data cannot see them: d scales with
  (1 + s_lin_a) / (1 + s_ang_b) for each pair of a linear axis a and an angular axis b that
  informs it; the mission calibration acc_cal determines it). The removal is exact, not a per-axis ratio: the same event is
  estimated again from its ACC1A with the true instrument gains divided out (linear channels
  / (1 + s_lin), angular channels through the inverse of the true gain matrix K);
* the largest |error| / sigma over all events, and the 3-sigma coverage of all components;
* the same for ``acc_cal``: the angular calibration K estimated from all N events at once from the
  SCA1B window amplitudes (cmoffset.mission.calibration.calibrate_mission, as the workflow's aggregate
  does), each event's offset re-solved with it; its sigma includes K's own uncertainty. This is
  the project's answer to per-mission angular scale factors, without knowing the truth;
* ``acc_cal`` both ways against acc: K weighed against the scale budget (``mission.k_prior``
  scale_budget, the default) and K as measured (``acc_cal[weak]``, the release before), on the same events;
* what became of each simulated sub-manoeuvre: in the solution, in ``windows_missing`` (with its
  cause) or unaccounted, and overlapping windows (issue 28's acceptance of the windows);
* RMS(sca1b - truth) (target: <= 10 um per axis);
* the same for "the paper's method": no pulse or step handling, the paper's sigma (eq. 9-10).

    .venv/bin/python benchmarks/robustness.py --configs demo star_camera --seed 1 --n-events 25   # 14 clean events
    .venv/bin/python benchmarks/robustness.py --configs harsh angular_scale --n-events 24         # 14 clean each
    .venv/bin/python benchmarks/robustness.py --no-paper --configs angular_scale_small angular_scale_fused --n-events 12

The acceptance line per configuration: windows dropped on clean events (with their causes), 3-sigma
coverage, clean RMS over the bound (<= 1.5 on every axis, >= 12 clean events) and the judged
solution against the paper's plain method (``ACCEPTANCE``: acc_cal on angular_scale).

Where the simulation draws instrument scale factors (``simulation.lin_scale_sigma`` or
``ang_scale_sigma`` > 0, or an explicit non-zero ``lin_scale`` / ``ang_scale``; see
:func:`has_scale_factors`) and the judged solution is acc:ours, the acceptance's RMS / bound is
that of the "(scale removed)" RMS: the same events estimated with the true instrument gains
divided out. ACC-only data cannot see a linear scale factor (d scales with (1 + s_lin), and SCA1B
does not see it either), so no estimator from these data can remove it; the reported sigma covers
it through ``estimate.scale_factor_sigma``, and the 3-sigma coverage (of the raw errors, against
that sigma) checks that it does. The raw RMS / bound is printed beside it.

Everything here is measured, nothing is asserted: the numbers go into docs/validation.md.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy.stats import binom, chi2, norm

from cmoffset.config import deep_update, load_config
from cmoffset.mission.calibration import calibrate_mission
from cmoffset.event import estimate_event_from_datasets, solve_event
from cmoffset.estimator.crosscheck import windows_missing
from cmoffset.estimator.prepare import prepare_event
from cmoffset.simulate.event import simulate_event
from cmoffset.simulate.mission import _mag1b_dataset, plan_mission
from cmoffset.estimator.windows import detect_windows
from cmoffset.timeutil import gps_to_utc, utc_to_gps

REPO = Path(__file__).resolve().parents[1]
CONFIGS = {"demo": None, "harsh": REPO / "config" / "simulation_harsh.yaml",
           "star_camera": REPO / "config" / "simulation_star_camera.yaml",
           "angular_scale": REPO / "config" / "simulation_angular_scale.yaml",
           "angular_scale_small": REPO / "config" / "simulation_angular_scale_small.yaml",
           "angular_scale_fused": REPO / "config" / "simulation_angular_scale_fused.yaml"}
# the solution whose acceptance a configuration measures: the raw ACC solution where the angular
# scale factors lie within estimate.scale_factor_sigma; where they are a few per cent
# (angular_scale), ACC data alone cannot see them and the mission calibration acc_cal is the
# answer, against its own bound (the event's CRB and K's sigma in quadrature)
ACCEPTANCE = {"angular_scale": "acc_cal:ours"}


def mission_config(name: str, seed: int | None = None) -> dict:
    """config.yaml with ``source: synthetic`` and the named overlay (``CONFIGS``); with ``seed``,
    ``simulation.seed`` (another mission: noise, instrument and plan drawn anew)."""
    over = {"source": "synthetic"}
    if CONFIGS[name] is not None:
        over = deep_update(over, yaml.safe_load(CONFIGS[name].read_text()))
    if seed is not None:
        over = deep_update(over, {"simulation": {"seed": seed}})
    return load_config(REPO / "config.yaml", over)


def paper_method(cfg: dict) -> dict:
    """The paper's plain method: the same cascade and WLS over all windows, no pulse or step
    handling, no residual test, no usable-fraction or identifiability checks, eq. 9-10 sigma."""
    out = copy.deepcopy(cfg)
    out["estimate"].update({"pulse_action": "none", "step_action": "none", "sigma": "paper",
                            "residual_test": "report", "min_window_fraction": 0.0, "max_sigma_um": 1.0e6})
    return out


def window_rows(est: dict, truth: dict, config: str) -> list[dict]:
    """Per window of an event ("ours", ACC solution): used, dropped (with the reason's first
    words) or kept with a misfit, its kind and its share of the Fisher information per SRF axis."""
    sol = est.get("acc") or {}
    info = sol.get("information") or {}
    misfit = {r["start"] for r in sol.get("windows_misfit", [])}
    rows = []
    for w in info.get("per_window", []):
        state = "used" if w["used"] else "dropped"
        if w["used"] and w["start"] in misfit:
            state = "kept (misfit)"
        rows.append({"config": config, "event": truth["event_id"], "kind": w["kind"], "state": state,
                     "reason": (w.get("reason") or "")[:40],
                     "clean": not near_transition(truth, CLEAN_MARGIN_S),
                     **{f"share_{a}": (w["share_srf"] or [np.nan] * 3)[i] for i, a in enumerate("xyz")}})
    return rows


def has_scale_factors(cfg: dict) -> bool:
    """Does the simulated mission of ``cfg`` carry ACC scale-factor errors?

    Then ACC-only data cannot see all of its error (d scales with 1 + s_lin), and the acceptance
    judges acc:ours on its error with the true gains divided out.

    Parameters
    ----------
    cfg : dict
        The merged configuration (:func:`mission_config`); its ``simulation`` section is read.

    Returns
    -------
    bool
        True where a scale factor is drawn per mission (``lin_scale_sigma`` or ``ang_scale_sigma``
        > 0, for a kind whose explicit ``lin_scale`` / ``ang_scale`` is null) or given non-zero.
    """
    sim = cfg.get("simulation") or {}
    out = False
    for kind in ("lin", "ang"):
        given = sim.get(f"{kind}_scale")
        if given is not None:
            out |= bool(np.any(np.asarray(given, float) != 0.0))
        else:
            out |= float(sim.get(f"{kind}_scale_sigma") or 0.0) > 0.0
    return out


def logged_start(t_gps: float) -> float:
    """A start as the SCE logs it: the UTC minute, back on the GPS scale."""
    return utc_to_gps(gps_to_utc(t_gps).replace(second=0, microsecond=0))


def event_records(truth: dict, records):
    """The records the workflow's windows step has for a simulated event: (MAG1B, the log's manoeuvres).

    ``records`` names them: "log" (every simulated sub-manoeuvre, its kind and start as the SCE
    writes it, the UTC minute: the events index's ``manoeuvres``) and "mag1b" (the 2 Hz torquer
    currents and field of the mission writer, :func:`cmoffset.simulate.mission._mag1b_dataset`,
    from ``truth["signals"]``, in the flight layout: A branch ≥ 0, B branch ≤ 0).
    Either is None where not named.
    """
    mag = _mag1b_dataset(truth, np.random.default_rng(0)) if "mag1b" in records else None
    tw = sorted(truth["windows"], key=lambda x: x["start"])
    mans = ([{"kind": x["kind"], "start_gps": logged_start(x["start"]), "line": i} for i, x in enumerate(tw)]
            if "log" in records else None)
    return mag, mans


def manoeuvre_accounting(truth: dict, win: pd.DataFrame, est: dict, config: str) -> dict:
    """What became of each simulated sub-manoeuvre of one event.

    In the solution: a window the ACC solution used starts within 30 s of it. Missing: the
    solution's ``windows_missing`` (:func:`cmoffset.estimator.crosscheck.windows_missing` of the
    manoeuvres the log or MAG1B named, windows.json's ``manoeuvres``) holds it (time within 90 s,
    or its dropped window within 30 s). Unaccounted: neither (none is allowed). Overlaps: pairs
    of consecutive windows that share data (none is allowed).
    """
    sol = est.get("acc") or {}
    used = [float(w["start"]) for w in sol.get("windows_used", [])]
    miss = windows_missing(win.attrs.get("manoeuvres", []), sol if sol else None, sol.get("status", "failed"))
    st, sp = win["start"].to_numpy(float), win["stop"].to_numpy(float)
    out = {"config": config, "event": truth["event_id"], "simulated": len(truth["windows"]), "in_solution": 0,
           "missing": 0, "unaccounted": 0, "overlaps": int(np.sum(st[1:] < sp[:-1])), "causes": []}
    for x in truth["windows"]:
        if any(abs(u - x["start"]) < 30.0 for u in used):
            out["in_solution"] += 1
            continue
        hit = [m for m in miss if (m.get("time_gps") is not None and abs(m["time_gps"] - x["start"]) < 90.0)
               or (m.get("window_start") is not None and abs(m["window_start"] - x["start"]) < 30.0)]
        if hit:
            out["missing"] += 1
            out["causes"].append(f"{x['kind']}: {hit[0]['cause'][:60]}")
        else:
            out["unaccounted"] += 1
            out["causes"].append(f"{x['kind']}: UNACCOUNTED")
    return out


def near_transition(truth: dict, margin_s: float) -> bool:
    ts = [float(t["time"] if isinstance(t, dict) else t) for t in truth.get("shadow_transitions", [])]
    return any(w["start"] - margin_s <= t <= w["stop"] + margin_s for w in truth["windows"] for t in ts)


def instrument_removed(acc, truth):
    """The ACC1A of an event with the true instrument gains divided out: linear channels / (1 + s_lin),
    angular channels through K⁻¹ (K = diag(1 + s_ang) with the misalignment, as simulated)."""
    out = acc.copy(deep=True)
    s_lin = np.asarray(truth["scale_factors_lin_af"], float)
    K = np.asarray(truth["ang_gain_matrix_af"], float)
    out["lin_acc"].values[:] = acc["lin_acc"].values / (1.0 + s_lin)[None, :]
    out["ang_acc"].values[:] = acc["ang_acc"].values @ np.linalg.inv(K).T
    return out


def one_event(spec, seed_seq, cfgs: dict, keep: list | None = None, windows_out: list | None = None,
              records=("log", "mag1b"), accounting: list | None = None):
    """The rows of one simulated event; with ``keep``, (prepared event, estimate, truth, clean) of
    "ours" is appended to it for the mission-level calibration (:func:`acc_cal_rows`); with
    ``windows_out``, the per-window rows of "ours" (:func:`window_rows`); with ``accounting``, what
    became of each simulated sub-manoeuvre in "ours" (:func:`manoeuvre_accounting`). The windows are
    found as the workflow's windows step finds them, with the ``records`` it would have
    (:func:`event_records`: the log's manoeuvre times and MAG1B; none: the blind ACC scan alone)."""
    acc, sca, truth = simulate_event(dict(spec, keep_signals="mag1b" in records), np.random.default_rng(seed_seq))
    mag, mans = event_records(truth, records)
    truth.pop("signals", None)
    brackets = pd.DataFrame([[truth["start"], truth["stop"]]], columns=["start", "stop"])
    rows = []
    acc_cal = instrument_removed(acc, truth)
    for name, cfg in cfgs.items():
        win = detect_windows(acc, brackets, cfg, mag_ds=mag, manoeuvres=mans)
        t0 = time.perf_counter()
        prepared = prepare_event(acc, win, cfg)
        est = solve_event(prepared, win, cfg, sca_ds=sca, event_id=truth["event_id"])
        runtime = time.perf_counter() - t0
        if keep is not None and name == "ours":
            keep.append((prepared, est, truth, not near_transition(truth, CLEAN_MARGIN_S)))
        if windows_out is not None and name == "ours":
            windows_out += window_rows(est, truth, "")
        if accounting is not None and name == "ours":
            accounting.append(manoeuvre_accounting(truth, win, est, ""))
        crb_all = ((est.get("acc") or {}).get("information") or {}).get("crb_all_windows_srf_um") or [np.nan] * 3
        d_true = np.asarray(truth["d_srf_m"]) * 1e6
        # what ACC-only data would give with a perfect instrument (the SCA1B solution sees only the
        # linear scale factors, 0.6 %: its scale-removed error is not computed)
        cal = estimate_event_from_datasets(acc_cal, win, cfg)["acc"]
        d_cal = {"acc": np.asarray([np.nan if v is None else v for v in cal["d_srf_um"]], float),
                 "sca1b": np.full(3, np.nan)}
        sig_cal = {"acc": np.asarray([np.nan if v is None else v for v in
                                      (cal["sigma_paper_srf_um"] if name == "paper" else cal["sigma_srf_um"])], float),
                   "sca1b": np.full(3, np.nan)}
        for method in ("acc", "sca1b"):
            sol = est.get(method) or {}
            usable = sol.get("status") == "ok" or (name == "paper" and sol.get("d_srf_um") is not None)
            if sol.get("status") != "ok":
                print(f"  {truth['event_id']} {method}:{name}: status {sol.get('status')} {sol.get('reason', '')}"
                      + (" (the paper's method has no such test: its d is used)" if usable else ""))
            if not usable:
                continue
            d = np.asarray(sol["d_srf_um"], float)
            sig = np.asarray(sol.get("sigma_total_srf_um") or sol["sigma_srf_um"], float)
            if name == "paper":
                sig = np.asarray(sol.get("sigma_paper_srf_um") or sig, float)
            rows.append({"method": f"{method}:{name}", "event": truth["event_id"],
                         "clean": not near_transition(truth, CLEAN_MARGIN_S),
                         "n_windows": len(win), "runtime_s": runtime,
                         **{f"err_{a}": d[i] - d_true[i] for i, a in enumerate("xyz")},
                         **{f"errcal_{a}": d_cal[method][i] - d_true[i] for i, a in enumerate("xyz")},
                         **{f"sigcal_{a}": sig_cal[method][i] for i, a in enumerate("xyz")},
                         **{f"sig_{a}": sig[i] for i, a in enumerate("xyz")},
                         **{f"crb_{a}": (sol.get("crb_srf_um") or [np.nan] * 3)[i] for i, a in enumerate("xyz")},
                         **{f"crball_{a}": np.nan if crb_all[i] is None else crb_all[i] for i, a in enumerate("xyz")}})
    return rows


def window_summary(wdf: pd.DataFrame) -> pd.DataFrame:
    """Per window kind and state (used, kept with a misfit, dropped): how many, and the information
    they hold per SRF axis (mean share per event, clean events)."""
    if wdf.empty:
        return wdf
    n_ev = max(wdf["event"].nunique(), 1)
    out = wdf.groupby(["kind", "state"]).agg(
        n=("event", "size"), **{f"info share {a} (per event)": (f"share_{a}", lambda v: float(np.nansum(v)) / n_ev)
                                for a in "xyz"}).reset_index()
    return out


def expected_scale_error(k_true, sigma_measured, determined, measured_weight, within):
    """The rms error of each angular scale K_aa over the draws of K's noise, for one true K (AF).

    acc takes K_aa = 1: error |1 - K_true|. K as measured: σ_m (unbiased), |1 - K_true| where the
    data do not determine it (held at 1). K weighed against the budget, 1 + w (K_meas - 1) with w
    the measured weight: √(((1 - w)(1 - K_true))² + w² σ_m²), σ_m where the budget test keeps it as
    measured (the test's own randomness left out). What a mission's single draw of K gives scatters
    about these: the comparison "in expectation".

    Returns (acc, measured, weighed), each shape (3,), dimensionless.
    """
    b = 1.0 - np.asarray(k_true, float)
    sm = np.asarray(sigma_measured, float)
    det = np.asarray(determined, bool)
    acc = np.abs(b)
    meas = np.where(det, sm, acc)
    w = np.asarray(measured_weight, float)
    weighed = np.where(np.asarray(within, bool), np.sqrt(((1.0 - w) * b) ** 2 + (w * sm) ** 2), sm)
    return acc, meas, np.where(det, weighed, acc)


def acc_cal_rows(kept: list, cfg: dict, method: str = "acc_cal:ours") -> list[dict]:
    """``acc_cal:ours`` rows: K (and the coupling, where the events hold the dipole) estimated from
    all the events of the mission at once (:func:`cmoffset.mission.calibration.calibrate_mission`, as the
    workflow's aggregate does, K weighed as ``mission.k_prior`` says), then each event's offset with
    the angular channels calibrated.
    Its σ includes K's own uncertainty, and so does its bound (the ``crb`` columns of these rows:
    the noise CRB and K's σ in quadrature); the scale-removed columns are left empty (K is the removal)."""
    res = calibrate_mission([(prep, est) for prep, est, _, _ in kept], cfg)
    cal = res["calibration"]
    meas_k, meas_s = np.diag(cal.get("K_measured", cal["K"])), np.diag(cal.get("sigma_K_measured", cal["sigma_K"]))
    w = cal.get("weighting") or {}
    truth_k = np.diag(np.asarray(kept[0][2]["ang_gain_matrix_af"], float)) if kept else np.full(3, np.nan)
    print(f"  {method}: mission K from {cal['n_windows']} windows ({cal['n_rejected']} below the SCA1B SNR): "
          f"measured diag {np.round(meas_k, 4)} +- {np.round(meas_s, 4)} (truth {np.round(truth_k, 4)}); "
          f"used ({w.get('method', 'weak')}) {np.round(np.diag(cal['K']), 4)} +- {np.round(np.diag(cal['sigma_K']), 4)}"
          + (f", within the budget {w['within_budget'].tolist()}, |z| {np.round(np.abs(w['z']), 2)}, measured weight "
             f"{np.round(w['measured_weight'], 2)}" if w.get("method") == "scale_budget" else ""))
    if w.get("method") == "scale_budget":
        e_acc, e_meas, e_w = expected_scale_error(truth_k, meas_s, np.diag(cal["determined"]), w["measured_weight"],
                                                  w["within_budget"])
        print(f"  expected |K_aa - truth| over K's noise (%, AF x y z): acc {np.round(100 * e_acc, 3)}, K as measured "
              f"{np.round(100 * e_meas, 3)}, K weighed {np.round(100 * e_w, 3)}")
    rows = []
    for prep, est, truth, clean in kept:
        sol = res["solutions"].get(truth["event_id"]) or {}
        if sol.get("status") != "ok":
            print(f"  {truth['event_id']} {method}: status {sol.get('status')}")
            continue
        d_true = np.asarray(truth["d_srf_m"]) * 1e6
        d = np.asarray(sol["d_srf_um"], float)
        sig = np.asarray(sol["sigma_srf_um"], float)
        # its bound: the event's noise CRB and K's own uncertainty (one draw common to every event
        # of the mission, from the SCA1B window amplitudes), added in quadrature
        crb_noise = np.asarray(est["acc"].get("crb_srf_um") or [np.nan] * 3, float)
        sig_k = np.asarray(sol.get("sigma_calibration_srf_um") or [0.0] * 3, float)
        crb = np.sqrt(crb_noise**2 + sig_k**2)
        rows.append({"method": method, "event": truth["event_id"], "clean": clean,
                     "n_windows": int(sol.get("n_windows", 0)), "runtime_s": np.nan,
                     **{f"err_{a}": d[i] - d_true[i] for i, a in enumerate("xyz")},
                     **{f"errcal_{a}": np.nan for a in "xyz"}, **{f"sigcal_{a}": np.nan for a in "xyz"},
                     **{f"sig_{a}": sig[i] for i, a in enumerate("xyz")},
                     **{f"crb_{a}": crb[i] for i, a in enumerate("xyz")}})
    return rows


def summary(df: pd.DataFrame) -> pd.DataFrame:
    out = []
    for method, g in df.groupby("method", sort=False):
        clean = g[g["clean"]]
        row = {"method": method, "events": len(g), "clean": len(clean)}
        z = np.concatenate([np.abs(g[f"err_{a}"] / g[f"sig_{a}"]) for a in "xyz"])
        row["max|err|/sigma"] = float(np.nanmax(z)) if z.size else np.nan
        row["3sigma coverage %"] = 100.0 * float(np.mean(z <= 3)) if z.size else np.nan
        # the same with the instrument's scale factors removed, against the noise-only sigma
        zc = np.concatenate([np.abs(g[f"errcal_{a}"] / g[f"sigcal_{a}"]) for a in "xyz"])
        zc = zc[np.isfinite(zc)]
        row["max|err|/sigma (scale removed)"] = float(np.max(zc)) if zc.size else np.nan
        row["3sigma coverage % (scale removed)"] = 100.0 * float(np.mean(zc <= 3)) if zc.size else np.nan
        # "no component beyond 3 sigma" fails for an honest Gaussian sigma too: with N components,
        # P(at least k beyond 3 sigma) = binom.sf(k - 1, N, 0.0027) (k = 1, N = 72: 18 %)
        zf = z[np.isfinite(z)]
        k3 = int(np.sum(zf > 3))
        row["n>3sigma"] = k3
        row["P(>=n>3sigma | honest)"] = float(binom.sf(k3 - 1, zf.size, 2 * norm.sf(3))) if zf.size else np.nan
        row["mean z2 (scale removed)"] = float(np.mean(zc**2)) if zc.size else np.nan
        for a in "xyz":
            row[f"RMS {a} (all)"] = float(np.sqrt(np.mean(g[f"err_{a}"] ** 2)))
            row[f"RMS {a} (clean)"] = float(np.sqrt(np.mean(clean[f"err_{a}"] ** 2))) if len(clean) else np.nan
            row[f"RMS {a} (scale removed)"] = float(np.sqrt(np.mean(clean[f"errcal_{a}"] ** 2))) if len(clean) else np.nan
            row[f"CRB {a}"] = float(np.nanmean(clean[f"crb_{a}"])) if len(clean) else np.nan
            cb = clean[f"crball_{a}"] if f"crball_{a}" in clean else pd.Series(dtype=float)
            row[f"CRB all windows {a}"] = float(np.nanmean(cb)) if cb.notna().any() else np.nan
            row[f"RMS/CRBall {a} (clean)"] = row[f"RMS {a} (clean)"] / row[f"CRB all windows {a}"] \
                if np.isfinite(row[f"CRB all windows {a}"]) else np.nan
            row[f"n {a} (clean)"] = int(clean[f"err_{a}"].notna().sum())
        # an efficient, unbiased estimator: sum_k (err_k / CRB_k)^2 ~ chi2_n over n clean events, so
        # RMS / CRB stays below sqrt(chi2_0.95(n) / n) in 95 % of missions (1.39 for n = 8, 1.30 for 12)
        n = max(int(clean["err_x"].notna().sum()), 1)
        row["RMS/CRB 95% (efficient)"] = float(np.sqrt(chi2.ppf(0.95, n) / n))
        out.append(row)
    return pd.DataFrame(out)


def print_acc_cal_comparison(summ: pd.DataFrame) -> None:
    """acc_cal (K weighed against the scale budget, the default, and K as measured) against acc:ours,
    RMS per SRF axis on all events and on the clean ones, with the two acceptance ratios of issue 28:
    acc_cal - acc (<= 0.05 um where the angular scales lie within the budget) and acc_cal / acc
    (<= 0.7 on x and y where they are a few per cent)."""
    acc = summ[summ["method"] == "acc:ours"].iloc[0]
    for m in ("acc_cal:ours", "acc_cal[weak]:ours"):
        if not (summ["method"] == m).any():
            continue
        c = summ[summ["method"] == m].iloc[0]
        for sub in ("all", "clean"):
            print(f"  {m} vs acc:ours, RMS ({sub}, um): "
                  + "; ".join(f"{x} {c[f'RMS {x} ({sub})']:.3f} vs {acc[f'RMS {x} ({sub})']:.3f} "
                              f"(diff {c[f'RMS {x} ({sub})'] - acc[f'RMS {x} ({sub})']:+.3f}, "
                              f"ratio {c[f'RMS {x} ({sub})'] / acc[f'RMS {x} ({sub})']:.2f})" for x in "xyz")
                  + (f"; 3-sigma coverage {c['3sigma coverage %']:.1f} %, largest |err|/sigma {c['max|err|/sigma']:.2f}"
                     if sub == "all" else ""))


def print_windows_acceptance(acct: pd.DataFrame, ours, records, scale_factors: bool) -> None:
    """Issue 28's acceptance of the windows over the configuration's events: no overlaps; every
    simulated sub-manoeuvre in the solution or in ``windows_missing``; clean RMS within 1.3 x the
    mean CRB of all windows per axis (the CRB of all simulated manoeuvres where every one has a
    window); 3-sigma coverage >= 95 %."""
    if acct.empty:
        return
    tot = acct[["simulated", "in_solution", "missing", "unaccounted", "overlaps"]].sum()
    causes = [c for cs in acct["causes"] for c in cs]
    # the CRB of all windows is that of every simulated manoeuvre where each has a window (used, or
    # dropped by the solution for a stated cause: its information counts in that CRB)
    every_window = tot["unaccounted"] == 0 and all(c.split(": ", 1)[1].startswith("dropped") for c in causes)
    rr = "RMS/CRBall {x} (clean)"
    ratio = " ".join(f"{x} {ours[rr.format(x=x)]:.2f}" for x in "xyz")
    removed = " ".join(f"{x} {ours[f'RMS {x} (scale removed)'] / ours[f'CRB all windows {x}']:.2f}" for x in "xyz")
    print(f"  windows (records {' + '.join(records) or 'none'}): simulated {int(tot['simulated'])}, in the solution "
          f"{int(tot['in_solution'])}, in windows_missing {int(tot['missing'])}"
          + (f" ({'; '.join(causes)})" if causes else "") + f", unaccounted {int(tot['unaccounted'])}, "
          f"overlapping pairs {int(tot['overlaps'])}; clean RMS / mean CRB of all "
          + ("simulated manoeuvres" if every_window else "windows found") + f" (<= 1.3): raw {ratio}"
          + (f", instrument gains divided out {removed}" if scale_factors else "")
          + f"; 3-sigma coverage {ours['3sigma coverage %']:.1f} % (>= 95)")


CLEAN_MARGIN_S = 60.0


def main(argv=None) -> int:
    global CLEAN_MARGIN_S
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-events", "--events", type=int, default=12, help="events per configuration")
    p.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    p.add_argument("--clean-margin-s", type=float, default=60.0,
                   help="an event is clean when no shadow transition lies within this of a window")
    p.add_argument("--csv", default=None, help="also write every event's errors here")
    p.add_argument("--seed", type=int, default=None,
                   help="simulation.seed (another mission: noise, instrument and plan drawn anew)")
    p.add_argument("--old-rules", action="store_true",
                   help="the previous release's window rules for 'ours': estimate.residual_test drop (on the chi2 test "
                        "against the noise alone) and no limit on the pulse flags of a window (filters.pulse_max_per_window -1)")
    p.add_argument("--records", nargs="*", default=["log", "mag1b"], choices=["log", "mag1b"],
                   help="the records the windows step has, as in the workflow: the log's manoeuvre times, MAG1B "
                        "(default both; none: the blind ACC scan alone)")
    p.add_argument("--yaw-roll-led", action="store_true",
                   help="the low-latitude yaws where the roll response leads (EventSpec.yaw_roll_led)")
    p.add_argument("--no-paper", action="store_true", help="leave out the paper's plain method (half the time)")
    a = p.parse_args(argv)
    CLEAN_MARGIN_S = a.clean_margin_s
    pd.set_option("display.width", 250)
    pd.set_option("display.max_columns", 40)
    all_rows = []
    for name in a.configs:
        cfg = mission_config(name, a.seed)
        if a.old_rules:
            cfg["estimate"]["residual_test"] = "drop"
            cfg["filters"]["pulse_max_per_window"] = -1
        specs, seeds, _rng, _trims = plan_mission(cfg, a.n_events)
        t0 = time.perf_counter()
        rows, kept, wrows, acct = [], [], [], []
        methods = {"ours": cfg} if a.no_paper else {"ours": cfg, "paper": paper_method(cfg)}
        for spec, seed in zip(specs, seeds):
            spec = dict(spec, yaw_roll_led=a.yaw_roll_led)
            rows += one_event(spec, seed, methods, kept, wrows, a.records, acct)
        rows += acc_cal_rows(kept, cfg)
        rows += acc_cal_rows(kept, deep_update(copy.deepcopy(cfg), {"mission": {"k_prior": "weak"}}),
                             "acc_cal[weak]:ours")
        del kept
        df = pd.DataFrame(rows)
        df.insert(0, "config", name)
        all_rows.append(df)
        print(f"\n=== {name} (seed {cfg['simulation'].get('seed', 0)}): {a.n_events} events, "
              f"{time.perf_counter() - t0:.0f} s ===")
        summ = summary(df)
        print(summ.round(2).to_string(index=False))
        wdf = pd.DataFrame(wrows)
        print(f"\n  windows of acc:ours ({name}, all {a.n_events} events): per kind and state, the mean share of an "
              "event's Fisher information per SRF axis")
        print(window_summary(wdf).round(3).to_string(index=False))
        lost = wdf[wdf["state"] == "dropped"] if not wdf.empty else wdf
        print("  information lost per event (dropped windows), SRF x y z: "
              + " ".join(f"{float(lost[f'share_{x}'].sum()) / max(a.n_events, 1):.3f}" if not lost.empty else "0.000"
                         for x in "xyz"))
        ours = summ[summ["method"] == "acc:ours"].iloc[0]
        paper = summ[summ["method"] == "acc:paper"].iloc[0] if (summ["method"] == "acc:paper").any() else None
        print("  clean RMS (um) acc:ours / acc:paper (the paper's plain method, all windows, no checks) / "
              "CRB of all windows, and ours over that CRB:")
        for x in "xyz":
            print(f"    {x}: {ours[f'RMS {x} (clean)']:.3f} / "
                  + (f"{paper[f'RMS {x} (clean)']:.3f}" if paper is not None else "-")
                  + f" / {ours[f'CRB all windows {x}']:.3f}  ->  {ours[f'RMS/CRBall {x} (clean)']:.2f}")
        print_acc_cal_comparison(summ)
        print_windows_acceptance(pd.DataFrame(acct), ours, a.records, has_scale_factors(cfg))
        judged = ACCEPTANCE.get(name, "acc:ours")
        acc_row = summ[summ["method"] == judged].iloc[0]
        clean_ev = set(df.loc[df["clean"], "event"])
        drops = wdf[(wdf["state"] == "dropped") & wdf["event"].isin(clean_ev)] if not wdf.empty else wdf
        n_drop_clean = len(drops)
        bound = "CRB all windows" if judged == "acc:ours" else "CRB"
        raw_ratio = " ".join(f"{x} {acc_row[f'RMS {x} (clean)'] / acc_row[f'{bound} {x}']:.2f}" for x in "xyz")
        if judged == "acc:ours" and has_scale_factors(cfg):
            # ACC-only data cannot see a linear scale factor: judged on the error with the true
            # gains divided out; the sigma covers the rest (estimate.scale_factor_sigma, the coverage)
            ratio = ("(scale removed, the one judged: ACC-only data cannot see a linear scale factor; sigma covers it "
                     "through estimate.scale_factor_sigma, checked by the coverage) "
                     + " ".join(f"{x} {acc_row[f'RMS {x} (scale removed)'] / acc_row[f'{bound} {x}']:.2f}"
                                for x in "xyz")
                     + f" [raw: {raw_ratio}]")
        else:
            ratio = raw_ratio
        print(f"  acceptance ({judged}, {int(acc_row['clean'])} clean events; bound: {bound}"
              + (", with K's sigma" if judged != "acc:ours" else "") + f"): windows dropped on clean events "
              f"{n_drop_clean}" + "".join(f" ({r.event} {r.kind}: {r.reason}...)" for r in drops.itertuples())
              + f"; 3-sigma coverage (all events) {acc_row['3sigma coverage %']:.1f} %; RMS / bound (<= 1.5) "
              + ratio
              + ("" if paper is None else f"; {judged} <= acc:paper (clean RMS): "
                 + " ".join(f"{x} {'yes' if acc_row[f'RMS {x} (clean)'] <= paper[f'RMS {x} (clean)'] else 'NO'}"
                            for x in "xyz")))
    if a.csv:
        pd.concat(all_rows).to_csv(a.csv, index=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
