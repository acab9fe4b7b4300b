"""Mission-level instrument calibration of the ACC angular channels.

Every event alone trusts the ACC angular channels as they come. Their errors repeat from
event to event: with the measured angular acceleration ω̇_ACC = K ω̇ (AF, K = diag(1 + s)
R(θ): per-axis scale errors s and a small misalignment θ), the offset solved from eq. 5 is
biased by about -(K - I) d (a 3 % scale error on ~100 µm: 3 µm, twice the per-event
Cramér–Rao bound), and no number of events averages it out. Here K is calibrated once per
satellite against the SCA1B attitude, which carries no ACC scale, and the ACC-only offsets
are solved again with ω̇ = K⁻¹ ω̇_ACC (method ``acc_cal``), their σ including K's.

Observation equation (per sub-manoeuvre w, AF):

    β_w = K y_w + n_β − K n_y                                        (cal-1)

β_w: the square-wave amplitude of the band-passed ACC ω̇
(:func:`cmoffset.mission.window_amplitudes.acc_window_amplitudes`,
the same filtered square-wave basis as the SCA1B model); y_w: the square-wave amplitude of
the SCA1B attitude model of the same window (:func:`cmoffset.attitude.parametric.fit_window_attitude`,
stored in estimate.json as ``sca1b.window_fits``), mapped SRF → AF. Both are noisy: y_w is
the errors-in-variables side. Windows enter only where the SCA1B amplitude has an in-band
SNR ≥ ``mission.min_sca_snr`` on its main axis, judged from the ACC amplitude
(|β|/σ_y, :func:`cmoffset.mission.angular_scale.sca_snr_expected`) so that the selection does not
bias y. Weights W_w = (C_β + K C_y Kᵀ)⁻¹
from the measured noise of both (ACC: sandwich over the in-window residual autocovariance;
SCA1B: the attitude fit's residual noise). The normal equations are corrected for the noise
in y (method of moments, E[y yᵀ] = ỹ ỹᵀ + C_y,
:func:`cmoffset.mission.angular_scale.angular_calibration_normal_equations`)
and combined with a weak prior K ~ I (``mission.ang_scale_prior_sigma``,
``mission.ang_misalign_prior_rad``), so that an entry the data do not inform stays at the
prior with the prior's σ; :func:`cmoffset.mission.angular_scale.angular_calibration` reports which
entries the data
determine (posterior variance below a quarter of the prior's).

What ``acc_cal`` uses is K weighed against the scale budget of the ACC-only solution
(``mission.k_prior: scale_budget``, the default;
:func:`cmoffset.mission.angular_scale.budget_weighted_calibration`): ``acc`` assumes K = I with
each angular scale within σ_b = ``estimate.scale_factor_sigma``, and that statement is
information too. As the prior K_aa ~ N(1, σ_b²) in place of the weak one (eq. cal-4) it gives the
GLS combination of the two: a scale measured with σ ≫ σ_b stays near 1 with σ → σ_b (``acc_cal``
is then ``acc``: no loss of precision where SCA1B says little), one measured with σ ≪ σ_b is the
measured one. A scale the data put outside the budget (eq. cal-5 at the false-alarm rate
``mission.budget_false_alarm``) keeps its measured value: there the instrument is not what the
budget says. ``k_prior: weak`` uses the measured K alone (the weak prior only).

The torquer-locked coupling a += C m(t) into the linear channels
(:func:`cmoffset.mission.coupling.coupling_adjustment`)
is solved with the offsets; the trims are an external scale check (:func:`trim_scale_check`).

This module holds the mission-level entry points (:func:`calibrate_mission`,
:func:`mission_coupling`, :func:`acc_cal_rows` reading the per-event results), the tables and
report lines, and the trims check. The parts, from the bottom: the square-wave amplitudes per
window (:mod:`cmoffset.mission.window_amplitudes`), K (:mod:`cmoffset.mission.angular_scale`),
the design of a solved event (:mod:`cmoffset.mission.event_design`), the MAG1B dipole
(:mod:`cmoffset.mission.dipole`), the coupling (:mod:`cmoffset.mission.coupling`) and the
calibrated offset of one event (:mod:`cmoffset.mission.calibrated_offset`).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from cmoffset.config import with_defaults
from cmoffset.frames import srf_from_af_matrix
from cmoffset.mission.angular_scale import angular_calibration, budget_weighted_calibration
from cmoffset.mission.calibrated_offset import calibrated_offset
from cmoffset.mission.coupling import coupling_adjustment, coupling_event_block
from cmoffset.mission.dipole import DIPOLE_VARIABLE, with_mag1b_dipole
from cmoffset.mission.window_amplitudes import window_amplitude_pairs

log = logging.getLogger(__name__)


def mission_config(cfg: dict) -> dict:
    """The ``mission`` section, the schema's defaults for the keys it does not set.

    The defaults live in the config schema only (:func:`cmoffset.config.with_defaults`).

    Parameters
    ----------
    cfg : dict
        The configuration.

    Returns
    -------
    dict
        ``calibrate``, ``min_sca_snr``, ``ang_scale_prior_sigma``, ``ang_misalign_prior_rad``,
        ``determined_variance_ratio``, ``coupling``, ``coupling_prior_sigma``, ...
    """
    return with_defaults(cfg, "mission")


def calibrate_mission(events: list[tuple], cfg: dict) -> dict:
    """K from every event's windows, then ``acc_cal`` per event.

    An event whose window pairs fail (ValueError, LinAlgError) is logged and left out of K.

    Parameters
    ----------
    events : list of tuple
        (filtered dataset, estimate dict) per event of one satellite.
    cfg : dict
        The configuration (``mission``, ``estimate``, ``filters``, ``windows``, ``af_to_srf``).

    Returns
    -------
    dict
        ``calibration`` (:func:`cmoffset.mission.angular_scale.angular_calibration`, weighed as
        ``mission.k_prior`` says: :func:`weighed_calibration`), ``pairs``
        (the window data,
        :func:`cmoffset.mission.window_amplitudes.window_amplitude_pairs`), ``solutions`` (event_id
        -> :func:`cmoffset.mission.calibrated_offset.calibrated_offset`),
        ``coupling`` (:func:`mission_coupling`, or None when ``mission.coupling`` is off).
    """
    mc = mission_config(cfg)
    pairs = []
    for filtered, est in events:
        try:
            pairs += window_amplitude_pairs(filtered, est, cfg)
        except (ValueError, np.linalg.LinAlgError) as exc:   # one bad event must not stop the mission
            log.warning("event %s: no calibration pairs (%s)", (est or {}).get("event_id"), exc)
    cal = angular_calibration(pairs, float(mc["min_sca_snr"]), float(mc["ang_scale_prior_sigma"]),
                              float(mc["ang_misalign_prior_rad"]), float(mc["determined_variance_ratio"]))
    cal = weighed_calibration(cal, cfg)
    coupling = mission_coupling(events, cal, cfg) if bool(mc["coupling"]) else None
    sols = {}
    for filtered, est in events:
        if est is None:
            continue
        sols[est.get("event_id")] = calibrated_offset(filtered, est, cal, cfg, coupling)
    log.info("angular calibration K from %d windows (%d below the SCA1B SNR): diag %s, chi2/dof %.2f",
             cal["n_windows"], cal["n_rejected"], np.round(np.diag(cal["K"]), 4), cal["chi2"] / max(cal["dof"], 1))
    return {"calibration": cal, "pairs": pairs, "solutions": sols, "coupling": coupling}


def weighed_calibration(cal: dict, cfg: dict) -> dict:
    """The K that ``acc_cal`` uses, as ``mission.k_prior`` says.

    ``scale_budget`` (default): the measured K weighed against the ACC-only solution's scale
    budget ``estimate.scale_factor_sigma`` by their information, an axis the data put outside
    the budget at ``mission.budget_false_alarm`` kept as measured
    (:func:`cmoffset.mission.angular_scale.budget_weighted_calibration`); ``weak``: the measured
    K as it is.

    Parameters
    ----------
    cal : dict
        :func:`cmoffset.mission.angular_scale.angular_calibration`.
    cfg : dict
        The configuration (``mission``, ``estimate``).

    Returns
    -------
    dict
        ``cal`` with the weighed K and ``weighting`` (``method``: ``scale_budget`` or ``weak``).
    """
    mc = mission_config(cfg)
    if str(mc["k_prior"]) == "scale_budget":
        return budget_weighted_calibration(cal, float(with_defaults(cfg, "estimate")["scale_factor_sigma"]),
                                           float(mc["budget_false_alarm"]))
    return {**cal, "weighting": {"method": "weak"}}


def mission_coupling(events: list[tuple], calibration: dict, cfg: dict) -> dict | None:
    """The torquer-locked coupling C of one satellite, jointly with its events' offsets.

    :func:`cmoffset.mission.coupling.coupling_adjustment` (prior sd
    ``mission.coupling_prior_sigma``) over the events whose
    filtered.nc holds the filtered dipole (:func:`cmoffset.mission.coupling.coupling_event_block`);
    within one event C m(t)
    has the shape of −ω̇ × d, so at least two such events are needed.

    Parameters
    ----------
    events : list of tuple
        (filtered dataset, estimate dict) per event of one satellite.
    calibration : dict
        :func:`cmoffset.mission.angular_scale.angular_calibration` (``K``).
    cfg : dict
        The configuration (``mission``, ``estimate``, ``af_to_srf``).

    Returns
    -------
    dict or None
        :func:`cmoffset.mission.coupling.coupling_adjustment`'s result plus ``event_ids``; None
        (and a log line saying why)
        with fewer than two events holding the dipole.

    Raises
    ------
    ValueError
        When the events' filtered.nc were prepared at different sampling rates.
    """
    mc = mission_config(cfg)
    blocks = [b for b in (coupling_event_block(f, e, calibration["K"]) for f, e in events if e is not None)
              if b is not None]
    if len(blocks) < 2:
        log.info("coupling: %d event(s) with the filtered dipole (%s) in filtered.nc: not estimated",
                 len(blocks), DIPOLE_VARIABLE)
        return None
    est = with_defaults(cfg, "estimate")
    rates = {b["fs_hz"] for b in blocks}
    if len(rates) != 1:
        raise ValueError(f"coupling: the events were prepared at different rates {sorted(rates)} Hz "
                         "(one joint adjustment needs one rate)")
    res = coupling_adjustment(blocks, est["weights_af"], srf_from_af_matrix(cfg.get("af_to_srf")),
                              prior_sigma=float(mc["coupling_prior_sigma"]),
                              determined_ratio=float(mc["determined_variance_ratio"]),
                              hac_lag_s=float(est["hac_lag_s"]), fs_hz=rates.pop(), taper=str(est["hac_taper"]))
    res["event_ids"] = [b["event_id"] for b in blocks]
    log.info("coupling C (SRF, m/s² per A m²) from %d events: %s; determined %s; Schur eigenvalues / prior %s",
             len(blocks), np.array2string(res["C"], precision=2), res["determined"].ravel().astype(int),
             np.array2string(res["schur_eigenvalues_rel_prior"], precision=2))
    return res


def calibration_table(cal: dict):
    """The nine entries of K with σ and whether the data determine them (calibration.csv).

    Parameters
    ----------
    cal : dict
        :func:`cmoffset.mission.angular_scale.angular_calibration`: ``K``, ``sigma_K``, ``determined``.

    Returns
    -------
    pandas.DataFrame
        One row per entry: ``row_af``, ``col_af``, ``K``, ``sigma``, ``determined``.
    """
    import pandas as pd

    rows = []
    for a in range(3):
        for b in range(3):
            rows.append({"row_af": "xyz"[a], "col_af": "xyz"[b], "K": float(cal["K"][a, b]),
                         "sigma": float(cal["sigma_K"][a, b]), "determined": bool(cal["determined"][a, b])})
    return pd.DataFrame(rows)


def acc_cal_rows(index, results_dir, cm, cfg: dict):
    """cm_offsets.csv rows of method ``acc_cal`` for every event of ``index``, per satellite.

    From each event's filtered.nc and estimate.json under ``results_dir``/events/<id>/ (events
    without them or without an ACC solution are skipped; the dipole is added from MAG1B where
    ``mission.coupling`` asks for it and filtered.nc lacks it), :func:`calibrate_mission` per
    satellite. Nothing is done when ``mission.calibrate`` is off.

    Parameters
    ----------
    index : pandas.DataFrame
        events.csv (``event_id``, ``satellite``).
    results_dir : str or Path
        Root of the run's results.
    cm : pandas.DataFrame
        cm_offsets.csv rows (the ``acc`` rows are the template of the ``acc_cal`` ones).
    cfg : dict
        The configuration.

    Returns
    -------
    cm : pandas.DataFrame
        ``cm`` with the ``acc_cal`` rows added, in event order and acc, acc_cal, sca1b, jpl
        within an event.
    info : dict
        {satellite: :func:`calibrate_mission` result without the per-window data}.
    """
    import json
    from pathlib import Path

    import pandas as pd
    import xarray as xr

    if not bool(mission_config(cfg)["calibrate"]):
        return cm, {}
    rows, info = [], {}
    for sat, sub in index.groupby(index["satellite"].astype(str)):
        events = []
        for eid in sub["event_id"]:
            d = Path(results_dir) / "events" / str(eid)
            est = json.loads((d / "estimate.json").read_text()) if (d / "estimate.json").is_file() else None
            if est is None or not (d / "filtered.nc").is_file() or (est.get("acc") or {}).get("d_af_um") is None:
                continue
            with xr.open_dataset(d / "filtered.nc", engine="h5netcdf") as ds:
                ds = ds.load()
            if bool(mission_config(cfg)["coupling"]) and DIPOLE_VARIABLE not in ds:
                ds = with_mag1b_dipole(ds, d / "inputs.json", cfg)
            events.append((ds, est))
        if not events:
            continue
        res = calibrate_mission(events, cfg)
        info[sat] = {"calibration": res["calibration"], "solutions": res["solutions"], "coupling": res["coupling"]}
        for _, r in cm[(cm["method"] == "acc") & (cm["satellite"].astype(str) == sat)].iterrows():
            s = res["solutions"].get(r["event_id"])
            if s is None:
                continue
            d, sg = s["d_srf_um"], s["sigma_srf_um"]
            rows.append({**r.to_dict(), "method": "acc_cal", "x_um": d[0], "y_um": d[1], "z_um": d[2],
                         "sigma_x_um": sg[0], "sigma_y_um": sg[1], "sigma_z_um": sg[2],
                         "n_windows": s.get("n_windows", r["n_windows"]), "status": s.get("status", "ok")})
    if not rows:
        return cm, info
    out = pd.concat([cm, pd.DataFrame(rows, columns=cm.columns)], ignore_index=True)
    order = {"acc": 0, "acc_cal": 1, "sca1b": 2, "jpl": 3}
    out["_k"] = out["method"].map(order).fillna(9)
    out["_e"] = out["event_id"].map({e: i for i, e in enumerate(cm["event_id"].drop_duplicates())})
    return out.sort_values(["_e", "_k"], kind="stable").drop(columns=["_k", "_e"]).reset_index(drop=True), info


def acc_cal_comparison(cm, cfg: dict, with_truth: bool = False):
    """comparison.csv rows of the calibrated solution, per satellite.

    The pairs acc_cal−sca1b, acc_cal−jpl (before ``paper.jpl_before`` and all) and, on simulated
    data, acc_cal−truth (:func:`cmoffset.mission.aggregate.rms_difference`); the paper's RMS beside them
    for GRACE-FO C only.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets.csv rows, with the ``acc_cal`` ones.
    cfg : dict
        The configuration (``paper``).
    with_truth : bool, optional
        Also compare with the ``truth`` rows (simulated data).

    Returns
    -------
    pandas.DataFrame
        ``satellite``, ``pair``, ``subset``, ``axis``, ``rms_um``, ``mean_um``, ``n_events``,
        ``paper_rms_um``; empty when ``cm`` has no ``acc_cal`` rows.
    """
    import pandas as pd

    from cmoffset.mission.aggregate import rms_difference
    from cmoffset.timeutil import utc_to_gps

    paper = with_defaults(cfg, "paper")
    before = utc_to_gps(str(paper["jpl_before"]))
    pairs = [("acc_cal-sca1b", "sca1b", None, "all", paper.get("rms_acc_sca1b_um")),
             ("acc_cal-jpl", "jpl", before, f"before {paper['jpl_before']}", paper.get("rms_acc_jpl_um")),
             ("acc_cal-jpl", "jpl", None, "all", None)]
    if with_truth:
        pairs.append(("acc_cal-truth", "truth", None, "all", None))
    rows = []
    if not (cm["method"] == "acc_cal").any():
        return pd.DataFrame(rows)
    for sat in sorted(cm["satellite"].astype(str).unique()):     # never C and D in one RMS
        one = cm[cm["satellite"].astype(str) == sat]
        for name, b, cut, subset, ref in pairs:
            ref = ref if sat == "C" else None                     # the paper's RMS are C's
            for i, r in enumerate(rms_difference(one, "acc_cal", b, cut)):
                rows.append({"satellite": sat, "pair": name, "subset": subset, **r,
                             "paper_rms_um": (ref[i] if ref else np.nan)})
    return pd.DataFrame(rows)


def calibration_summary_lines(info: dict, trims_check: dict | None = None) -> list[str]:
    """Report lines on the mission calibration.

    K per satellite with σ, which entries the data determine, σ0², the torquer coupling's
    identifiability, and the trims' estimated/commanded ratios (1 + s_lin − s_ang).

    Parameters
    ----------
    info : dict
        {satellite: {``calibration``, ``coupling``, ...}} (:func:`acc_cal_rows`).
    trims_check : dict, optional
        {satellite: per-axis summary of :func:`trim_scale_check`}.

    Returns
    -------
    list of str
        One sentence per line.
    """
    lines = []
    for sat, i in info.items():
        c = i["calibration"]
        dg = np.diag(c.get("K_measured", c["K"]))
        sd = np.diag(c.get("sigma_K_measured", c["sigma_K"]))
        det = np.diag(c["determined"])
        parts = [f"{a} {v:.4f} ± {s:.4f}{'' if d else ' (prior)'}" for a, v, s, d in zip("xyz", dg, sd, det)]
        lines.append(f"GRACE-FO {sat}: angular calibration K (AF, diagonal) from {c['n_windows']} windows "
                     f"({c['n_rejected']} below SCA1B SNR {c['min_sca_snr']:g}): " + ", ".join(parts)
                     + f"; σ0² = {c['sigma0_sq']:.2f} ({c['dof']} dof).")
        lines.append(weighting_line(sat, c))
        cp = i.get("coupling")
        if cp is not None:
            det_n = int(np.sum(cp["determined"]))
            lam = np.clip(np.asarray(cp["schur_eigenvalues_rel_prior"], float), 0.0, None)   # rounding: >= 0
            lines.append(f"GRACE-FO {sat}: torquer coupling C (SRF) from {len(cp['event_ids'])} events: {det_n} of 9 "
                         f"entries identifiable (information after the offsets / prior: {lam.min():.2g}–{lam.max():.2g}; "
                         f"max |correlation| with an offset {np.max(cp['max_abs_correlation_with_offsets']):.2f}); "
                         "the others held at 0 with the prior's σ, which acc_cal's σ includes.")
    for sat, per_axis in (trims_check or {}).items():
        for ax, r in per_axis.items():
            lines.append(f"GRACE-FO {sat}: trims on SRF {ax}: estimated/commanded jump {r['ratio']:.3f} ± "
                         f"{r['sigma']:.3f} ({r['n_trims']} trims; 1 + s_lin − s_ang to first order).")
    return lines


def weighting_line(sat: str, cal: dict) -> str:
    """The report's sentence on how acc_cal's K was weighed against the scale budget.

    Parameters
    ----------
    sat : str
        The satellite letter.
    cal : dict
        :func:`weighed_calibration` (``K``, ``sigma_K``, ``weighting``).

    Returns
    -------
    str
        One sentence: the method, and per AF axis the weighed scale with σ and the measured
        one's weight, or that the data put it outside the budget (its z and α).
    """
    w = cal.get("weighting") or {"method": "weak"}
    if w["method"] != "scale_budget":
        return (f"GRACE-FO {sat}: acc_cal uses the measured K (mission.k_prior weak: the data and the weak prior "
                f"±{cal.get('prior_scale_sigma', float('nan')):g} alone).")
    dg, sd = np.diag(cal["K"]), np.diag(cal["sigma_K"])
    parts = []
    for a, v, s, ok, z, wt in zip("xyz", dg, sd, w["within_budget"], w["z"], w["measured_weight"]):
        parts.append(f"{a} {v:.4f} ± {s:.4f} (measured weight {wt:.2f})" if ok else
                     f"{a} {v:.4f} ± {s:.4f} (outside the budget, |z| = {abs(z):.1f}: as measured)")
    return (f"GRACE-FO {sat}: acc_cal's K weighed against the ACC scale budget ±{100 * w['budget_sigma']:.2g} % "
            f"(estimate.scale_factor_sigma) by information, an axis kept as measured where the data reject the "
            f"budget at α = {w['false_alarm']:g} (mission.k_prior scale_budget): " + ", ".join(parts) + ".")


def trim_scale_ratio(estimated_um, sigma_um, commanded_um) -> tuple[float, float]:
    """Ratio of an estimated jump to the commanded trim, and its σ.

    1 + s_lin − s_ang to first order (d ∝ (1 + s_lin)/(1 + s_ang)), if the trim moved the CoM by
    exactly the commanded amount. σ = σ_jump / |commanded| (the commanded amount taken as exact).

    Parameters
    ----------
    estimated_um : float
        Estimated jump across the trim (µm).
    sigma_um : float
        Its σ (µm).
    commanded_um : float
        Commanded trim (µm).

    Returns
    -------
    ratio : float
        estimated / commanded; NaN when the commanded amount is zero or not finite.
    sigma : float
        Its σ; NaN likewise.
    """
    c = float(commanded_um)
    if not math.isfinite(c) or c == 0.0:
        return float("nan"), float("nan")
    return float(estimated_um) / c, float(sigma_um) / abs(c)


def trim_scale_check(trims_tab) -> tuple:
    """The trims as an external scale check of the calibrated solution.

    Per trim (trims.csv rows of :func:`cmoffset.mission.aggregate.trims_table`): the ratio
    estimated/commanded and its σ (:func:`trim_scale_ratio`), and their inverse-variance weighted
    mean per axis (a scale check that owes nothing to SCA1B).

    Parameters
    ----------
    trims_tab : pandas.DataFrame or None
        trims.csv rows: ``axis``, ``estimated_um``, ``sigma_um``, ``commanded_interval_um``.

    Returns
    -------
    table : pandas.DataFrame
        ``trims_tab`` with ``ratio`` and ``ratio_sigma`` (empty when there are no trims).
    summary : dict
        {axis: {``ratio``, ``sigma``, ``n_trims``}} over the trims with a finite, positive σ.
    """
    import pandas as pd

    df = trims_tab.copy() if trims_tab is not None and len(trims_tab) else pd.DataFrame()
    if df.empty:
        return df, {}
    rs = [trim_scale_ratio(e, s, c) for e, s, c in zip(df["estimated_um"], df["sigma_um"], df["commanded_interval_um"])]
    df["ratio"] = [r for r, _ in rs]
    df["ratio_sigma"] = [s for _, s in rs]
    summary = {}
    for ax, g in df.groupby("axis"):
        ok = np.isfinite(g["ratio"]) & np.isfinite(g["ratio_sigma"]) & (g["ratio_sigma"] > 0)
        if ok.any():
            w = 1.0 / g.loc[ok, "ratio_sigma"] ** 2
            summary[ax] = {"ratio": float(np.sum(w * g.loc[ok, "ratio"]) / np.sum(w)),
                           "sigma": float(1.0 / np.sqrt(np.sum(w))), "n_trims": int(ok.sum())}
    return df, summary
