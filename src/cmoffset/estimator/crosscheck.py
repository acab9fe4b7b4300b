"""The sub-manoeuvre windows found from the ACC alone, held against what else says when they were.

The windows come from the accelerometer (:mod:`cmoffset.estimator.windows`). Two independent records say
when the torquers were driven: the operators' log (TN-01a_SCE, the manoeuvre start times to the
minute, UTC, :mod:`cmoffset.io.sce`) and the MAG1B torquer currents (the bursts of
:func:`cmoffset.estimator.windows.mag1b_bursts`). Each window is matched to both; every disagreement (a
window the log does not list, a logged manoeuvre without a window, a different kind, a start
further off than the tolerance) is reported per window, never used to move a window. The ACC1A
large-range mode (qualflg bit 4), in which the accelerometer's noise is far higher, is counted
per window as well.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from cmoffset.estimator.windows import pair_by_start

log = logging.getLogger(__name__)


def match_manoeuvres(windows: pd.DataFrame, manoeuvres, tolerance_s: float) -> tuple[list[dict], list[dict]]:
    """Each ACC window against the SCE's manoeuvre starts (nearest start, each manoeuvre used once).

    A window and a manoeuvre match when their starts differ by less than ``tolerance_s``; the
    closest pairs are taken first. The SCE gives minutes (UTC, converted to GPS), so a difference
    of up to about a minute is the log's resolution, not a disagreement.

    Parameters
    ----------
    windows : pandas.DataFrame
        The ACC windows (``kind``, ``start``, ``stop``; GPS s).
    manoeuvres : list of dict
        The event's manoeuvres from the SCE (``kind``, ``start_gps``, optional ``stop_gps``, ``line``).
    tolerance_s : float
        Largest start difference of a match (s; ``events.match_tolerance_s``).

    Returns
    -------
    per_window : list of dict
        One per window (in order): ``window`` (position), ``kind``, ``start``, ``sce_kind``,
        ``sce_start_gps``, ``sce_line``, ``dt_sce_s`` (window start - SCE start; None without a
        match), ``problems`` (list of str).
    sce_only : list of dict
        The manoeuvres without a window (``kind``, ``start_gps``, ``line``).
    """
    mans = [m for m in (manoeuvres or []) if m.get("start_gps") is not None and np.isfinite(float(m["start_gps"]))]
    win_of = pair_by_start(windows["start"].to_numpy(float) if len(windows) else [],
                           [m["start_gps"] for m in mans], tolerance_s)
    man_of = {j: i for i, j in win_of.items()}
    per = []
    for i, (_, w) in enumerate(windows.iterrows()):
        row = {"window": i, "kind": str(w["kind"]), "start": float(w["start"]), "sce_kind": None,
               "sce_start_gps": None, "sce_line": None, "dt_sce_s": None, "problems": []}
        if i in win_of:
            m = mans[win_of[i]]
            row.update(sce_kind=str(m["kind"]), sce_start_gps=float(m["start_gps"]), sce_line=m.get("line"),
                       dt_sce_s=float(w["start"]) - float(m["start_gps"]))
            if str(m["kind"]).lower() != str(w["kind"]).lower():
                row["problems"].append(f"the SCE logs a {m['kind']} manoeuvre here (line {m.get('line')}), "
                                       f"the ACC shows {w['kind']}")
        elif mans:
            row["problems"].append(f"no SCE manoeuvre within {tolerance_s:g} s of its start")
        per.append(row)
    sce_only = [{"kind": m["kind"], "start_gps": float(m["start_gps"]), "line": m.get("line")}
                for j, m in enumerate(mans) if j not in man_of]
    return per, sce_only


def window_crosscheck(windows: pd.DataFrame, manoeuvres=None, mag1b: dict | None = None, acc_ds=None,
                      tolerance_s: float = 300.0) -> dict:
    """The per-window report of ``windows.json``: SCE manoeuvres, MAG1B bursts, ACC large-range mode.

    Parameters
    ----------
    windows : pandas.DataFrame
        The ACC windows (``kind``, ``start``, ``stop``; GPS s).
    manoeuvres : list of dict, optional
        The event's SCE manoeuvres (:func:`match_manoeuvres`); None or empty: not checked.
    mag1b : dict, optional
        The MAG1B comparison of :func:`cmoffset.estimator.windows.compare_with_mag1b` (``matched``,
        ``acc_only``, ``mag1b_only``); None: no MAG1B.
    acc_ds : xarray.Dataset, optional
        The event's ACC1A; its ``large_range_mode(time)`` (qualflg bit 4), where present, is
        counted per window.
    tolerance_s : float, optional
        Largest start difference of a match, SCE or MAG1B (s); default 300.

    Returns
    -------
    dict
        ``windows``: one dict per window (:func:`match_manoeuvres` fields plus ``dt_mag1b_s``
        (window start - burst start), ``large_range_fraction``); ``sce_only`` (logged
        manoeuvres without a window); ``mag1b_only`` (bursts without a window); ``n_problems``;
        ``checked`` (which records were available).
    """
    per, sce_only = match_manoeuvres(windows, manoeuvres, tolerance_s)
    by_win = {p["window"]: p for p in (mag1b or {}).get("matched", [])}
    lrm = None
    if acc_ds is not None and "large_range_mode" in getattr(acc_ds, "data_vars", {}):
        lrm = (np.asarray(acc_ds["time"].values, float), np.asarray(acc_ds["large_range_mode"].values, bool))
    for row, (_, w) in zip(per, windows.iterrows()):
        row["dt_mag1b_s"] = None
        if mag1b is not None:
            p = by_win.get(row["window"])
            if p is None:
                row["problems"].append("no MAG1B torquer burst overlaps it")
            else:
                row["dt_mag1b_s"] = float(p["d_start_s"])
                if abs(row["dt_mag1b_s"]) >= tolerance_s:
                    row["problems"].append(f"its start is {row['dt_mag1b_s']:+.0f} s off the MAG1B burst's")
        row["large_range_fraction"] = None
        if lrm is not None:
            t, flag = lrm
            m = (t >= float(w["start"])) & (t <= float(w["stop"]))
            row["large_range_fraction"] = float(flag[m].mean()) if m.any() else None
            if row["large_range_fraction"]:
                row["problems"].append(f"ACC in large-range mode for {100 * row['large_range_fraction']:.0f} % of "
                                       "it (qualflg bit 4: far higher noise)")
    out = {"windows": per, "sce_only": sce_only,
           "mag1b_only": list((mag1b or {}).get("mag1b_only", [])),
           "checked": {"sce": bool(manoeuvres), "mag1b": mag1b is not None, "large_range_mode": lrm is not None}}
    out["n_problems"] = int(sum(len(r["problems"]) for r in per) + len(sce_only) + len(out["mag1b_only"]))
    for r in per:
        for msg in r["problems"]:
            log.warning("window %d (%s at %.0f): %s", r["window"], r["kind"], r["start"], msg)
    for m in sce_only:
        log.warning("SCE manoeuvre without an ACC window: %s at %.0f (line %s)", m["kind"], m["start_gps"], m["line"])
    return out


def windows_missing(manoeuvres, acc_solution: dict | None = None, status: str = "ok", reason: str = "",
                    match_s: float = 1e-3) -> list[dict]:
    """Each manoeuvre that the log or MAG1B names and the ACC solution lacks, and why.

    A named manoeuvre (windows.json ``manoeuvres``, :func:`cmoffset.estimator.windows.manoeuvre_outcomes`)
    is missing when no window holds it (its cause: "not found in the ACC", "data gap"), when its
    window was dropped by the solution ("dropped: <the solution's reason>"), or when the event has
    no solution ("no solution: <status>: <reason>").

    Parameters
    ----------
    manoeuvres : list of dict or None
        The named manoeuvres with their outcome (``source``, ``kind``, ``start_gps``, ``stop_gps``,
        ``sce_line``, ``window_start``, ``cause``; ``snr``, ``threshold`` where searched).
    acc_solution : dict, optional
        estimate.json ``acc`` (``windows_used``, ``windows_dropped`` with ``start`` and ``reason``);
        None: the event has no solution.
    status, reason : str, optional
        The event's status and reason, for an event without a solution; default "ok", "".
    match_s : float, optional
        Largest difference of a window's start in windows.json and in the solution (s; both
        are the same number written twice); default 1e-3.

    Returns
    -------
    list of dict
        ``time_gps`` (the burst's start, or the log's; None where the log gives no time),
        ``kind``, ``source`` (sce | mag1b), ``cause``, ``sce_line``, ``window_start`` (the dropped
        window's, else None) and, where the ACC was searched, ``snr`` and ``threshold``; in the
        order of ``manoeuvres``.
    """
    used = [float(w["start"]) for w in (acc_solution or {}).get("windows_used", [])]
    dropped = [(float(w["start"]), str(w.get("reason", ""))) for w in (acc_solution or {}).get("windows_dropped", [])]
    out = []
    for m in manoeuvres or []:
        ws = m.get("window_start")
        cause = m.get("cause")
        if cause is None and ws is not None:
            if acc_solution is None:
                cause = f"no solution: {status}" + (f": {reason}" if reason else "")
            elif any(abs(float(ws) - u) < match_s for u in used):
                continue
            else:
                why = [r for s, r in dropped if abs(float(ws) - s) < match_s]
                cause = f"dropped: {why[0]}" if why else "dropped: not in the solution's windows"
        elif cause is None:
            cause = "not found in the ACC"
        rec = {"time_gps": m.get("start_gps"), "kind": m.get("kind"), "source": m.get("source"), "cause": cause,
               "sce_line": m.get("sce_line"), "window_start": ws if str(cause).startswith(("dropped", "no solution"))
               else None}
        rec.update({k: m[k] for k in ("snr", "threshold") if m.get(k) is not None})
        out.append(rec)
    return out
