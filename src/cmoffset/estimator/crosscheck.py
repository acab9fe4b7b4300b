"""The sub-manoeuvre windows held against what else says when they were, and what the solution lacks.

The windows come from the records and the accelerometer (:mod:`cmoffset.estimator.windows`). Two
independent records say when the torquers were driven: the operators' log (TN-01a_SCE, the
manoeuvre start times to the minute, UTC, :mod:`cmoffset.io.sce`) and the MAG1B torquer currents
(the bursts of :func:`cmoffset.estimator.windows.mag1b_bursts`). Each window is matched to both;
every disagreement (a window the log does not list, a logged manoeuvre without a window, a
different kind, a start further off the burst's than the two records' sampling allows) is
reported per window (:func:`window_crosscheck`). Where the physics explains a difference -- a yaw
flown with the Y coil at low latitude moves the satellite more about X than about Z, m × B and
I_xx ≪ I_zz (:func:`kind_agreement`) -- the report says so instead of flagging it. The ACC1A
large-range mode (qualflg bit 4), in which the accelerometer's noise is far higher, is counted per
window as well. :func:`windows_missing` lists each manoeuvre the records name that the event's
solution lacks, and why (estimate.json ``acc.windows_missing``).
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from cmoffset.estimator.pairing import pair_by_start

log = logging.getLogger(__name__)


#: nominal principal moments of inertia of a GRACE-FO satellite about SRF X, Y, Z (kg m²; JPL's
#: GRACE-FO press kit: 115, 517, 571): only for the wording of the cross-check (which rotation a
#: commanded torque should show most), never for the estimate
NOMINAL_INERTIA_KGM2 = (115.0, 517.0, 571.0)
KINDS = ("roll", "pitch", "yaw")     # rotation about SRF X, Y, Z


def magnetic_latitude_deg(field) -> float | None:
    """|Magnetic latitude| of a dipole field from its inclination: tan λ = tan I / 2 = B_z / (2 B_h).

    SRF Z is near the local vertical and X, Y horizontal, so B_h = √(B_x² + B_y²).

    Parameters
    ----------
    field : sequence of 3 float or None
        The field in SRF (any unit; the MAG1B mean over the window).

    Returns
    -------
    float or None
        |λ| (degrees); None without a field.
    """
    if field is None or not np.all(np.isfinite(field)):
        return None
    bx, by, bz = (float(v) for v in field)
    return float(np.degrees(np.arctan2(abs(bz), 2.0 * np.hypot(bx, by))))


def yaw_roll_latitude_band(inertia=NOMINAL_INERTIA_KGM2) -> tuple[float, float]:
    """Where a yaw commanded with the Y coil shows more roll than yaw: λ_lo < |magnetic latitude| < λ_hi.

    The Y coil's torque is m × B = m_y (B_z, 0, -B_x). It is mostly yaw while |B_x| > |B_z|, i.e.
    (dipole field, B_z / B_h = 2 tan λ, B_h along the track of a polar orbit) tan λ < 1/2: λ_hi =
    26.6°. Its roll torque m_y B_z, though the smaller, moves the satellite more about X than the yaw
    torque about Z once |B_z| / I_xx > |B_x| / I_zz, i.e. 2 tan λ > I_xx / I_zz: λ_lo = 5.8° for
    the nominal inertia. Between the two the log says yaw, the torquer is the Y coil, and the ACC
    shows roll: physics (m × B and I_xx ≪ I_zz), not a fault.

    Parameters
    ----------
    inertia : sequence of 3 float, optional
        Principal moments about SRF X, Y, Z (kg m²); default :data:`NOMINAL_INERTIA_KGM2`.

    Returns
    -------
    lo, hi : float
        The band of |magnetic latitude| (degrees).
    """
    ixx, _, izz = (float(v) for v in inertia)
    return float(np.degrees(np.arctan(0.5 * ixx / izz))), float(np.degrees(np.arctan(0.5)))


def expected_response(dipole, field, inertia=NOMINAL_INERTIA_KGM2) -> str | None:
    """The rotation a commanded torque m × B moves the satellite most: argmax |τ_i| / I_i.

    Parameters
    ----------
    dipole : sequence of 3 float
        The commanded dipole direction (SRF; e.g. the locked-in MAG1B currents per axis).
    field : sequence of 3 float or None
        The field (SRF).
    inertia : sequence of 3 float, optional
        Principal moments (kg m²); default :data:`NOMINAL_INERTIA_KGM2`.

    Returns
    -------
    str or None
        roll, pitch or yaw; None without a field or a torque.
    """
    if dipole is None or field is None:
        return None
    tau = np.cross(np.asarray(dipole, float), np.asarray(field, float))
    if not np.all(np.isfinite(tau)) or not np.any(tau):
        return None
    return KINDS[int(np.argmax(np.abs(tau) / np.asarray(inertia, float)))]


def kind_agreement(log_kind: str, line, response: str, torquer: dict | None = None) -> tuple[str | None, str | None]:
    """The log's kind against the ACC's response (and the torquer's command): a problem, or why it is physics.

    Where they differ the physics may explain it: a yaw is flown at low latitude with the Y coil,
    whose small roll torque moves the satellite more than its yaw torque (:func:`yaw_roll_latitude_band`);
    with MAG1B, the commanded torque m × B of the coil and the measured field over the nominal
    inertia (:func:`expected_response`) says which rotation should lead. Then the wording says so
    ("log: yaw, torquer: Y coil, response: roll (expected at |lat| < 27° for this coil, m × B:
    ...)"); otherwise it is a problem.

    Parameters
    ----------
    log_kind : str
        The SCE's kind.
    line : int or None
        Its line in the SCE.
    response : str
        The rotation the ACC shows most (windows.csv ``response_axis``).
    torquer : dict, optional
        What MAG1B commanded (``coil``, ``kind``: the torque's axis, ``dipole_mA``, ``field_uT``;
        :func:`cmoffset.estimator.windows.torquer_command`).

    Returns
    -------
    problem : str or None
        A disagreement no physics explains.
    note : str or None
        The wording where the physics explains it (or the log, torquer and response agree with a
        torquer given).
    """
    log_kind, response = str(log_kind).lower(), str(response).lower()
    coil = (torquer or {}).get("coil")
    cmd = (torquer or {}).get("kind")
    head = f"log: {log_kind}" + (f", torquer: {coil} coil" if coil else "") + f", response: {response}"
    if cmd and cmd != log_kind:
        return (f"the SCE logs a {log_kind} manoeuvre here (line {line}), the torquer ({coil} coil, m × B) "
                f"commanded a {cmd}; the ACC shows {response}"), None
    if log_kind == response:
        return None, (head if coil else None)
    lo, hi = yaw_roll_latitude_band()
    lat = magnetic_latitude_deg((torquer or {}).get("field_uT"))
    if log_kind == "yaw" and response == "roll" and coil in (None, "Y"):
        # the torque is a yaw below λ_hi; that its roll leads the response says the satellite's
        # I_xx / I_zz is below 2 tan λ (λ_lo is only the nominal inertia's value of that bound)
        if lat is None or lat <= hi:
            where = f"; the MAG1B field gives |magnetic latitude| {lat:.0f}°" if lat is not None else ""
            return None, (f"{head} (expected at |lat| < {hi:.0f}° for "
                          f"{'this coil' if coil else 'the Y coil a yaw is flown with'}, m × B: the roll torque "
                          f"m_y B_z is the smaller, but I_xx ≈ I_zz / {NOMINAL_INERTIA_KGM2[2] / NOMINAL_INERTIA_KGM2[0]:.0f} "
                          f"makes it lead above ~{lo:.0f}°{where})")
    exp = expected_response((torquer or {}).get("dipole_mA"), (torquer or {}).get("field_uT"))
    if exp is not None and exp == response:
        return None, f"{head} (expected for this coil and the MAG1B field: m × B over the inertia leads about {response})"
    return f"the SCE logs a {log_kind} manoeuvre here (line {line}), the ACC shows {response}" + (
        f" (torquer: {coil} coil)" if coil else ""), None


def match_manoeuvres(windows: pd.DataFrame, manoeuvres, tolerance_s: float,
                     torquers: dict | None = None) -> tuple[list[dict], list[dict]]:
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
    torquers : dict, optional
        {window position: what MAG1B commanded over it} (:func:`kind_agreement`).

    Returns
    -------
    per_window : list of dict
        One per window (in order): ``window`` (position), ``kind``, ``response_axis``, ``start``,
        ``sce_kind``, ``sce_start_gps``, ``sce_line``, ``dt_sce_s`` (window start - SCE start; None
        without a match), ``kind_note`` (the log's kind, the torquer and the response where the
        physics explains their difference, :func:`kind_agreement`), ``problems`` (list of str).
    sce_only : list of dict
        The manoeuvres without a window (``kind``, ``start_gps``, ``line``).
    """
    mans = [m for m in (manoeuvres or []) if m.get("start_gps") is not None and np.isfinite(float(m["start_gps"]))]
    win_of = pair_by_start(windows["start"].to_numpy(float) if len(windows) else [],
                           [m["start_gps"] for m in mans], tolerance_s)
    man_of = {j: i for i, j in win_of.items()}
    per = []
    for i, (_, w) in enumerate(windows.iterrows()):
        # the response: what the ACC shows (the kind may come from the log or the torquer)
        resp = w.get("response_axis")
        resp = str(w["kind"]) if resp is None or (isinstance(resp, float) and np.isnan(resp)) else str(resp)
        row = {"window": i, "kind": str(w["kind"]), "response_axis": resp, "start": float(w["start"]),
               "sce_kind": None, "sce_start_gps": None, "sce_line": None, "dt_sce_s": None, "kind_note": None,
               "problems": []}
        if i in win_of:
            m = mans[win_of[i]]
            row.update(sce_kind=str(m["kind"]), sce_start_gps=float(m["start_gps"]), sce_line=m.get("line"),
                       dt_sce_s=float(w["start"]) - float(m["start_gps"]))
            problem, row["kind_note"] = kind_agreement(m["kind"], m.get("line"), resp, (torquers or {}).get(i))
            if problem:
                row["problems"].append(problem)
        elif mans:
            row["problems"].append(f"no SCE manoeuvre within {tolerance_s:g} s of its start")
        per.append(row)
    sce_only = [{"kind": m["kind"], "start_gps": float(m["start_gps"]), "line": m.get("line")}
                for j, m in enumerate(mans) if j not in man_of]
    return per, sce_only


#: how far an ACC window's start and its MAG1B burst's may differ by their sampling alone: half a
#: 2 Hz MAG1B sample, half a 10 Hz ACC sample and the 0.02 s grid of the ACC's phase search (s)
EDGE_AGREEMENT_S = 0.25 + 0.05 + 0.02


def window_crosscheck(windows: pd.DataFrame, manoeuvres=None, mag1b: dict | None = None, acc_ds=None,
                      tolerance_s: float = 300.0, merged=None) -> dict:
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
        Largest start difference of a match with the SCE (s); default 300.
    merged : list of dict, optional
        The groups of overlapping detections made one window
        (:func:`cmoffset.estimator.windows.merge_overlapping_windows`): for a window placed by a
        MAG1B burst, the blind ACC scan's start is held against the burst's.

    Returns
    -------
    dict
        ``windows``: one dict per window (:func:`match_manoeuvres` fields plus ``dt_mag1b_s``
        (window start - burst start; a problem beyond :data:`EDGE_AGREEMENT_S`, what the two
        records' sampling allows), ``dt_acc_blind_s`` (the blind ACC scan's start - the burst's,
        for a window the burst placed; a note beyond :data:`EDGE_AGREEMENT_S`), ``notes``,
        ``large_range_fraction``); ``sce_only`` (logged manoeuvres without a window);
        ``mag1b_only`` (bursts without a window); ``n_problems``; ``checked`` (which records were
        available).
    """
    by_win = {p["window"]: p for p in (mag1b or {}).get("matched", [])}
    torquers = {i: p["torquer"] for i, p in by_win.items() if p.get("torquer")}
    per, sce_only = match_manoeuvres(windows, manoeuvres, tolerance_s, torquers)
    blind = {}
    for g in merged or []:
        acc_starts = [m[0] for m in g.get("members", []) if m[3] == "acc"]
        if acc_starts:
            blind[round(float(g["kept"][0]), 6)] = acc_starts[0]
    lrm = None
    if acc_ds is not None and "large_range_mode" in getattr(acc_ds, "data_vars", {}):
        lrm = (np.asarray(acc_ds["time"].values, float), np.asarray(acc_ds["large_range_mode"].values, bool))
    for row, (_, w) in zip(per, windows.iterrows()):
        row["dt_mag1b_s"], row["dt_acc_blind_s"], row["notes"] = None, None, []
        if row.get("kind_note") and str(row.get("sce_kind")).lower() != str(row["response_axis"]).lower():
            row["notes"].append(row["kind_note"])          # a difference the physics explains
        if mag1b is not None:
            p = by_win.get(row["window"])
            if p is None:
                row["problems"].append("no MAG1B torquer burst overlaps it")
            else:
                row["dt_mag1b_s"] = float(p["d_start_s"])
                if abs(row["dt_mag1b_s"]) > EDGE_AGREEMENT_S:
                    row["problems"].append(f"its start is {row['dt_mag1b_s']:+.2f} s off the MAG1B burst's (the two "
                                           f"records' sampling allows {EDGE_AGREEMENT_S:.2f} s)")
                b = blind.get(round(float(w["start"]), 6))
                if b is not None and str(w.get("found_by", "acc")) == "mag1b":
                    row["dt_acc_blind_s"] = float(b - p["mag1b_start"])
                    if abs(row["dt_acc_blind_s"]) > EDGE_AGREEMENT_S:
                        row["notes"].append(f"the blind ACC scan put its start {row['dt_acc_blind_s']:+.2f} s off the "
                                            "torquer burst's; the window follows the burst")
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

    A named manoeuvre (windows.json ``manoeuvres``, ``cmoffset.estimator.windows.manoeuvre_outcomes``)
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
