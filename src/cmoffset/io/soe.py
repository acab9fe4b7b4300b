"""The GRACE-FO Sequence of Events (TN-01_SOE.txt): its records, read and written.

Record lines (docs/formats.md)::

    gps_seconds spacecraft event N v1 .. vN comment...

``gps_seconds`` are GPS seconds past J2000; ``spacecraft`` is ``GRACEC``, ``GRACED`` or
``GRACEX`` (both); ``N`` is the number of numeric values that follow. A line whose first
field is ``x`` is a deleted record (counted in :attr:`Soe.n_deleted`, not parsed further).
Free text before the records, comment lines and every other line that does not parse as
a record are kept in :attr:`Soe.unparsed` as ``(line_no, text)`` (1-based), with the reason
in :attr:`Soe.unparsed_reasons`, and reported with one ``logging.warning``; blank lines
carry nothing and are skipped.

What GRACE-FO's SOE holds (checked over the whole GRACE-FO C SOE, 2018-05 ... 2025-04): IPU,
IPUR, LRIDATATION, USO, KAMI, MANV, K_MI, LRI, MTEA, QSA and a few single records. It has **no**
``CMCAL`` records (that is the original GRACE mission's convention): GRACE-FO's CoM calibration
campaigns are written only in the operators' log TN-01a_SCE.txt (:mod:`cmoffset.io.sce`). Its only
``VCM`` record is the all-zero default, so JPL's CoM values come from a table the user gives
(:mod:`cmoffset.io.jpl`). What this project reads from it: the ``MTEA`` trim-mass moves (``3 dX dY
dZ``, mm): the trims (:func:`mtea_trims`), their CoM change in µm from the ratio the log's stated trims give.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd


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
        J2000), spacecraft (GRACEC | GRACED | GRACEX), event (e.g. MTEA, MANV, IPU), values (tuple of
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
    from cmoffset.atomic import write_text_atomic

    return write_text_atomic(path, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------------------------
# trim-mass moves (MTEA)

#: (µm, mm) of GRACE-FO C's four trim days that the real log states in µm, against their SOE MTEA
#: moves (the day's moves summed): 2018-07-18 +103.0 µm (Y) / +12.4375 mm, 2018-07-24 -30.0 (Z) /
#: -3.6225, 2020-02-06 -113.0 (X) / -13.6325, 2020-05-14 -32.0 (Z) / -3.86 (../shared/real)
REAL_TRIM_PAIRS = ((103.0, 12.4375), (-30.0, -3.6225), (-113.0, -13.6325), (-32.0, -3.86))


def ratio_of_pairs(pairs) -> tuple[float, float]:
    """The CoM change per mm of trim-mass travel from (µm, mm) pairs: Σ|µm| / Σ|mm|, and the spread.

    The larger moves, whose stated µm (to 0.1 µm) are relatively more precise, weigh more; the
    spread is the sample standard deviation of the pairs' own ratios (the ratio drifts as the
    satellite's mass drops), NaN for fewer than two pairs.

    Parameters
    ----------
    pairs : iterable of (float, float)
        ``(amount_um, mm)`` of each trim day and axis.

    Returns
    -------
    tuple of float
        ``(um_per_mm, spread)``.

    Raises
    ------
    ValueError
        When no pair has a non-zero move.
    """
    pairs = [(float(a), float(m)) for a, m in pairs if float(m) != 0.0]
    if not pairs:
        raise ValueError("no (µm, mm) pair with a non-zero move")
    ratios = np.array([a / m for a, m in pairs])
    value = sum(abs(a) for a, _ in pairs) / sum(abs(m) for _, m in pairs)
    return float(value), float(np.std(ratios, ddof=1)) if len(ratios) > 1 else float("nan")


#: the real log's ratio (µm/mm), used where a run has no stated trim to measure it from: 278.0 /
#: 33.5525 = 8.2855, spread 0.0047 (the four pairs 8.2814, 8.2816, 8.2890, 8.2902)
MTE_UM_PER_MM, MTE_UM_PER_MM_SPREAD = ratio_of_pairs(REAL_TRIM_PAIRS)
MTEA_COLUMNS = ["satellite", "date", "time_gps", "axis", "mm", "amount_um", "line"]


def mtea_moves(soe: Soe) -> pd.DataFrame:
    """Trim-mass moves from the SOE's ``MTEA`` records (3 values dX dY dZ, mm, SRF).

    The all-zero default record (time 0.0, every value 0) is not a trim and is skipped; a
    record of ``GRACEX`` is a move of each satellite; each non-zero component is one move. A
    record without 3 values is reported and skipped.

    Parameters
    ----------
    soe : Soe
        The parsed SOE (:func:`read_soe`).

    Returns
    -------
    pandas.DataFrame
        Columns satellite ("C"/"D"), date (UTC, ISO), time_gps, axis, mm, line.
    """
    from cmoffset.timeutil import utc_day

    rows = []
    recs = soe.records[soe.records["event"] == "MTEA"]
    for t, sc, vals, line in zip(recs["time"], recs["spacecraft"], recs["values"], recs["line"]):
        if len(vals) != 3:
            log.warning("%s:%s: MTEA record with %d values skipped (expected 3: dX dY dZ in mm)",
                        soe.source, line, len(vals))
            continue
        if float(t) == 0.0 and not any(vals):
            continue  # the initial default
        sats = ["C", "D"] if sc == "GRACEX" else [sc[-1]]
        for s in sats:
            for axis, v in zip("XYZ", vals):
                if v != 0.0:
                    rows.append((s, utc_day(float(t)).isoformat(), float(t), axis, float(v), int(line)))
    return pd.DataFrame(rows, columns=["satellite", "date", "time_gps", "axis", "mm", "line"])


def mte_ratio(moves: pd.DataFrame, stated: pd.DataFrame | None) -> dict:
    """The CoM change per mm of trim-mass travel (µm/mm), measured from the log's stated trims.

    Each satellite, UTC day and axis on which the SOE records MTEA moves (mm, to 0.0001 mm) and
    the SCE states the CoM change (µm, to 0.1 µm) is one pair; the ratio is Σ|µm| / Σ|mm| over
    the pairs (the larger moves, whose stated µm are relatively more precise, weigh more), its
    spread the sample standard deviation of the pairs' ratios. Without a pair:
    :data:`MTE_UM_PER_MM` (the real log's four GRACE-C pairs).

    Parameters
    ----------
    moves : pandas.DataFrame
        :func:`mtea_moves`.
    stated : pandas.DataFrame or None
        The SCE's prose moves (:attr:`cmoffset.io.sce.Sce.trims`: satellite, date, axis,
        amount_um).

    Returns
    -------
    dict
        ``um_per_mm``, ``spread`` (µm/mm), ``n_pairs``, ``pairs`` (list of [satellite, date,
        axis, µm, mm, ratio]), ``source`` ("SCE pairs" or "default").
    """
    pairs = []
    if stated is not None and len(stated) and len(moves):
        um = stated[np.isfinite(stated["amount_um"].astype(float))]
        um = um.groupby(["satellite", "date", "axis"])["amount_um"].sum()
        mm = moves.groupby(["satellite", "date", "axis"])["mm"].sum()
        for key in sorted(set(um.index) & set(mm.index)):
            if mm[key] != 0.0 and um[key] != 0.0 and np.sign(mm[key]) == np.sign(um[key]):
                pairs.append([*key, float(um[key]), float(mm[key]), float(um[key] / mm[key])])
    if not pairs:
        return {"um_per_mm": MTE_UM_PER_MM, "spread": MTE_UM_PER_MM_SPREAD, "n_pairs": 0,
                "pairs": [], "source": "default (the real log's 2018-2020 GRACE-C pairs)"}
    value, spread = ratio_of_pairs((p[3], p[4]) for p in pairs)
    return {"um_per_mm": value, "spread": spread if np.isfinite(spread) else MTE_UM_PER_MM_SPREAD,
            "n_pairs": len(pairs), "pairs": pairs, "source": "SCE pairs"}


def mtea_trims(soe: Soe, stated: pd.DataFrame | None = None) -> pd.DataFrame:
    """The trims as the SOE's MTEA records give them: one row per move, its CoM change in µm.

    ``amount_um = mm × um_per_mm`` with the ratio :func:`mte_ratio` measures from the log's
    stated trims (``stated``); its value, spread and pairs are in ``attrs["mte_ratio"]``. The
    SCE's own µm are the cross-check (:func:`cmoffset.io.coverage.check_trims_against_soe`),
    never a reason to drop a move.

    Parameters
    ----------
    soe : Soe
        The parsed SOE (:func:`read_soe`).
    stated : pandas.DataFrame, optional
        The SCE's prose moves (:attr:`cmoffset.io.sce.Sce.trims`).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`MTEA_COLUMNS`: satellite, date (UTC, ISO), time_gps, axis (SRF), mm,
        amount_um, line; ``attrs["mte_ratio"]``.
    """
    moves = mtea_moves(soe)
    ratio = mte_ratio(moves, stated)
    moves["amount_um"] = moves["mm"].astype(float) * ratio["um_per_mm"]
    out = moves[MTEA_COLUMNS].reset_index(drop=True)
    out.attrs["mte_ratio"] = ratio
    return out
