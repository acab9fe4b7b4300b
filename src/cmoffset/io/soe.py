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
dZ``, mm), a check of the trims the SCE states (:func:`cmoffset.io.sce.check_trims_against_soe`).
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
