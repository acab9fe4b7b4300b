"""The GRACE-FO Sequence of Events (TN-01_SOE.txt): records, CoM calibration brackets, events.

Record lines (DESIGN.md section 3)::

    gps_seconds spacecraft event N v1 .. vN comment...

``gps_seconds`` are GPS seconds past J2000; ``spacecraft`` is ``GRACEC``, ``GRACED`` or
``GRACEX`` (both); ``N`` is the number of numeric values that follow. A line whose first
field is ``x`` is a deleted record (counted in :attr:`Soe.n_deleted`, not parsed further).
Free text before the records, comment lines and every other line that does not parse as
a record are kept in :attr:`Soe.unparsed` as ``(line_no, text)`` (1-based), with the reason
in :attr:`Soe.unparsed_reasons`, and reported with one ``logging.warning``; blank lines
carry nothing and are skipped.

``CMCAL`` records: first value non-zero = a CoM calibration starts, 0 = it stops.
``VCM`` records: 3 values, the CoM position in SRF (metres), JPL's values.
"""

from __future__ import annotations

import datetime as _dt
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .timeutil import utc_day, utc_to_gps

log = logging.getLogger(__name__)

SPACECRAFT = ("GRACEC", "GRACED", "GRACEX")
RECORD_COLUMNS = ["time", "spacecraft", "event", "values", "comment", "line"]


@dataclass
class Soe:
    """A parsed SOE file (:func:`read_soe`).

    Parameters
    ----------
    records : pandas.DataFrame
        The records, sorted by time (stable), columns :data:`RECORD_COLUMNS`: time (GPS s past
        J2000), spacecraft (GRACEC | GRACED | GRACEX), event (e.g. CMCAL, VCM), values (tuple of
        float), comment (str), line (1-based line number in the file).
    n_deleted : int, optional
        Number of deleted records (lines whose first field is ``x``).
    unparsed : list of tuple, optional
        ``(line_no, text)`` of every non-blank line that does not parse as a record.
    unparsed_reasons : list of str, optional
        Why each of ``unparsed`` did not parse.
    source : str, optional
        The file's path.
    """

    records: pd.DataFrame
    n_deleted: int = 0
    unparsed: list = field(default_factory=list)
    unparsed_reasons: list = field(default_factory=list)
    source: str = ""


def _parse_record(text):
    """(time, spacecraft, event, values, comment) or raise ValueError(reason)."""
    fields = text.split()
    if len(fields) < 4:
        raise ValueError(f"{len(fields)} fields, a record has at least 4")
    try:
        t = float(fields[0])
    except ValueError:
        raise ValueError(f"first field {fields[0]!r} is not a GPS time") from None
    if not np.isfinite(t):
        raise ValueError("time is not finite")
    sc = fields[1]
    if sc not in SPACECRAFT:
        raise ValueError(f"spacecraft {sc!r} is not one of {', '.join(SPACECRAFT)}")
    event = fields[2]
    try:
        nval = int(fields[3])
    except ValueError:
        raise ValueError(f"value count {fields[3]!r} is not an integer") from None
    if nval < 0:
        raise ValueError(f"negative value count {nval}")
    if len(fields) < 4 + nval:
        raise ValueError(f"N = {nval} but only {len(fields) - 4} values follow")
    try:
        values = tuple(float(v) for v in fields[4:4 + nval])
    except ValueError:
        raise ValueError(f"N = {nval} but the values {fields[4:4 + nval]} are not all "
                         "numbers") from None
    # the comment is the rest of the line after the N values, as written
    rest = text.strip()
    for tok in fields[:4 + nval]:
        rest = rest[rest.index(tok) + len(tok):]
    return t, sc, event, values, rest.strip()


def read_soe(path) -> Soe:
    """Parse an SOE file (see the module docstring); records sorted by time (stable).

    Lines that do not parse are kept in :attr:`Soe.unparsed` with their reasons and reported
    with one ``logging.warning``; the file is read as UTF-8, undecodable bytes replaced.

    Parameters
    ----------
    path : str or Path
        The SOE file (TN-01_SOE.txt).

    Returns
    -------
    Soe
        The records, the deleted count and the unparsed lines.
    """
    path = Path(path)
    rows, unparsed, reasons = [], [], []
    n_deleted = 0
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        for line_no, raw in enumerate(f, start=1):
            text = raw.rstrip("\r\n")
            if not text.strip():
                continue
            first = text.split(None, 1)[0]
            if first == "x":
                n_deleted += 1
                continue
            try:
                t, sc, ev, vals, comment = _parse_record(text)
            except ValueError as exc:
                unparsed.append((line_no, text))
                reasons.append(str(exc))
                continue
            rows.append((t, sc, ev, vals, comment, line_no))
    if unparsed:
        shown = "; ".join(f"line {n}: {r}" for (n, _), r in zip(unparsed[:5], reasons[:5]))
        log.warning("%s: %d lines do not parse as SOE records and were not used (%s%s)",
                    path, len(unparsed), shown, " ..." if len(unparsed) > 5 else "")
    records = pd.DataFrame(rows, columns=RECORD_COLUMNS)
    records = records.sort_values("time", kind="stable").reset_index(drop=True)
    return Soe(records=records, n_deleted=n_deleted, unparsed=unparsed,
               unparsed_reasons=reasons, source=str(path))


def _fmt_value(v):
    v = float(v)
    if v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(v)


def _fmt_time(t):
    t = float(t)
    return f"{t:.1f}" if round(t, 1) == t else repr(t)


def write_soe(path, records, preamble_lines=()):
    """Write an SOE file atomically: the preamble (free text) then one record a line.

    Times are written with one decimal when that is exact, values as integers when they are
    whole; a record with ``deleted`` true is written as a deleted line (``x`` first).

    Parameters
    ----------
    path : str or Path
        The file to write.
    records : pandas.DataFrame or iterable of dict or of tuple
        Columns / keys time (GPS s), spacecraft, event, values (sequence of floats), comment
        (optional), deleted (optional); or 5-tuples (time, spacecraft, event, values, comment).
    preamble_lines : iterable of str, optional
        Free text written before the records.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        When a record's spacecraft is not one of :data:`SPACECRAFT`.
    """
    if isinstance(records, pd.DataFrame):
        recs = records.to_dict("records")
    else:
        recs = [r if isinstance(r, dict) else dict(zip(["time", "spacecraft", "event", "values",
                                                        "comment"], r)) for r in records]
    lines = [str(p).rstrip("\n") for p in preamble_lines]
    for r in recs:
        sc = str(r["spacecraft"])
        if sc not in SPACECRAFT:
            raise ValueError(f"spacecraft {sc!r} is not one of {SPACECRAFT}")
        vals = list(r.get("values") or ())
        parts = [_fmt_time(r["time"]), sc, str(r["event"]), str(len(vals))]
        parts += [_fmt_value(v) for v in vals]
        comment = r.get("comment")
        if comment is not None and not (isinstance(comment, float) and np.isnan(comment)):
            comment = str(comment).strip()
            if comment:
                parts.append(comment)
        line = " ".join(parts)
        if r.get("deleted"):
            line = "x " + line
        lines.append(line)
    from .atomic import write_text_atomic

    return write_text_atomic(path, "\n".join(lines) + "\n")


def _sat_code(satellite):
    s = str(satellite).upper()
    s = s[-1] if s.startswith("GRACE") else s
    if s not in ("C", "D"):
        raise ValueError(f"satellite must be 'C' or 'D', got {satellite!r}")
    return s


def _records_of(soe, satellite, event):
    s = _sat_code(satellite)
    r = soe.records
    m = (r["event"] == event) & r["spacecraft"].isin([f"GRACE{s}", "GRACEX"])
    return r[m].sort_values("time", kind="stable")


def cmcal_brackets(soe: Soe, satellite) -> pd.DataFrame:
    """CoM calibration brackets of one satellite: DataFrame[start, stop] (GPS s), sorted.

    CMCAL records of ``GRACE<sat>`` and ``GRACEX`` are taken in time order; a record whose
    first value is non-zero starts a bracket, 0 stops it. A start while a bracket is open
    (the earlier start has no stop) and a stop without a start are reported with
    ``logging.warning`` and counted in ``attrs["n_unmatched_starts"]`` /
    ``attrs["n_unmatched_stops"]``; the later start is kept. A final start without a stop
    is also counted and reported. A CMCAL record without values is counted as unmatched.

    Parameters
    ----------
    soe : Soe
        The parsed SOE (:func:`read_soe`).
    satellite : str
        "C" or "D" (or "GRACEC", "GRACED").

    Returns
    -------
    pandas.DataFrame
        Columns start, stop (GPS s, float); attrs ``n_unmatched_starts``, ``n_unmatched_stops``.

    Raises
    ------
    ValueError
        When ``satellite`` is not C or D.
    """
    s = _sat_code(satellite)
    recs = _records_of(soe, s, "CMCAL")
    brackets, open_start, open_line = [], None, None
    n_bad_starts = n_bad_stops = 0
    for t, vals, line in zip(recs["time"], recs["values"], recs["line"]):
        if not vals:
            log.warning("%s:%s: CMCAL record without a value ignored", soe.source, line)
            n_bad_stops += 1
            continue
        if vals[0] != 0:
            if open_start is not None:
                log.warning("%s:%s: CMCAL start of GRACE%s without a stop before the next "
                            "start (line %s)", soe.source, open_line, s, line)
                n_bad_starts += 1
            open_start, open_line = t, line
        else:
            if open_start is None:
                log.warning("%s:%s: CMCAL stop of GRACE%s without a start", soe.source, line, s)
                n_bad_stops += 1
                continue
            brackets.append((open_start, t))
            open_start = open_line = None
    if open_start is not None:
        log.warning("%s:%s: CMCAL start of GRACE%s without a stop (end of file)", soe.source,
                    open_line, s)
        n_bad_starts += 1
    df = pd.DataFrame(brackets, columns=["start", "stop"], dtype=float)
    df.attrs.update(n_unmatched_starts=n_bad_starts, n_unmatched_stops=n_bad_stops)
    return df


def _day_bound(d):
    if d is None:
        return None
    if isinstance(d, str):
        d = _dt.date.fromisoformat(d[:10])
    elif isinstance(d, _dt.datetime):
        d = d.date()
    return d


def group_events(soe: Soe, satellites, start=None, stop=None, merge_gap_h=24) -> pd.DataFrame:
    """CoM calibration events: brackets of one satellite closer than ``merge_gap_h`` hours form one.

    The gap is measured from the stop of one bracket to the start of the next. ``event_id =
    f"{sat}_{YYYY-MM-DD}"`` of the UTC day of the first start; two events of one satellite
    starting on the same UTC day get ids suffixed ``_2``, ``_3`` ... (reported).

    Parameters
    ----------
    soe : Soe
        The parsed SOE (:func:`read_soe`).
    satellites : str or sequence of str
        "C", "D" or both.
    start, stop : datetime.date or str, optional
        UTC dates (date or ISO string); an event is kept when its first start lies in
        [start 00:00 UTC, stop + 1 day 00:00 UTC). None: no bound.
    merge_gap_h : float, optional
        Largest gap between the brackets of one event (hours; default 24).

    Returns
    -------
    pandas.DataFrame
        Columns event_id, satellite, start, stop (GPS s), n_brackets, sorted by start.

    Raises
    ------
    ValueError
        When a satellite is not C or D.
    """
    if isinstance(satellites, str):
        satellites = [satellites]
    d0, d1 = _day_bound(start), _day_bound(stop)
    lo = utc_to_gps(d0) if d0 is not None else -np.inf
    hi = utc_to_gps(d1 + _dt.timedelta(days=1)) if d1 is not None else np.inf
    gap_s = float(merge_gap_h) * 3600.0
    rows = []
    for sat in satellites:
        s = _sat_code(sat)
        br = cmcal_brackets(soe, s)
        events = []
        for b0, b1 in zip(br["start"], br["stop"]):
            if events and b0 - events[-1][1] < gap_s:
                events[-1][1] = max(events[-1][1], b1)
                events[-1][2] += 1
            else:
                events.append([b0, b1, 1])
        seen = {}
        for e0, e1, nb in events:
            eid = f"{s}_{utc_day(e0):%Y-%m-%d}"
            seen[eid] = seen.get(eid, 0) + 1
            if seen[eid] > 1:
                log.warning("%s: two events of GRACE%s start on the same UTC day; id %s_%d",
                            soe.source, s, eid, seen[eid])
                eid = f"{eid}_{seen[eid]}"
            if lo <= e0 < hi:
                rows.append((eid, s, float(e0), float(e1), int(nb)))
    df = pd.DataFrame(rows, columns=["event_id", "satellite", "start", "stop", "n_brackets"])
    return df.sort_values(["start", "satellite"], kind="stable").reset_index(drop=True)


def jpl_vcm_after(soe: Soe, satellite, t):
    """The first VCM record of a satellite (GRACE<sat> or GRACEX) at or after GPS time ``t``.

    VCM records without 3 values are skipped (reported).

    Parameters
    ----------
    soe : Soe
        The parsed SOE (:func:`read_soe`).
    satellite : str
        "C" or "D".
    t : float
        GPS seconds past J2000.

    Returns
    -------
    tuple of (float, ndarray) or None
        ``(t_vcm, d)``: the record's time (GPS s) and JPL's CoM position, shape (3,), in m
        (SRF); None when there is no such record.

    Raises
    ------
    ValueError
        When ``satellite`` is not C or D.
    """
    recs = _records_of(soe, satellite, "VCM")
    recs = recs[recs["time"] >= float(t)]
    for tv, vals, line in zip(recs["time"], recs["values"], recs["line"]):
        if len(vals) != 3:
            log.warning("%s:%s: VCM record with %d values skipped (expected 3)", soe.source,
                        line, len(vals))
            continue
        return float(tv), np.array(vals, dtype=float)
    return None


JPL_MAX_AGE_D = 7.0  # default of events.jpl_max_age_d (see pair_jpl_vcm)


@dataclass
class JplPairing:
    """The JPL VCM paired with one calibration event, or why there is none (:func:`pair_jpl_vcm`).

    Parameters
    ----------
    paired : bool
        Whether the VCM is the event's.
    time : float or None
        The VCM's time (GPS s); None when ``paired`` is false.
    d_srf_m : ndarray, shape (3,), or None
        JPL's CoM position (m, SRF); None when ``paired`` is false.
    age_d : float or None
        The VCM's delay after the bracket's stop (days), when a VCM was found.
    reason : str
        Why the VCM was (not) taken, for the record.
    """

    paired: bool
    time: float | None
    d_srf_m: np.ndarray | None
    age_d: float | None
    reason: str


def pair_jpl_vcm(soe: Soe, satellite, bracket_stop_gps: float, max_age_d: float = JPL_MAX_AGE_D,
                 trim_times_gps=(), next_start_gps: float | None = None) -> JplPairing:
    """Pair JPL's VCM value with a CoM calibration event (paper section 3.3: the "JPL" reference).

    JPL publishes the CoM position it derived from a calibration as a VCM record after the
    event. The first valid VCM at or after the bracket's stop is the event's only when

    - it follows the stop by at most ``max_age_d`` days (an older one cannot be told from a
      routine update unrelated to the calibration);
    - no CoM trim lies between the stop and the VCM: a trim moves the CoM, so a VCM issued
      after it describes the trimmed spacecraft, not the calibrated one. A trim known only by
      its UTC day (the trims table, ``config/trims_gracefo_c.csv``) is given as the start of
      that day and counts as between when its day [t, t + 1 d) overlaps (stop, VCM] (the
      trim's hour is unknown);
    - it comes before the next calibration's start (``next_start_gps``), if given: a VCM
      after that belongs to the later event.

    Otherwise there is no pairing; ``reason`` says which rule refused it.

    Parameters
    ----------
    soe : Soe
        The parsed SOE (:func:`read_soe`).
    satellite : str
        "C" or "D".
    bracket_stop_gps : float
        Stop of the event's (last) CMCAL bracket (GPS s).
    max_age_d : float, optional
        Largest delay of the VCM after the stop (days; ``events.jpl_max_age_d``, default
        :data:`JPL_MAX_AGE_D`).
    trim_times_gps : array_like, optional
        The trims' times (GPS s; a trim's UTC day as its 00:00).
    next_start_gps : float, optional
        Start of the satellite's next calibration event (GPS s).

    Returns
    -------
    JplPairing
        The pairing, or why there is none.

    Raises
    ------
    ValueError
        When ``satellite`` is not C or D.
    """
    stop = float(bracket_stop_gps)
    found = jpl_vcm_after(soe, satellite, stop)
    if found is None:
        return JplPairing(False, None, None, None, "no VCM record after the bracket")
    t_vcm, d = found
    age_d = (t_vcm - stop) / 86400.0
    if age_d > float(max_age_d):
        return JplPairing(False, None, None, age_d,
                          f"first VCM after the bracket is {age_d:.1f} d later (> events.jpl_max_age_d = "
                          f"{float(max_age_d):g} d)")
    if next_start_gps is not None and t_vcm >= float(next_start_gps):
        return JplPairing(False, None, None, age_d,
                          f"first VCM after the bracket ({age_d:.1f} d) follows the next calibration's start")
    for tt in sorted(float(x) for x in np.atleast_1d(np.asarray(trim_times_gps, dtype=float))):
        if tt <= t_vcm and tt + 86400.0 > stop:
            return JplPairing(False, None, None, age_d,
                              f"a CoM trim ({utc_day(tt):%Y-%m-%d}) lies between the bracket and the VCM "
                              f"({age_d:.1f} d later)")
    return JplPairing(True, t_vcm, d, age_d, f"VCM {age_d:.2f} d after the bracket")
