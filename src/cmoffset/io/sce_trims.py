"""Trim-mass moves as the operators' log (TN-01a_SCE) states them in prose, and paper Table 2.

The log writes a trim as a move of the trim mass along an SRF axis, in MTE steps and mm, and
the CoM change it makes, in µm -- in one sentence ("At 11:55 trim mass moved in +Y direction
2487 steps (6.2 mm) for a change in CoM of +51.5 microns") or over several bullet lines. The
reader therefore collects *quantities*, not sentences: a signed axis (``+Y``, ``-Z direction``,
``negative X``), ``N steps``, ``x mm``, ``a microns`` (µm, um, micrometers), and a clock time;
a line that names an axis while the move being read already has one starts the next move, a
quantity that the move already has starts the next move too (which takes the axis of the one
before). The machine-readable moves are the SOE's ``MTEA`` records (:func:`cmoffset.io.soe.mtea_trims`);
the log's µm are their cross-check (:mod:`cmoffset.io.coverage`).
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from cmoffset.io import sce_text as tx
from cmoffset.timeutil import utc_to_gps

TRIM_COLUMNS = ["satellite", "date", "time_gps", "axis", "amount_um", "steps", "mm", "line"]
TRIMS_TABLE_COLUMNS = ["date", "axis", "amount_um", "frame", "n_moves", "lines"]

#: trim-mass travel per MTE step (mm): 2487 steps = 6.2 mm, 725 steps = 1.8 mm (SCE 2018-07-18/24)
MM_PER_STEP = 0.0025
#: CoM change per MTE step (µm): 2487 steps = 51.5 µm (0.02071), 725 steps = 15.0 µm (0.02069)
UM_PER_STEP = 0.0207

_MINUS = "-−–"
_SIGNS = r"[+\-−–]"
_NUM = rf"{_SIGNS}?\s?\d+(?:[.,]\d+)?"
_AXIS = re.compile(
    rf"(?P<sign>{_SIGNS})\s?(?P<axis>[XYZ])(?![A-Za-z0-9])"
    r"|\b(?P<word>positive|negative)\s+(?P<axis2>[XYZ])(?![A-Za-z0-9])"
    r"|\b(?P<axis3>[XYZ])[\s-]*(?:axis|direction)\b", re.I)
_STEPS = re.compile(r"(?<![\d.])(?P<v>[+\-−]?\d[\d,]*)\s*(?:motor\s+)?steps?\b", re.I)
_MM = re.compile(rf"(?P<v>{_NUM})\s*mm\b", re.I)
_UM = re.compile(rf"(?P<v>{_NUM})\s*(?:microns?|µm|μm|um|micro-?met(?:er|re)s?)\b", re.I)
_NOT_A_MOVE = re.compile(r"\bACC\s+commanded|\bswitch(?:ed)?\s+(?:on|off)\b|\bLRM\b|\bNRM\b", re.I)
_MOVE_VERB = re.compile(r"\bmov(?:ed|e|es|ing)\b", re.I)


def _number(text):
    text = text.replace(" ", "").replace("−", "-").replace("–", "-").replace(",", ".")
    return float(text)


def _tokens(text):
    """[(position, type, value)] of a line: axis (sign, axis), steps, mm, um."""
    out = []
    for m in _AXIS.finditer(text):
        if m.group("axis"):
            sign = -1.0 if m.group("sign") in _MINUS else 1.0
            out.append((m.start(), "axis", (sign, m.group("axis").upper())))
        elif m.group("axis2"):
            out.append((m.start(), "axis", (-1.0 if m.group("word").lower() == "negative" else 1.0,
                                            m.group("axis2").upper())))
        else:
            out.append((m.start(), "axis", (0.0, m.group("axis3").upper())))
    for m in _STEPS.finditer(text):
        out.append((m.start(), "steps", int(m.group("v").replace(",", "").replace("−", "-").lstrip("+-"))))
    for m in _MM.finditer(text):
        out.append((m.start(), "mm", _number(m.group("v"))))
    for m in _UM.finditer(text):
        v = m.group("v")
        out.append((m.start(), "um", (_number(v), v.strip()[0] in "+-−–")))
    return sorted(out, key=lambda x: x[0])


def _move_row(mv, para, sat):
    sign, axis = mv["axis"]
    mm = mv.get("mm")
    um, um_signed = mv.get("um", (np.nan, False))
    if sign == 0.0:  # "X direction": the sign from the numbers
        sign = float(np.sign(mm)) if mm else (float(np.sign(um)) if np.isfinite(um) and um else 1.0)
    mm_v = sign * abs(mm) if mm is not None else np.nan
    um_v = (um if um_signed else sign * um) if np.isfinite(um) else np.nan
    t = np.nan
    if mv.get("time") is not None:
        t = utc_to_gps(tx.at_clock(para.entry_date, mv["time"]))
    return dict(satellite=sat, date=para.entry_date.isoformat(), time_gps=t, axis=axis,
                amount_um=um_v, steps=mv.get("steps"), mm=mm_v, line=mv["line"])


def trim_rows(para, sats) -> tuple[list[dict], list]:
    """The trim-mass moves a paragraph states (see the module docstring), one row per move and satellite.

    Parameters
    ----------
    para : cmoffset.io.sce.Paragraph
        A paragraph that speaks of a trim mass.
    sats : list of str
        The satellites it is about.

    Returns
    -------
    tuple
        (rows as dicts of :data:`TRIM_COLUMNS`, unread [(line, text, reason)]): a move without
        an axis, or a paragraph that says a mass moved but states no quantity, is unread.
    """
    moves, unread = [], []
    cur = None
    said_moved = False
    for line_no, text in para.lines:
        toks = _tokens(text)
        said_moved = said_moved or bool(_MOVE_VERB.search(text))
        if not toks or (_NOT_A_MOVE.search(text) and not any(t in ("steps", "mm", "um") for _, t, _ in toks)):
            continue
        if any(t == "axis" for _, t, _ in toks) and (cur is None or "axis" in cur):
            cur = {"line": line_no}  # a line that names an axis opens the next move
            moves.append(cur)
        clocks = [(c.start, "time", c.seconds) for c in tx.find_clocks(text) if c.seconds is not None]
        for _, typ, val in sorted(toks + clocks, key=lambda x: x[0]):
            if cur is None or typ in cur:
                axis = cur.get("axis") if cur is not None else (moves[-1].get("axis") if moves else None)
                cur = {"line": line_no}
                if axis is not None and typ != "axis":
                    cur["axis"] = axis
                moves.append(cur)
            cur[typ] = val
    rows = []
    for mv in moves:
        if not any(k in mv for k in ("steps", "mm", "um")):
            continue  # a clock time or an axis alone is no move
        if "axis" not in mv:
            unread.append((mv["line"], para.text, "a trim-mass move without an axis (+X, -Y, Z direction)"))
            continue
        rows += [_move_row(mv, para, s) for s in sats]
    if said_moved and not rows and not unread:
        unread.append((para.first_line, para.text, "says a trim mass moved but states no move "
                       "(axis and steps, mm or microns)"))
    return rows, unread


def stated_trims(sce, satellite) -> pd.DataFrame:
    """One satellite's trims in the format of ``config/trims_gracefo_c.csv`` (paper Table 2).

    The moves of one UTC day and axis are summed (the paper's Table 2 lists 2018-07-18
    +103.0 µm in Y, the sum of two +51.5 µm moves), rounded to the SCE's 0.1 µm. Moves whose
    CoM change the log does not state are left out of the sum and counted.

    Parameters
    ----------
    sce : cmoffset.io.sce.Sce
        The parsed SCE.
    satellite : str
        "C" or "D".

    Returns
    -------
    pandas.DataFrame
        Columns :data:`TRIMS_TABLE_COLUMNS`: date (UTC, ISO), axis (X/Y/Z), amount_um, frame
        ("SRF"), n_moves, lines (list of int); sorted by date and axis.

    Raises
    ------
    ValueError
        When ``satellite`` is not C or D.
    """
    s = tx.sat_code(satellite)
    moves = sce.trims[sce.trims["satellite"] == s]
    rows = []
    for (date, axis), g in moves.groupby(["date", "axis"], sort=True):
        um = g["amount_um"].astype(float)
        if not np.isfinite(um).any():
            continue
        rows.append((str(date), str(axis), round(float(um[np.isfinite(um)].sum()), 1), "SRF",
                     int(np.isfinite(um).sum()), [int(n) for n in g["line"]]))
    return pd.DataFrame(rows, columns=TRIMS_TABLE_COLUMNS)


def trim_steps_mm(amount_um):
    """MTE steps and trim-mass travel of a CoM change, at the ratios of the real SCE moves.

    For a simulated trim that states only its CoM change (paper Table 2): ``steps =
    round(|amount| / UM_PER_STEP)``, ``mm = sign(amount) steps MM_PER_STEP``. The two real
    moves (51.5 µm in Y, 15.0 µm in Z) give the same ratios to 0.1 %.

    Parameters
    ----------
    amount_um : float
        The signed CoM change (µm).

    Returns
    -------
    tuple of (int, float)
        ``(steps, mm)``: the number of steps and the signed travel (mm).
    """
    steps = int(round(abs(float(amount_um)) / UM_PER_STEP))
    return steps, float(np.sign(amount_um)) * steps * MM_PER_STEP
