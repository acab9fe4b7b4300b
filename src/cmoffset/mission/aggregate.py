"""All events together: the CoM time series, the comparisons and the trims (paper §3.4),
per satellite.

Input: ``results/events/index.csv`` and each event's ``estimate.json``; the JPL values from
the table the user gives (config ``jpl_file``, :mod:`cmoffset.io.jpl`: GRACE-FO's archive holds
none); the trims from the SCE (``results/events/trims_sce.csv``, written by the events step) or,
with ``events.trims_from: trims_files``, from one table per satellite (config ``trims_files``). Output tables follow the results contract of docs/outputs.md; every table that pools events says which satellite (column ``satellite``):
the events of GRACE-FO C and D are never mixed in one RMS, jump or figure panel.

GRACE-FO D's accelerometer degraded about a month after launch (paper §1.1, Behzadpour et
al. 2021): its events are solved like C's, and :func:`acc_degradation_warning` marks them
(events.csv status ``degraded``, the report's banner and summary).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pandas as pd

from cmoffset.config import with_defaults
from cmoffset.timeutil import gps_to_iso, iso_to_gps, utc_to_gps

log = logging.getLogger(__name__)

AXES = ("x", "y", "z")
SATELLITES = ("C", "D")
#: the accelerometer of a satellite is degraded from this date (UTC) on (paper §1.1: "a month
#: after launch", 2018-05-22 + 30 d)
ACC_DEGRADED_FROM = {"D": "2018-06-21"}
CM_COLUMNS = ["event_id", "satellite", "method", "epoch", "frame", "x_um", "y_um", "z_um",
              "sigma_x_um", "sigma_y_um", "sigma_z_um", "n_windows", "status"]


def _nan3(values):
    return [np.nan if v is None else float(v) for v in (values or [None, None, None])]


def trims_paths(value) -> dict[str, str]:
    """The trims table of each satellite, from a mapping or its JSON text.

    The aggregate rule passes ``{"C": path, "D": path}`` as one notebook parameter.

    Parameters
    ----------
    value : dict or str
        A mapping of satellite (C, D) to the path of its trims table, or its JSON text.

    Returns
    -------
    dict of str to str
        {satellite: path}.

    Raises
    ------
    ValueError
        Not a mapping of satellite (C, D) to path.
    """
    try:
        m = json.loads(value) if isinstance(value, str) else dict(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"trims tables: expected a mapping of satellite {SATELLITES} to path, got {value!r}") from exc
    bad = [k for k in m if k not in SATELLITES] if isinstance(m, dict) else []
    if not isinstance(m, dict) or bad:
        raise ValueError(f"trims tables: expected a mapping of satellite {SATELLITES} to path, got {value!r}")
    return {str(k): str(v) for k, v in m.items()}


def read_trims_by_satellite(paths) -> dict[str, pd.DataFrame]:
    """Paper Table 2 per satellite: {satellite: :func:`read_trims`} from :func:`trims_paths`.

    Parameters
    ----------
    paths : dict or str
        {satellite: path of its trims table}, or its JSON text (:func:`trims_paths`).

    Returns
    -------
    dict of str to pandas.DataFrame
        Each satellite's trims table (:func:`read_trims`).

    Raises
    ------
    ValueError
        From :func:`trims_paths`: not a mapping of satellite to path.
    Level1FormatError
        From :func:`read_trims`: a table lacks a column.
    """
    return {sat: read_trims(p) for sat, p in trims_paths(paths).items()}


def trims_of(trims, satellite: str) -> pd.DataFrame | None:
    """One satellite's trims from a per-satellite mapping, or a single table.

    A satellite without a table in the mapping has none; a single table is used for every
    satellite (constructed tests).

    Parameters
    ----------
    trims : dict of str to pandas.DataFrame, or pandas.DataFrame, or None
        {satellite: trims table} (:func:`read_trims_by_satellite`), or one table.
    satellite : str
        "C" or "D".

    Returns
    -------
    pandas.DataFrame or None
        The satellite's trims table, or None when it has none.
    """
    if isinstance(trims, dict):
        return trims.get(str(satellite))
    return trims


def satellites_of(table: pd.DataFrame) -> list[str]:
    """The satellites a results table holds, in order C, D.

    Parameters
    ----------
    table : pandas.DataFrame or None
        A table with a column ``satellite`` (e.g. cm_offsets.csv, index.csv).

    Returns
    -------
    list of str
        The distinct satellites, sorted; empty for None, an empty table or one without the column.
    """
    if table is None or not len(table) or "satellite" not in table:
        return []
    return sorted(table["satellite"].astype(str).unique())


def acc_degradation_warning(satellite: str, epoch_gps: float) -> str:
    """The warning for an event whose accelerometer is degraded, else ''.

    GRACE-FO D's accelerometer is degraded from :data:`ACC_DEGRADED_FROM` (UTC) on (paper §1.1,
    Behzadpour et al. 2021).

    Parameters
    ----------
    satellite : str
        "C" or "D".
    epoch_gps : float
        The event's time (GPS s past J2000).

    Returns
    -------
    str
        The warning text, or '' when the satellite's accelerometer is not degraded at that time.
    """
    since = ACC_DEGRADED_FROM.get(str(satellite))
    if since is None or float(epoch_gps) < utc_to_gps(since):
        return ""
    return (f"GRACE-FO {satellite} accelerometer degraded since about {since} (paper §1.1; Behzadpour et al. "
            "2021): its noise is far above C's and its offsets are not for use")


def load_estimate(path) -> dict | None:
    """An event's estimate.json, or None when it is absent (failed or not run).

    Parameters
    ----------
    path : str or Path
        Path of the event's ``estimate.json``.

    Returns
    -------
    dict or None
        The parsed JSON, or None when the file does not exist.
    """
    path = Path(path)
    if not path.exists():
        return None
    return json.loads(path.read_text())


def sce_trims_by_satellite(path, satellites=None) -> dict[str, pd.DataFrame]:
    """The commanded trims the events step found (``results/events/trims_sce.csv``: the SOE's MTEA moves
    and the SCE's stated trims, :func:`cmoffset.io.coverage.commanded_trims`), per satellite, as :func:`read_trims`
    gives them.

    Parameters
    ----------
    path : str or Path
        The events step's trims table (columns satellite, date, axis, amount_um, frame, ...).
    satellites : iterable of str, optional
        The satellites to return (each gets a table, empty when the SCE states no trim of it);
        default: those in the file.

    Returns
    -------
    dict of str to pandas.DataFrame
        {satellite: trims table with ``gps``}.
    """
    tab = read_trims(path)
    tab["satellite"] = tab["satellite"].astype(str)
    sats = sorted(tab["satellite"].unique()) if satellites is None else list(satellites)
    return {s: tab[tab["satellite"] == s].drop(columns="satellite").reset_index(drop=True) for s in sats}


def run_trims(cfg: dict, sce_trims_csv, trims_csvs, satellites) -> tuple[dict[str, pd.DataFrame], str]:
    """The trims a run uses, from where ``events.trims_from`` says (default: the SOE's MTEA moves).

    Parameters
    ----------
    cfg : dict
        The configuration (``events.trims_from``: ``mtea``, ``sce`` (both: the events step's table) or
        ``trims_files``).
    sce_trims_csv : str or Path
        The trims the SCE states (:func:`sce_trims_by_satellite`).
    trims_csvs : dict or str
        {satellite: trims table}, or its JSON (:func:`trims_paths`).
    satellites : iterable of str
        The run's satellites.

    Returns
    -------
    trims : dict of str to pandas.DataFrame
        {satellite: trims table}.
    source : str
        Where they came from, for the record (``SCE (...)`` or ``trims_files``).
    """
    src = with_defaults(cfg, "events")["trims_from"]
    if src == "trims_files":
        return read_trims_by_satellite(trims_csvs), "trims_files (config)"
    return sce_trims_by_satellite(sce_trims_csv, satellites), f"{src} ({sce_trims_csv})"


def cm_offset_rows(event: dict, estimate: dict | None, jpl: tuple | None) -> list[dict]:
    """Rows of cm_offsets.csv for one event: methods acc, sca1b (from estimate.json) and jpl.

    The reported 1σ of acc and sca1b is ``sigma_total_srf_um`` (the residual-correlation-aware
    noise σ combined with the ACC scale-factor budget) where the estimate gives it, else
    ``sigma_srf_um``. The epoch is the middle of the event (ISO, GPS scale); the frame SRF.

    Parameters
    ----------
    event : dict
        The event's row of index.csv (``event_id``, ``satellite``, ``start_gps``, ``stop_gps``).
    estimate : dict or None
        The event's estimate.json (:func:`load_estimate`); None: acc and sca1b rows with status
        ``missing``.
    jpl : JplPairing or tuple or None
        The JPL value: a :class:`cmoffset.io.jpl.JplPairing` (one without a value gives a jpl row
        with status ``unpaired: <reason>`` or ``unavailable: <reason>``), or a ``(t_gps,
        d_srf_m)`` pair (d in m, SRF); None: no jpl row.

    Returns
    -------
    list of dict
        Two or three rows with the columns :data:`CM_COLUMNS` (offsets and σ in µm, SRF; NaN
        where a solution is missing).
    """
    epoch = gps_to_iso(0.5 * (event["start_gps"] + event["stop_gps"]))
    base = {"event_id": event["event_id"], "satellite": event["satellite"], "epoch": epoch, "frame": "SRF"}
    rows = []
    for method in ("acc", "sca1b"):
        sol = (estimate or {}).get(method)
        if sol is None:
            status = "missing" if estimate is None else (estimate.get("status") or "not_run")
            d, s, n = [np.nan] * 3, [np.nan] * 3, 0
        else:
            # The reported 1σ: residual-correlation-aware noise σ combined with the ACC
            # scale-factor budget (estimate.scale_factor_sigma) where the estimator gives it.
            d = _nan3(sol.get("d_srf_um"))
            s = _nan3(sol.get("sigma_total_srf_um") or sol.get("sigma_srf_um"))
            n, status = len(sol.get("windows_used", [])), sol.get("status", "ok")
        rows.append({**base, "method": method, "x_um": d[0], "y_um": d[1], "z_um": d[2],
                     "sigma_x_um": s[0], "sigma_y_um": s[1], "sigma_z_um": s[2],
                     "n_windows": n, "status": status})
    if jpl is not None and getattr(jpl, "paired", True) is False:
        # no JPL value for this event (cmoffset.io.jpl.pair_jpl): say why
        reason = str(jpl.reason)
        status = reason if reason.startswith("unavailable:") else f"unpaired: {reason}"
        rows.append({**base, "method": "jpl", "x_um": np.nan, "y_um": np.nan, "z_um": np.nan,
                     "sigma_x_um": np.nan, "sigma_y_um": np.nan, "sigma_z_um": np.nan,
                     "n_windows": 0, "status": status})
    elif jpl is not None:
        d_m = jpl.d_srf_m if hasattr(jpl, "d_srf_m") else jpl[1]
        d = np.asarray(d_m, dtype=float) * 1e6
        sig = getattr(jpl, "sigma_srf_m", None)
        s = [np.nan] * 3 if sig is None else list(np.asarray(sig, float) * 1e6)
        rows.append({**base, "method": "jpl", "x_um": d[0], "y_um": d[1], "z_um": d[2],
                     "sigma_x_um": s[0], "sigma_y_um": s[1], "sigma_z_um": s[2],
                     "n_windows": 0, "status": "ok"})
    return rows


def cm_offsets_table(index: pd.DataFrame, results_dir, jpl=None, trims=None,
                     jpl_max_age_d: float | None = None) -> pd.DataFrame:
    """cm_offsets.csv: one row per event and method (acc | sca1b | jpl).

    The JPL row is the jpl_file value paired by :func:`cmoffset.io.jpl.pair_jpl` (valid from
    within ``jpl_max_age_d`` of the event's stop, no trim of ``trims`` in between, before the
    satellite's next event); an event without one gets a jpl row with status ``unpaired:
    <reason>``, or ``unavailable: <reason>`` when no table was given.

    Parameters
    ----------
    index : pandas.DataFrame
        The events index (results/events/index.csv: ``event_id``, ``satellite``,
        ``start_gps``, ``stop_gps``).
    results_dir : str or Path
        The results folder; each event's estimate is ``events/<event_id>/estimate.json`` in it.
    jpl : pandas.DataFrame or None, optional
        The jpl_file (:func:`cmoffset.io.jpl.read_jpl_table`); None: the jpl rows say
        ``unavailable: ...``.
    trims : dict of str to pandas.DataFrame, or pandas.DataFrame, optional
        {satellite: trims table} (:func:`read_trims_by_satellite`), or one table.
    jpl_max_age_d : float, optional
        Largest delay of the value's validity start after the event's stop (days); default
        :data:`cmoffset.io.jpl.JPL_MAX_AGE_D`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`CM_COLUMNS`, offsets and σ in µm (SRF).
    """
    from cmoffset.io.jpl import JPL_MAX_AGE_D, pair_jpl

    max_age = JPL_MAX_AGE_D if jpl_max_age_d is None else float(jpl_max_age_d)
    rows = []
    for _, ev in index.iterrows():
        est = load_estimate(Path(results_dir) / "events" / ev["event_id"] / "estimate.json")
        tr = trims_of(trims, ev["satellite"])
        trim_gps = [] if tr is None or not len(tr) else list(tr["gps"])
        later = index[(index["satellite"] == ev["satellite"]) & (index["start_gps"] > ev["start_gps"])]
        nxt = float(later["start_gps"].min()) if len(later) else None
        pairing = pair_jpl(jpl, ev["satellite"], ev["stop_gps"], max_age, trim_gps, nxt,
                           event_start_gps=ev["start_gps"])
        if not pairing.paired and jpl is not None:
            log.info("%s: no JPL value paired (%s)", ev["event_id"], pairing.reason)
        rows += cm_offset_rows(ev.to_dict(), est, pairing)
    return pd.DataFrame(rows, columns=CM_COLUMNS)


def truth_rows(index: pd.DataFrame, truth: dict) -> pd.DataFrame:
    """The simulated truth as cm_offsets rows (method 'truth'); only for source=synthetic.

    Parameters
    ----------
    index : pandas.DataFrame
        The events index (``event_id``, ``satellite``, ``start_gps``, ``stop_gps``).
    truth : dict
        The simulation's truth: ``events``, a list of {``event_id``, ``d_srf_m`` (m, SRF),
        ``windows``}.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`CM_COLUMNS`, one row per event of ``index`` with a truth (µm, σ = 0,
        status ``truth``).
    """
    by_id = {e["event_id"]: e for e in truth["events"]}
    rows = []
    for _, ev in index.iterrows():
        t = by_id.get(ev["event_id"])
        if t is None:
            continue
        d = np.asarray(t["d_srf_m"]) * 1e6
        rows.append({"event_id": ev["event_id"], "satellite": ev["satellite"], "method": "truth",
                     "epoch": gps_to_iso(0.5 * (ev["start_gps"] + ev["stop_gps"])), "frame": "SRF",
                     "x_um": d[0], "y_um": d[1], "z_um": d[2], "sigma_x_um": 0.0, "sigma_y_um": 0.0,
                     "sigma_z_um": 0.0, "n_windows": len(t.get("windows", [])), "status": "truth"})
    return pd.DataFrame(rows, columns=CM_COLUMNS)


def wide(cm: pd.DataFrame, method: str) -> pd.DataFrame:
    """One method's offsets indexed by event, usable rows only (status ok or truth).

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets rows (:func:`cm_offsets_table`, :func:`truth_rows`).
    method : str
        acc, sca1b, jpl or truth.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``event_id``: ``x_um``, ``y_um``, ``z_um``, ``sigma_x_um``, ``sigma_y_um``,
        ``sigma_z_um``, ``epoch``.
    """
    sub = cm[(cm["method"] == method) & cm["status"].isin(["ok", "truth"])]
    return sub.set_index("event_id")[[f"{a}_um" for a in AXES] + [f"sigma_{a}_um" for a in AXES] + ["epoch"]]


def rms_difference(cm: pd.DataFrame, a: str, b: str, before_gps: float | None = None) -> list[dict]:
    """RMS of (a - b) per SRF axis over the events where both exist (the paper's 'RMS').

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets rows (:func:`cm_offsets_table`).
    a, b : str
        The two methods (acc, sca1b, jpl, truth).
    before_gps : float, optional
        Only the events whose epoch (ISO, GPS scale) is before this GPS time.

    Returns
    -------
    list of dict
        One per axis x, y, z: ``axis``, ``rms_um`` and ``mean_um`` of a - b (µm; NaN without a
        common event) and ``n_events``.
    """
    wa, wb = wide(cm, a), wide(cm, b)
    common = wa.index.intersection(wb.index)
    if before_gps is not None:
        common = [e for e in common if iso_to_gps(wa.loc[e, "epoch"]) < before_gps]
    out = []
    for ax in AXES:
        diff = (wa.loc[common, f"{ax}_um"] - wb.loc[common, f"{ax}_um"]).dropna() if len(common) else pd.Series(dtype=float)
        out.append({"axis": ax, "rms_um": float(np.sqrt(np.mean(diff**2))) if len(diff) else np.nan,
                    "mean_um": float(diff.mean()) if len(diff) else np.nan, "n_events": int(len(diff))})
    return out


def comparison_table(cm: pd.DataFrame, cfg: dict, with_truth: bool = False) -> pd.DataFrame:
    """comparison.csv: RMS per pair and axis, the paper's numbers beside ours.

    acc-jpl is given over the events before ``paper.jpl_before`` (2021-10, as in the paper)
    and over all events. Per satellite (column ``satellite``); the paper's RMS (GRACE-FO C)
    stand beside C's rows only.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets rows (:func:`cm_offsets_table`, with :func:`truth_rows` for synthetic data).
    cfg : dict
        The configuration; its ``paper`` section gives ``jpl_before`` (UTC date, default
        2021-10-01), ``rms_acc_sca1b_um`` and ``rms_acc_jpl_um`` (µm per axis).
    with_truth : bool, optional
        Add the pairs acc-truth, sca1b-truth and jpl-truth.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COMPARISON_COLUMNS` (RMS and mean in µm).
    """
    return pd.concat([_comparison_one(cm[cm["satellite"].astype(str) == sat], cfg, with_truth, sat)
                      for sat in satellites_of(cm) or ["C"]], ignore_index=True)


COMPARISON_COLUMNS = ["satellite", "pair", "subset", "axis", "rms_um", "mean_um", "n_events", "paper_rms_um"]


def _comparison_one(cm: pd.DataFrame, cfg: dict, with_truth: bool, satellite: str) -> pd.DataFrame:
    """comparison.csv rows of one satellite; the paper's numbers are GRACE-FO C's."""
    paper_all = with_defaults(cfg, "paper")
    paper = paper_all if satellite == "C" else {}
    jpl_before = paper_all["jpl_before"]
    before = utc_to_gps(str(jpl_before))
    pairs = [("acc-sca1b", "acc", "sca1b", None, "all", paper.get("rms_acc_sca1b_um")),
             ("acc-jpl", "acc", "jpl", before, f"before {jpl_before}", paper.get("rms_acc_jpl_um")),
             ("acc-jpl", "acc", "jpl", None, "all", None)]
    if with_truth:
        pairs += [("acc-truth", "acc", "truth", None, "all", None),
                  ("sca1b-truth", "sca1b", "truth", None, "all", None),
                  ("jpl-truth", "jpl", "truth", None, "all", None)]
    rows = []
    for name, a, b, cut, subset, ref in pairs:
        for i, r in enumerate(rms_difference(cm, a, b, cut)):
            rows.append({"satellite": satellite, "pair": name, "subset": subset, **r,
                         "paper_rms_um": (ref[i] if ref else np.nan)})
    return pd.DataFrame(rows, columns=COMPARISON_COLUMNS)


def read_trims(path) -> pd.DataFrame:
    """Paper Table 2: date, axis, amount_um, frame (SRF).

    Parameters
    ----------
    path : str or Path
        A trims table (CSV, ``#`` comments), e.g. ``config/trims_gracefo_c.csv``.

    Returns
    -------
    pandas.DataFrame
        The table with ``axis`` stripped and lower-cased and a column ``gps``: the start of the
        trim's UTC day (GPS s).

    Raises
    ------
    Level1FormatError
        When a column date, axis, amount_um or frame is missing.
    """
    trims = pd.read_csv(path, comment="#")
    missing = {"date", "axis", "amount_um", "frame"} - set(trims.columns)
    if missing:
        from cmoffset.errors import Level1FormatError

        raise Level1FormatError(path, 1, f"missing column(s) {sorted(missing)}", "date,axis,amount_um,frame")
    trims["axis"] = trims["axis"].str.strip().str.lower()
    trims["gps"] = [utc_to_gps(str(d)) for d in trims["date"]]
    return trims


def trims_table(cm: pd.DataFrame, trims, method: str = "acc") -> pd.DataFrame:
    """trims.csv: commanded vs estimated jump across each trim, per satellite.

    Each satellite's own trims are compared against its own events. The jump is the estimate of
    the first event after the trim minus that of the last event before it, its σ the two σ in
    quadrature. Trims that fall between the same two events (e.g. 2018-07-18 and 2018-07-24)
    are compared together: the commanded jump on an axis is the sum of their amounts.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets rows (:func:`cm_offsets_table`).
    trims : dict of str to pandas.DataFrame, or pandas.DataFrame
        {satellite: trims table} (:func:`read_trims_by_satellite`), or one table.
    method : str, optional
        The estimate compared (default acc).

    Returns
    -------
    pandas.DataFrame
        One row per trim: satellite, date, axis, commanded_um, commanded_interval_um,
        estimated_um, sigma_um, difference_um, event_before, event_after, note (µm); empty
        when no satellite has trims.
    """
    tabs = []
    for sat in satellites_of(cm):
        tr = trims_of(trims, sat)
        if tr is None or not len(tr):
            continue
        tab = _trims_one(cm[cm["satellite"].astype(str) == sat], tr, method)
        if len(tab):
            tab.insert(0, "satellite", sat)
            tabs.append(tab)
    return pd.concat(tabs, ignore_index=True) if tabs else pd.DataFrame()


def _trims_one(cm: pd.DataFrame, trims: pd.DataFrame, method: str) -> pd.DataFrame:
    w = wide(cm, method)
    if w.empty:
        return pd.DataFrame()
    t_ev = np.array([iso_to_gps(e) for e in w["epoch"]])
    order = np.argsort(t_ev)
    w, t_ev = w.iloc[order], t_ev[order]
    rows = []
    for _, tr in trims.iterrows():
        i_after = int(np.searchsorted(t_ev, tr["gps"]))
        if i_after == 0 or i_after >= len(t_ev):
            rows.append({"date": tr["date"], "axis": tr["axis"].upper(), "commanded_um": tr["amount_um"],
                         "commanded_interval_um": np.nan, "estimated_um": np.nan, "sigma_um": np.nan,
                         "difference_um": np.nan, "event_before": None, "event_after": None,
                         "note": "no event on both sides"})
            continue
        t0, t1 = t_ev[i_after - 1], t_ev[i_after]
        same = trims[(trims["gps"] > t0) & (trims["gps"] <= t1) & (trims["axis"] == tr["axis"])]
        commanded = float(same["amount_um"].sum())
        before, after = w.iloc[i_after - 1], w.iloc[i_after]
        ax = tr["axis"]
        est = float(after[f"{ax}_um"] - before[f"{ax}_um"])
        sig = float(np.hypot(after[f"sigma_{ax}_um"], before[f"sigma_{ax}_um"]))
        others = trims[(trims["gps"] > t0) & (trims["gps"] <= t1) & (trims["date"] != tr["date"])]
        rows.append({"date": tr["date"], "axis": ax.upper(), "commanded_um": float(tr["amount_um"]),
                     "commanded_interval_um": commanded, "estimated_um": est, "sigma_um": sig,
                     "difference_um": est - commanded, "event_before": w.index[i_after - 1],
                     "event_after": w.index[i_after],
                     "note": ("together with " + ", ".join(others["date"].astype(str))) if len(others) else ""})
    return pd.DataFrame(rows)


def events_table(index: pd.DataFrame, results_dir, cm: pd.DataFrame) -> pd.DataFrame:
    """events.csv (docs/outputs.md): one row per event with its windows, status and reason.

    The status is the acc solution's; the reason of a status other than ok is the one recorded
    by the event's own steps (estimate.json). An event solved with a degraded accelerometer
    (:func:`acc_degradation_warning`) has status ``degraded`` and the warning in its reason.

    Parameters
    ----------
    index : pandas.DataFrame
        The events index (``event_id``, ``satellite``, ``start``, ``stop`` ISO on the GPS
        scale, optionally ``start_gps``).
    results_dir : str or Path
        The results folder holding ``events/<event_id>/windows.csv`` and ``estimate.json``.
    cm : pandas.DataFrame
        cm_offsets rows (:func:`cm_offsets_table`).

    Returns
    -------
    pandas.DataFrame
        Columns event_id, satellite, start, stop, times_from (``text``: the log's times bound the event;
        ``day``: its entry gives none that could be read, the event is its day(s)), n_windows,
        n_windows_missing (the manoeuvres the log or MAG1B name that the solution lacks,
        :func:`estimate_windows_missing`; -1 where estimate.json does not say), status, reason,
        window_checks (:func:`window_check_summary`), information_given_up (:func:`information_given_up`).
    """
    out = index[["event_id", "satellite", "start", "stop"]].copy()
    # where the event's bounds came from: the log's times, or (an entry without readable times) its day(s)
    out["times_from"] = index["times_from"].astype(str) if "times_from" in index else "text"
    n_win, status, reason, checks, given_up, n_missing = [], [], [], [], [], []
    for _, ev in index.iterrows():
        eid = ev["event_id"]
        wpath = Path(results_dir) / "events" / eid / "windows.csv"
        n_win.append(len(pd.read_csv(wpath, comment="#")) if wpath.exists() else 0)
        checks.append(window_check_summary(Path(results_dir) / "events" / eid / "windows.json"))
        given_up.append(information_given_up(load_estimate(Path(results_dir) / "events" / eid / "estimate.json")))
        missing = estimate_windows_missing(load_estimate(Path(results_dir) / "events" / eid / "estimate.json"))
        n_missing.append(-1 if missing is None else len(missing))
        acc = cm[(cm["event_id"] == eid) & (cm["method"] == "acc")]
        status.append(acc["status"].iloc[0] if len(acc) else "missing")
        est = load_estimate(Path(results_dir) / "events" / eid / "estimate.json") or {}
        reason.append("" if status[-1] == "ok" else str(est.get("reason", "")))
        warn = acc_degradation_warning(ev["satellite"], iso_to_gps(str(ev["start"])) if "start_gps" not in ev
                                       else ev["start_gps"])
        if warn:
            status[-1] = "degraded" if status[-1] == "ok" else status[-1]
            reason[-1] = "; ".join(r for r in (warn, reason[-1]) if r)
    out["n_windows"] = n_win
    out["n_windows_missing"] = n_missing
    out["status"] = status
    out["reason"] = reason
    out["window_checks"] = checks
    out["information_given_up"] = given_up
    return out


def estimate_windows_missing(estimate: dict | None) -> list[dict] | None:
    """The manoeuvres the log or MAG1B name that an event's solution lacks (estimate.json).

    Parameters
    ----------
    estimate : dict or None
        The event's estimate.json: ``acc.windows_missing``, or ``windows_missing`` for an event
        without a solution (:func:`cmoffset.estimator.crosscheck.windows_missing`).

    Returns
    -------
    list of dict or None
        The missing manoeuvres (``time_gps``, ``kind``, ``source``, ``cause``, ...); None when
        the estimate does not say (none, or written before the record was kept).
    """
    if not estimate:
        return None
    acc = estimate.get("acc") or {}
    if "windows_missing" in acc:
        return list(acc["windows_missing"] or [])
    if "windows_missing" in estimate:
        return list(estimate["windows_missing"] or [])
    return None


def windows_missing_table(index: pd.DataFrame, results_dir) -> pd.DataFrame:
    """Every event's missing manoeuvres, one row each: what the report lists per event.

    Parameters
    ----------
    index : pandas.DataFrame
        The events index (``event_id``).
    results_dir : str or Path
        The results folder holding ``events/<event_id>/estimate.json``.

    Returns
    -------
    pandas.DataFrame
        Columns event_id, time (ISO, GPS scale; "?" where the log gives no time), kind, source
        (sce | mag1b), cause; empty when nothing is missing.
    """
    rows = []
    for eid in index["event_id"]:
        for m in estimate_windows_missing(load_estimate(Path(results_dir) / "events" / eid / "estimate.json")) or []:
            t = m.get("time_gps")
            rows.append({"event_id": eid, "time": "?" if t is None else gps_to_iso(float(t)),
                         "kind": m.get("kind") or "?", "source": m.get("source"), "cause": m.get("cause")})
    return pd.DataFrame(rows, columns=["event_id", "time", "kind", "source", "cause"])


def information_given_up(estimate: dict | None) -> str:
    """What the ACC solution of an event gave up: the Fisher information of the windows it dropped or
    down-weighted, per SRF axis, beside the Cramér–Rao bound of all windows and of those used.

    Parameters
    ----------
    estimate : dict or None
        The event's estimate.json (its ``acc.information``, :func:`cmoffset.estimator.solution.information_report`).

    Returns
    -------
    str
        ``none`` when every window was used at full weight, else e.g. ``x 0 %, y 9 %, z 4 %: roll at
        2018-06-06T07:52:30 dropped (reason); CRB all 1.6/0.35/1.5, used 1.6/0.38/1.5 um``; ``-`` when
        the estimate has no information report. Either is followed by ``; N named manoeuvre(s)
        without a window (cause): not in the CRB of all windows`` when the log or MAG1B name
        manoeuvres that no window holds (:func:`estimate_windows_missing`).
    """
    info = ((estimate or {}).get("acc") or {}).get("information")
    if not info:
        return "-"
    # the manoeuvres the log or MAG1B name that have no window at all: their information is in no bound
    nowin = [m for m in (estimate_windows_missing(estimate) or []) if not str(m.get("cause", "")).startswith("dropped")]
    missing = (f"; {len(nowin)} named manoeuvre(s) without a window ("
               + ", ".join(sorted({str(m.get('cause')) for m in nowin})) + "): not in the CRB of all windows") if nowin else ""
    lost = [0.0 if v is None else float(v) for v in (info.get("lost_share_srf") or [0, 0, 0])]
    per = [w for w in info.get("per_window", []) if not w.get("used", True) or w.get("variance_factor_af")]
    if not per and max(lost) <= 0.0:
        return "none" + missing

    def fmt(v):
        return "/".join("-" if x is None else f"{float(x):.2g}" for x in (v or [None] * 3))

    what = "; ".join(f"{w['kind']} at {gps_to_iso(w['start'])} "
                     + (f"dropped ({w.get('reason', '')})" if not w.get("used", True)
                        else f"down-weighted (variance x {fmt(w['variance_factor_af'])} per AF axis)")
                     for w in per)
    return (f"x {100 * lost[0]:.0f} %, y {100 * lost[1]:.0f} %, z {100 * lost[2]:.0f} %: {what}; CRB all "
            f"{fmt(info.get('crb_all_windows_srf_um'))}, used {fmt(info.get('crb_used_srf_um'))} um{missing}")


def window_check_summary(windows_json) -> str:
    """One line on how an event's ACC windows compare with the SCE, MAG1B and the ACC mode.

    Parameters
    ----------
    windows_json : str or Path
        The event's windows.json (its ``crosscheck``, :func:`cmoffset.estimator.crosscheck.window_crosscheck`).

    Returns
    -------
    str
        ``agree (SCE, MAG1B)`` (followed by the notes where the physics explains a difference:
        ``; window 5: log: yaw, torquer: Y coil, response: roll (expected at |lat| < 27° for
        this coil, m × B ...)``), the problems found (``window 3: ...; SCE yaw at ... without a
        window``), or ``not checked`` when there is no cross-check.
    """
    p = Path(windows_json)
    doc = json.loads(p.read_text()) if p.exists() else {}
    cc = doc.get("crosscheck")
    if not cc:
        return "not checked"
    used = ", ".join(k.replace("sce", "SCE").replace("mag1b", "MAG1B").replace("large_range_mode", "ACC mode")
                     for k, v in cc.get("checked", {}).items() if v) or "nothing"
    # what the physics explains (a yaw's torquer rolling the satellite more than it yaws it, m × B)
    notes = "".join(f"; window {w['window']}: {'; '.join(w['notes'])}" for w in cc.get("windows", []) if w.get("notes"))
    if not cc.get("n_problems"):
        return f"agree ({used}){notes}"
    parts = [f"window {w['window']}: {'; '.join(w['problems'])}" for w in cc.get("windows", []) if w.get("problems")]
    parts += [f"SCE {m['kind']} at {gps_to_iso(m['start_gps'])} (line {m['line']}) without a window"
              for m in cc.get("sce_only", [])]
    parts += [f"MAG1B burst at {gps_to_iso(b[0])} without a window" for b in cc.get("mag1b_only", [])]
    return " | ".join(parts)


def table2(trims: dict) -> pd.DataFrame:
    """Paper Table 2 (the CoM trim events) of every satellite.

    A satellite whose table is empty or None has no row (the paper lists C's only).

    Parameters
    ----------
    trims : dict of str to pandas.DataFrame
        {satellite: trims table} (:func:`read_trims_by_satellite`).

    Returns
    -------
    pandas.DataFrame
        Columns satellite, date, axis, trim_um (µm), frame.
    """
    rows = [tr[["date", "axis", "amount_um", "frame"]].assign(satellite=sat)
            for sat, tr in sorted(trims.items()) if tr is not None and len(tr)]
    if not rows:
        return pd.DataFrame(columns=["satellite", "date", "axis", "trim_um", "frame"])
    t2 = pd.concat(rows, ignore_index=True).rename(columns={"amount_um": "trim_um"})
    return t2[["satellite", "date", "axis", "trim_um", "frame"]]


def table1(cfg: dict, windows: pd.DataFrame | None = None, index: pd.DataFrame | None = None) -> pd.DataFrame:
    """Paper Table 1 (the manoeuvre scheme), from the config, with what each satellite's data showed.

    Parameters
    ----------
    cfg : dict
        The configuration; its ``windows`` section gives ``period_s`` and ``duration_s``.
    windows : pandas.DataFrame, optional
        All detected windows (:func:`all_windows`: event_id, kind, start, stop).
    index : pandas.DataFrame, optional
        The events index (``event_id``, ``satellite``, ``start_gps``, ``stop_gps``); without it
        one column for C.

    Returns
    -------
    pandas.DataFrame
        Columns item, paper and ``this_run_<satellite>`` per satellite (the median sub-manoeuvre
        duration, the windows per kind and the events' durations seen in the data).
    """
    sats = satellites_of(index) or ["C"]
    df = None
    for sat in sats:
        ix = index[index["satellite"].astype(str) == sat] if index is not None and len(index) else index
        wi = windows
        if windows is not None and len(windows) and ix is not None:
            wi = windows[windows["event_id"].isin(ix["event_id"])]
        one = _table1_one(cfg, wi, ix).rename(columns={"this_run": f"this_run_{sat}"})
        df = one if df is None else df.join(one[[f"this_run_{sat}"]])
    return df


def _table1_one(cfg: dict, windows: pd.DataFrame | None = None, index: pd.DataFrame | None = None) -> pd.DataFrame:
    w = cfg["windows"]
    rows = [
        ("CoM accuracy requirement", "< 0.1 mm on each axis", ""),
        ("Oscillation period", f"{w['period_s']:g} s", ""),
        ("Manoeuvre axes", "roll, pitch, yaw", ""),
        ("Sub-manoeuvre duration", f"{w['duration_s']:g} s", ""),
        ("Event duration", "about 8-12 h", ""),
        ("Actuator", "MTQ (±27.5 A·m²)", ""),
        ("Waveform", "square wave", ""),
        ("CoM trim range", "±2 mm", ""),
    ]
    df = pd.DataFrame(rows, columns=["item", "paper", "this_run"])
    if windows is not None and len(windows):
        dur = (windows["stop"] - windows["start"]).median()
        df.loc[df["item"] == "Sub-manoeuvre duration", "this_run"] = f"{dur:.1f} s (median of {len(windows)} detected)"
        counts = windows["kind"].value_counts().to_dict()
        df.loc[df["item"] == "Manoeuvre axes", "this_run"] = ", ".join(f"{k} ×{v}" for k, v in sorted(counts.items()))
    if index is not None and len(index):
        hours = ((index["stop_gps"] - index["start_gps"]) / 3600.0)
        df.loc[df["item"] == "Event duration", "this_run"] = f"{hours.min():.1f}–{hours.max():.1f} h (SCE campaign spans)"
    return df


def all_windows(index: pd.DataFrame, results_dir) -> pd.DataFrame:
    """The detected windows of every event, one table.

    A windows.csv row whose start or stop is not a number is left out (logged), so that a broken
    file does not break the aggregate; an event without windows.csv has no row.

    Parameters
    ----------
    index : pandas.DataFrame
        The events index (``event_id``).
    results_dir : str or Path
        The results folder holding ``events/<event_id>/windows.csv``.

    Returns
    -------
    pandas.DataFrame
        The windows (GPS s) with a first column ``event_id``; an empty table with columns
        event_id and :data:`cmoffset.estimator.windows.COLUMNS` when there are none.
    """
    from cmoffset.estimator.window_table import COLUMNS, read_windows_csv

    frames = []
    for eid in index["event_id"]:
        p = Path(results_dir) / "events" / eid / "windows.csv"
        if p.exists():
            df = read_windows_csv(p)   # its time-scale note skipped, an older file's columns filled
            for col in ("start", "stop"):   # a broken windows.csv must not break the aggregate
                df[col] = pd.to_numeric(df[col], errors="coerce")
            bad = df[["start", "stop"]].isna().any(axis=1)
            if bad.any():
                log.warning("%s: %d row(s) with non-numeric times left out", p, int(bad.sum()))
                df = df[~bad]
            if len(df):
                df.insert(0, "event_id", eid)
                frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["event_id"] + COLUMNS)
