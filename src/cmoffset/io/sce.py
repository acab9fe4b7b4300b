"""GRACE-FO spacecraft events (TN-01a_SCE.txt): CoM calibration campaigns, trims, ACC modes.

GRACE-FO's SOE has no ``CMCAL`` records; its CoM calibration campaigns and the CoM change of
each trim-mass move are written only in TN-01a_SCE, the operators' free-text log
(docs/formats.md, ``../shared/real/README.md``). Layout::

    # comment lines (the header)
    YYYY-MM-DD GRACE-C performed CoM calibration - NOM-AH from 01:05 - 15:40
                                                 - Pitch maneuvers at 01:20, 11:02, 12:36
               GRACE-D performed ...

An *entry* starts with its UTC date; the column after the date is the entry's text column.
A line indented to that column (or less) that does not start with ``-``, or any line that
starts with a satellite designator (``GRACE-C``, ``GRACE-D:``, ``GRACE-C/D`` ...), starts a
new *paragraph*; every other line (indented deeper, or starting with ``-``) continues the
current paragraph. Times are UTC clock times (``HH:MM``, ``HH:MM:SS``, ``101430`` for
10:14:30, ``??:??`` unknown) on the entry's date unless the paragraph states dates; they are
converted to GPS seconds past J2000 with :func:`cmoffset.timeutil.utc_to_gps`.

The wordings read (all from the real file):

- spans: ``NOM-AH [from] [date] HH:MM - [date] HH:MM``; ``CMCal start: YYYYMMDD HH:MM, CMCal
  end: YYYYMMDD HH:MM``; ``CMCal started at .. and will end at ..``; ``from [date] HH:MM to
  [date] HH:MM`` on a paragraph's first line; ``Until YYYY-MM-DD GRACE-C performed ...``;
  ``continued CoM calibration until HH:MM``;
- manoeuvres: ``Pitch maneuvers at 01:20, 11:02``; ``00:21 - 00:24 Yaw maneuver at
  longitude ..``; ``CMCal maneuvers: Pitch: 23:48, 09:29`` / ``Roll: 06:21, 08:05``;
- trims: ``[At HH:MM] trim mass moved in +Y direction [by] 2487 steps (6.2 mm) for a change in
  CoM of +51.5 microns [(HH:MM)]``;
- ACC modes: ``ACC in LRM mode 00:01 to 24:00``; ``ACC commanded into LRM mode at 11:50`` ..
  ``ACC commanded into NRM mode at 12:01``.

Look-alikes (thruster "calibration maneuver", KBR calibrations, drift-stop manoeuvres,
thruster plateau tests) do not speak of a CoM calibration and are not campaigns. Every
paragraph that speaks of a CoM calibration or of a trim mass but cannot be read is kept in
:attr:`Sce.unparsed` with its line and the reason, and reported with one ``logging.warning``.
"""

from __future__ import annotations

import datetime as _dt
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from cmoffset.atomic import write_text_atomic
from cmoffset.errors import Level1FormatError
from cmoffset.timeutil import gps_to_utc, utc_day, utc_to_gps

log = logging.getLogger(__name__)

#: the header comment block of the real TN-01a_SCE.txt (written by :func:`write_sce`)
SCE_HEADER = """\
# This file contains GRACE-FO SPACECRAFT_EVENTS, manually written by Level-1 Science Data System
# operators at NASA JPL, and updated with each weekly incremental data release. The contents of 
# this file augment the machine-readable Sequence of Events file [TN-01_SOE.txt].
#
# Formatting:
# - Each day entry starts with date in YYYY-MM-DD format.
# - Multiple entries per date (typically) start with a new line.
#
"""

#: assumed length of a manoeuvre whose stop is not stated (s): the real stated ones last 3 min
MANOEUVRE_DURATION_S = 180.0

CAMPAIGN_COLUMNS = ["satellite", "entry_date", "start_gps", "stop_gps", "manoeuvres",
                    "n_unknown_times", "test", "short", "continued", "first_line", "last_line",
                    "text"]
TRIM_COLUMNS = ["satellite", "date", "time_gps", "axis", "amount_um", "steps", "mm", "line"]
ACC_MODE_COLUMNS = ["satellite", "start_gps", "stop_gps", "line"]
EVENT_COLUMNS = ["event_id", "satellite", "start", "stop", "n_brackets", "brackets", "manoeuvres",
                 "n_unknown_times", "sce_lines", "test"]
TRIMS_TABLE_COLUMNS = ["date", "axis", "amount_um", "frame", "n_moves", "lines"]

# ---------------------------------------------------------------------------------------------
# patterns

_DATE_LINE = re.compile(r"^(\d{4}-\d{2}-\d{2})(\s+)(.*)$")
_CLOCK = r"\d{1,2}:\d{2}(?::\d{2})?"
_T = rf"(?:{_CLOCK}|\?\?:\?\?)"                         # a clock time or the unknown ??:??
_T_LIST = rf"{_T}(?:\s*,\s*{_T})*"
_DATE = r"\d{4}-\d{2}-\d{2}|\d{8}"
_DT = rf"(?:(?P<@d>{_DATE})\s+)?(?P<@t>{_CLOCK})"  # optional date, then a clock time



def _sat_code(satellite):
    """"C" or "D" from C, D, GRACEC, GRACED (any case); ValueError otherwise."""
    s = str(satellite).upper()
    s = s[-1] if s.startswith("GRACE") else s
    if s not in ("C", "D"):
        raise ValueError(f"satellite must be 'C' or 'D', got {satellite!r}")
    return s


def _day_bound(d):
    """A date from a date, a datetime or an ISO string; None stays None."""
    if d is None:
        return None
    if isinstance(d, str):
        return _dt.date.fromisoformat(d[:10])
    if isinstance(d, _dt.datetime):
        return d.date()
    return d

def _dt_group(name):
    """The optional-date + clock pattern with groups ``<name>d`` and ``<name>t``."""
    return _DT.replace("@", name)


_A, _B = _dt_group("a"), _dt_group("b")
_SPAN_PATTERNS = [
    ("NOM-AH", re.compile(rf"NOM-AH\s+(?:from\s+)?{_A}\s*-\s*{_B}", re.I)),
    ("CMCal", re.compile(rf"CMCal\s+start:\s*{_A}\s*,?\s*CMCal\s+end:\s*{_B}", re.I)),
    ("CMCal started", re.compile(rf"CMCal\s+started\s+at\s+{_A}\s+and\s+will\s+end\s+at\s+{_B}",
                                 re.I)),
]
_FROM_TO = re.compile(rf"\bfrom\s+{_A}\s+to\s+{_B}", re.I)
_UNTIL_PREFIX = re.compile(r"^Until\s+(\d{4}-\d{2}-\d{2})\s+", re.I)
_CONTINUED_UNTIL = re.compile(rf"\buntil\s+{_dt_group('u')}", re.I)
_MANOEUVRE_WORD = r"man(?:eu|oeu)v(?:er|re)s?"
_M_STOP = re.compile(rf"(?P<t0>{_T})\s*-\s*(?P<t1>{_T}|\d{{6}})\s+(?P<kind>pitch|roll|yaw)\s+"
                     rf"{_MANOEUVRE_WORD}", re.I)
_M_LIST = re.compile(rf"\b(?P<kind>pitch|roll|yaw)\s+{_MANOEUVRE_WORD}\s+at\s+(?P<times>{_T_LIST})",
                     re.I)
_M_CMCAL = re.compile(rf"\b(?P<kind>pitch|roll|yaw)\s*:\s*(?P<times>{_T_LIST})", re.I)
_MENTIONS_MANOEUVRE = re.compile(rf"\b(?:pitch|roll|yaw)\b.*{_MANOEUVRE_WORD}|"
                                 rf"\b(?:pitch|roll|yaw)\s*:", re.I)
_COM_CAL = re.compile(r"\bCoM\s+calibration|\bCMCal\b|\bcent(?:er|re)[- ]of[- ]mass\s+"
                      r"calibration", re.I)
_TRIM = re.compile(r"\btrim[- ]mass|\bmass[- ]trim", re.I)
_TRIM_MOVE = re.compile(
    rf"(?:\bAt\s+(?P<at>{_CLOCK})\s+)?trim\s+mass\s+moved\s+in\s+(?P<sign>[+-])(?P<axis>[XYZ])\s+"
    r"direction\s+(?:by\s+)?(?P<steps>\d+)\s+steps\s*\(\s*(?P<mm>[+-]?\d+(?:\.\d+)?)\s*mm\s*\)\s*"
    r"for\s+a\s+change\s+in\s+CoM\s+of\s+(?P<um>[+-]?\d+(?:\.\d+)?)\s*(?:microns|µm|um)"
    rf"(?:\s*\((?P<paren>{_CLOCK})\))?", re.I)
_TRIM_MOVE_WORDS = re.compile(r"trim\s+mass\s+moved", re.I)
_ACC_LRM_SPAN = re.compile(rf"\bACC\b.*?\bLRM\s+mode\s+(?:from\s+)?(?P<t0>{_CLOCK})\s*(?:to|-)\s*"
                           rf"(?P<t1>{_CLOCK})", re.I)
_ACC_COMMANDED = re.compile(rf"\bACC\s+commanded\s+into\s+(?P<mode>LRM|NRM)\s+mode\s+at\s+"
                            rf"(?P<t>{_CLOCK})", re.I)
_SAT_PREFIX = re.compile(
    r"^GRACE-(?P<a>[CD])(?:\s*/\s*(?P<slash>[CD])|\s*(?:,|and)\s*(?:GRACE-)?(?P<b>[CD])\b)?"
    r"(?P<colon>\s*:)?", re.I)
_BOTH = re.compile(r"\bboth\s+(?:spacecraft|satellites)\b", re.I)


# ---------------------------------------------------------------------------------------------
# the parsed file

@dataclass
class Sce:
    """A parsed TN-01a_SCE file (:func:`read_sce`).

    Parameters
    ----------
    campaigns : pandas.DataFrame
        One row per satellite and CoM calibration paragraph, columns :data:`CAMPAIGN_COLUMNS`:
        satellite ("C"/"D"), entry_date (UTC, ISO), start_gps / stop_gps (the stated span, GPS
        s past J2000, NaN where not stated), manoeuvres (list of dicts kind, start_gps,
        stop_gps (None where not stated), line), n_unknown_times (``??:??`` counted),
        test, short, continued (bool), first_line, last_line (1-based), text.
    trims : pandas.DataFrame
        One row per trim-mass move, columns :data:`TRIM_COLUMNS`: satellite, date (UTC, ISO),
        time_gps (NaN where no clock time is given), axis (X/Y/Z, SRF), amount_um (signed
        CoM change, µm), steps, mm (signed move, mm), line.
    acc_modes : pandas.DataFrame
        ACC large-range-mode spans, columns :data:`ACC_MODE_COLUMNS` (stop NaN when no
        return to NRM is stated).
    unparsed : list of tuple, optional
        ``(line, text, reason)`` of every paragraph (or line) that speaks of a CoM calibration
        or a trim mass but could not be read.
    source : str, optional
        The file's path.
    """

    campaigns: pd.DataFrame
    trims: pd.DataFrame
    acc_modes: pd.DataFrame
    unparsed: list = field(default_factory=list)
    source: str = ""


@dataclass
class _Paragraph:
    entry_date: _dt.date
    lines: list  # [(line_no, text stripped)]

    @property
    def first_text(self):
        return self.lines[0][1]

    @property
    def text(self):
        return "\n".join(t for _, t in self.lines)


# ---------------------------------------------------------------------------------------------
# reading

def _entries(path):
    """[(date, text_column, [(line_no, raw line)])] and the non-entry lines before the first."""
    entries, orphans = [], []
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        for line_no, raw in enumerate(f, start=1):
            text = raw.rstrip("\r\n")
            if not text.strip() or text.lstrip().startswith("#"):
                continue
            text = text.expandtabs(8)
            m = _DATE_LINE.match(text)
            if m:
                try:
                    day = _dt.date.fromisoformat(m.group(1))
                except ValueError:
                    raise Level1FormatError(path, line_no, f"entry date {m.group(1)} is not a "
                                            "calendar date", "YYYY-MM-DD") from None
                col = len(m.group(1)) + len(m.group(2))
                entries.append((day, col, [(line_no, " " * col + m.group(3))]))
            elif entries:
                entries[-1][2].append((line_no, text))
            else:
                orphans.append((line_no, text))
    return entries, orphans


def _paragraphs(day, col, lines):
    paras = []
    for line_no, raw in lines:
        stripped = raw.strip()
        indent = len(raw) - len(raw.lstrip())
        new = (not paras or (indent <= col and not stripped.startswith("-"))
               or _SAT_PREFIX.match(stripped) is not None)
        if new:
            paras.append(_Paragraph(day, [(line_no, stripped)]))
        else:
            paras[-1].lines.append((line_no, stripped))
    return paras


def _lead(para):
    """(until date text or None, satellites, is_sub_block, rest) of a paragraph's first line."""
    m = _UNTIL_PREFIX.match(para.first_text)
    first = para.first_text[m.end():] if m else para.first_text
    sats, is_sub, rest = _satellites(first)
    return (m.group(1) if m else None), sats, is_sub, rest


def _is_header(para, lead, next_para, next_lead):
    """A satellite-less CoM calibration line over per-satellite paragraphs, stating no time.

    E.g. "CoM calibration on both spacecraft - tamarab" over "GRACE-C: CMCal start: ..." and
    "GRACE-D: CMCal start: ...".
    """
    if lead[1] or next_para is None or not next_lead[1] or not _COM_CAL.search(para.text):
        return False
    if not (next_lead[2] or _COM_CAL.search(next_para.text)):
        return False
    try:
        return _find_span(para, lead[3], None) is None and not _raw_manoeuvres(para)[0]
    except ValueError:
        return False


def _satellites(text):
    """(satellites, is_sub_block, rest of the text) of a paragraph's first line."""
    m = _SAT_PREFIX.match(text)
    if not m:
        return [], False, text
    sats = [m.group("a").upper()]
    other = m.group("slash") or m.group("b")
    if other and other.upper() not in sats:
        sats.append(other.upper())
    return sorted(sats), bool(m.group("colon")), text[m.end():]


def _clock_s(text):
    """Seconds of day of ``HH:MM``, ``HH:MM:SS`` or ``HHMMSS``; None for ``??:??``."""
    if "?" in text:
        return None
    if ":" not in text:
        h, mi, s = int(text[:2]), int(text[2:4]), int(text[4:6])
    else:
        parts = [int(p) for p in text.split(":")]
        h, mi, s = (parts + [0])[:3]
    if not (0 <= h <= 24 and 0 <= mi < 60 and 0 <= s < 60) or (h == 24 and (mi or s)):
        raise ValueError(f"clock time {text!r} is not a time of day")
    return float(h * 3600 + mi * 60 + s)


def _day_of(text):
    text = text.strip()
    if len(text) == 8 and text.isdigit():
        text = f"{text[:4]}-{text[4:6]}-{text[6:]}"
    return _dt.date.fromisoformat(text)


def _at(day, seconds):
    return _dt.datetime(day.year, day.month, day.day) + _dt.timedelta(seconds=seconds)


def _find_span(para, rest_first, until_day):
    """(start datetime, stop datetime, line) of the paragraph's stated span, or None."""
    for i, (line_no, text) in enumerate(para.lines):
        found = None
        for _, pat in _SPAN_PATTERNS:
            found = pat.search(text)
            if found:
                break
        if found is None and i == 0:
            found = _FROM_TO.search(rest_first)
        if found is None:
            continue
        d0 = _day_of(found.group("ad")) if found.group("ad") else para.entry_date
        t0 = _at(d0, _clock_s(found.group("at")))
        if found.group("bd"):
            t1 = _at(_day_of(found.group("bd")), _clock_s(found.group("bt")))
        else:
            t1 = _at(until_day or d0, _clock_s(found.group("bt")))
            if t1 < t0:  # "22:30 - 10:00" without dates: over midnight
                t1 += _dt.timedelta(days=1)
        if t1 < t0:
            raise ValueError(f"line {line_no}: the span stops ({t1:%Y-%m-%d %H:%M}) before it "
                             f"starts ({t0:%Y-%m-%d %H:%M})")
        return t0, t1, line_no
    return None


def _raw_manoeuvres(para):
    """[(kind, start s of day or None, stop s of day or None, line)] and the unreadable lines."""
    found, bad = [], []
    for line_no, text in para.lines:
        m = _M_STOP.search(text)
        if m:
            t1 = m.group("t1")
            found.append((m.group("kind").lower(), _clock_s(m.group("t0")),
                          _clock_s(t1), line_no))
            continue
        matches = list(_M_LIST.finditer(text)) or list(_M_CMCAL.finditer(text))
        if matches:
            for m in matches:
                for t in re.split(r"\s*,\s*", m.group("times").strip()):
                    found.append((m.group("kind").lower(), _clock_s(t), None, line_no))
            continue
        if _MENTIONS_MANOEUVRE.search(text):
            bad.append((line_no, text, "names a pitch/roll/yaw manoeuvre but no time could be read"))
    return found, bad


def _date_manoeuvres(raw, span, entry_date):
    """Give each manoeuvre clock time its date; returns (manoeuvres, n_unknown_times).

    With a span the date is the one that puts the time inside [start, stop] (the nearest
    day of the span when none does); without a span the entry's date, rolled on by a day
    where a time is earlier than the previous one of the same kind (a list over midnight).
    """
    out, n_unknown = [], 0
    prev = {}
    for kind, s0, s1, line in raw:
        if s0 is None:
            n_unknown += 1
            continue
        if span is not None:
            t0, t1 = span
            days = [t0.date() + _dt.timedelta(days=k) for k in range((t1.date() - t0.date()).days + 1)]
            cands = [_at(d, s0) for d in days]
            inside = [c for c in cands if t0 <= c <= t1]
            start = inside[0] if inside else min(
                cands, key=lambda c: min(abs((c - t0).total_seconds()), abs((c - t1).total_seconds())))
        else:
            day, last = prev.get(kind, (entry_date, None))
            if last is not None and s0 < last:
                day = day + _dt.timedelta(days=1)
            prev[kind] = (day, s0)
            start = _at(day, s0)
        stop = None
        if s1 is not None:
            stop_dt = _at(start.date(), s1)
            if stop_dt < start:
                stop_dt += _dt.timedelta(days=1)
            stop = utc_to_gps(stop_dt)
        out.append({"kind": kind, "start_gps": utc_to_gps(start), "stop_gps": stop, "line": line})
    return out, n_unknown


def _campaign_rows(para, sats, rest, header_flags, until):
    """Campaign rows of one CoM calibration paragraph, or raise ValueError(reason)."""
    text = para.text
    until_day = _dt.date.fromisoformat(until) if until else None
    continued = re.search(r"\bcontinued\b", para.first_text, re.I) is not None
    span = _find_span(para, rest, until_day)
    raw, bad = _raw_manoeuvres(para)
    span_dt = span[:2] if span else None
    manoeuvres, n_unknown = _date_manoeuvres(raw, span_dt, para.entry_date)
    start = stop = np.nan
    if span:
        start, stop = utc_to_gps(span[0]), utc_to_gps(span[1])
    elif continued:
        m = _CONTINUED_UNTIL.search(text)
        if m:
            day = _day_of(m.group("ud")) if m.group("ud") else para.entry_date
            stop = utc_to_gps(_at(day, _clock_s(m.group("ut"))))
    if not continued and not span and not manoeuvres:
        raise ValueError("speaks of a CoM calibration but gives neither a span nor a "
                         "manoeuvre time" + (f" ({n_unknown} times ??:??)" if n_unknown else ""))
    test = header_flags["test"] or re.search(r"calibration\s+test\b", text, re.I) is not None
    short = header_flags["short"] or re.search(r"\bshort\s+CoM", text, re.I) is not None
    rows = [dict(satellite=s, entry_date=para.entry_date.isoformat(), start_gps=start,
                 stop_gps=stop, manoeuvres=[dict(m) for m in manoeuvres],
                 n_unknown_times=n_unknown, test=bool(test), short=bool(short),
                 continued=bool(continued), first_line=para.lines[0][0],
                 last_line=para.lines[-1][0], text=text) for s in sats]
    return rows, bad


def _trim_rows(para, sats):
    rows, bad = [], []
    for line_no, text in para.lines:
        m = _TRIM_MOVE.search(text)
        if m is None:
            if _TRIM_MOVE_WORDS.search(text):
                bad.append((line_no, text, "a trim-mass move not in the form 'trim mass moved in "
                            "+Y direction [by] N steps (x mm) for a change in CoM of +a microns'"))
            continue
        sign = 1.0 if m.group("sign") == "+" else -1.0
        mm = sign * abs(float(m.group("mm")))
        um_text = m.group("um")
        amount = float(um_text) if um_text[0] in "+-" else sign * float(um_text)
        clock = m.group("at") or m.group("paren")
        t = utc_to_gps(_at(para.entry_date, _clock_s(clock))) if clock else np.nan
        for s in sats:
            rows.append(dict(satellite=s, date=para.entry_date.isoformat(), time_gps=t,
                             axis=m.group("axis").upper(), amount_um=amount,
                             steps=int(m.group("steps")), mm=mm, line=line_no))
    return rows, bad


def _acc_mode_rows(para, sats):
    rows = []
    open_rows = {}
    for line_no, text in para.lines:
        m = _ACC_LRM_SPAN.search(text)
        if m and not _ACC_COMMANDED.search(text):
            t0 = utc_to_gps(_at(para.entry_date, _clock_s(m.group("t0"))))
            t1 = utc_to_gps(_at(para.entry_date, _clock_s(m.group("t1"))))
            rows += [dict(satellite=s, start_gps=t0, stop_gps=t1, line=line_no) for s in sats]
            continue
        for m in _ACC_COMMANDED.finditer(text):
            t = utc_to_gps(_at(para.entry_date, _clock_s(m.group("t"))))
            for s in sats:
                if m.group("mode").upper() == "LRM":
                    open_rows[s] = dict(satellite=s, start_gps=t, stop_gps=np.nan, line=line_no)
                    rows.append(open_rows[s])
                elif s in open_rows:
                    open_rows.pop(s)["stop_gps"] = t
    return rows


def read_sce(path) -> Sce:
    """Parse a TN-01a_SCE file into CoM calibration campaigns, trim moves and ACC modes.

    See the module docstring for the layout and the wordings read. A paragraph that speaks
    of a CoM calibration or a trim mass and cannot be read goes to :attr:`Sce.unparsed` and
    is reported with one ``logging.warning`` naming the file and the lines; nothing is
    dropped silently. The file is read as UTF-8, undecodable bytes replaced.

    Parameters
    ----------
    path : str or Path
        The SCE file (TN-01a_SCE.txt).

    Returns
    -------
    Sce
        Campaigns, trims, ACC modes and the unparsed paragraphs.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        When an entry's date is not a calendar date (the file, the line, ``YYYY-MM-DD``).
    """
    path = Path(path)
    entries, orphans = _entries(path)
    campaigns, trims, modes, unparsed = [], [], [], []
    for line_no, text in orphans:
        if _COM_CAL.search(text) or _TRIM.search(text):
            unparsed.append((line_no, text, "before the first dated entry"))
    for day, col, lines in entries:
        paras = _paragraphs(day, col, lines)
        leads = [_lead(p) for p in paras]
        header_flags = {"test": False, "short": False}
        for i, (para, lead) in enumerate(zip(paras, leads)):
            text = para.text
            until, sats, is_sub, rest = lead
            speaks_com = _COM_CAL.search(text) is not None
            speaks_trim = _TRIM.search(text) is not None
            nxt = (paras[i + 1], leads[i + 1]) if i + 1 < len(paras) else (None, None)
            if _is_header(para, lead, *nxt):
                header_flags = {"test": re.search(r"calibration\s+test\b", text, re.I) is not None,
                                "short": re.search(r"\bshort\b", text, re.I) is not None}
                continue
            if not (sats and (is_sub or speaks_com)):
                header_flags = {"test": False, "short": False}
            if not sats and _BOTH.search(text):
                sats = ["C", "D"]
            try:
                modes += _acc_mode_rows(para, sats)
            except ValueError as exc:
                unparsed.append((para.lines[0][0], text, f"ACC mode: {exc}"))
            if not (speaks_com or speaks_trim):
                continue
            if not sats:
                unparsed.append((para.lines[0][0], text, "names no satellite (GRACE-C, GRACE-D)"))
                continue
            if speaks_com:
                try:
                    rows, bad = _campaign_rows(para, sats, rest, header_flags, until)
                except ValueError as exc:
                    unparsed.append((para.lines[0][0], text, str(exc)))
                else:
                    campaigns += rows
                    unparsed += bad
            if speaks_trim:
                try:
                    rows, bad = _trim_rows(para, sats)
                except ValueError as exc:
                    rows, bad = [], [(para.lines[0][0], text, str(exc))]
                trims += rows
                unparsed += bad
                if not rows and not bad:
                    unparsed.append((para.lines[0][0], text,
                                     "speaks of a trim mass but states no trim-mass move"))
    ignored = [n for n, text in orphans if not (_COM_CAL.search(text) or _TRIM.search(text))]
    if ignored:
        log.warning("%s: %d lines before the first dated entry are not comments (lines %s); "
                    "ignored", path, len(ignored), ", ".join(map(str, ignored[:10])))
    if unparsed:
        lines = ", ".join(str(n) for n, _, _ in unparsed)
        log.warning("%s: %d paragraphs speak of a CoM calibration or a trim mass but could not "
                    "be read and were not used (lines %s; first: %s)", path, len(unparsed),
                    lines, unparsed[0][2])
    camp = pd.DataFrame(campaigns, columns=CAMPAIGN_COLUMNS)
    tr = pd.DataFrame(trims, columns=TRIM_COLUMNS)
    acc = pd.DataFrame(modes, columns=ACC_MODE_COLUMNS)
    return Sce(campaigns=camp, trims=tr, acc_modes=acc, unparsed=unparsed, source=str(path))


# ---------------------------------------------------------------------------------------------
# events

def _finite(x):
    return x is not None and np.isfinite(float(x))


def campaign_extent(campaign) -> tuple[float, float] | None:
    """The time a campaign paragraph covers: its span, unioned with its manoeuvres.

    Without a stated span the extent is that of the manoeuvres: first start to last stop,
    a stop not stated taken as start + :data:`MANOEUVRE_DURATION_S`. A "continued ... until"
    paragraph without a start is the instant of its stated stop (it extends the campaign
    before it up to that time; no start is invented).

    Parameters
    ----------
    campaign : mapping
        A row of :attr:`Sce.campaigns` (start_gps, stop_gps, manoeuvres).

    Returns
    -------
    tuple of float or None
        ``(start, stop)`` in GPS s past J2000; None when the paragraph states no time.
    """
    lo, hi = [], []
    start, stop = campaign["start_gps"], campaign["stop_gps"]
    if _finite(start):
        lo.append(float(start))
    if _finite(stop):
        hi.append(float(stop))
        if not _finite(start):
            lo.append(float(stop))
    for m in campaign["manoeuvres"]:
        t0 = float(m["start_gps"])
        t1 = float(m["stop_gps"]) if _finite(m.get("stop_gps")) else t0 + MANOEUVRE_DURATION_S
        lo.append(t0)
        hi.append(t1)
    if not lo or not hi:
        return None
    return min(lo), max(hi)


def sce_events(sce: Sce, satellites, start=None, stop=None, merge_gap_h=24.0) -> pd.DataFrame:
    """CoM calibration events from the SCE, with the conventions of :func:`cmoffset.io.soe.group_events`.

    The campaign paragraphs of one satellite (their extents, :func:`campaign_extent`) form
    one event when they overlap or when the next starts less than ``merge_gap_h`` after
    the current one ends (a campaign over midnight written in two entries, or a last
    manoeuvre logged the next day). A "continued" paragraph that states no time joins the
    satellite's previous campaign; continued paragraphs that state no start and have no
    campaign to extend (none earlier, or none within ``merge_gap_h``) are reported and left
    out.
    ``event_id = f"{sat}_{YYYY-MM-DD}"`` of the UTC day of the start; two events of one
    satellite starting on the same UTC day get ids suffixed ``_2``, ``_3`` ... (reported).

    Parameters
    ----------
    sce : Sce
        The parsed SCE (:func:`read_sce`).
    satellites : str or sequence of str
        "C", "D" or both.
    start, stop : datetime.date or str, optional
        UTC dates; an event is kept when its start lies in [start 00:00 UTC, stop + 1 day
        00:00 UTC). None: no bound.
    merge_gap_h : float, optional
        Largest gap between the campaigns of one event (hours; default 24).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`EVENT_COLUMNS`: event_id, satellite, start, stop (GPS s), n_brackets
        (campaign paragraphs merged), brackets (list of ``[start, stop]``, GPS s, the extent
        of each merged paragraph that states a time), manoeuvres (list of dicts, sorted by start),
        n_unknown_times, sce_lines (list of int), test (every merged paragraph a test);
        sorted by start.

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
        camp = sce.campaigns[sce.campaigns["satellite"] == s]
        timed, untimed = [], []
        for _, c in camp.iterrows():
            ext = campaign_extent(c)
            (timed if ext is not None else untimed).append((ext, c))
        timed.sort(key=lambda ec: (ec[0][0], ec[1]["first_line"]))
        events = []
        for (e0, e1), c in timed:
            if events and e0 - events[-1]["stop"] < gap_s:
                ev = events[-1]
                ev["stop"] = max(ev["stop"], e1)
            else:
                ev = {"start": e0, "stop": e1, "campaigns": [], "brackets": []}
                events.append(ev)
            ev["campaigns"].append(c)
            ev["brackets"].append([float(e0), float(e1)])
        for _, c in untimed:  # "continued See ... Log entries": joins the campaign before it
            before = [ev for ev in events if ev["campaigns"][0]["first_line"] < c["first_line"]]
            if not before:
                log.warning("%s:%s: continued CoM calibration of GRACE%s without an earlier "
                            "campaign; left out", sce.source, c["first_line"], s)
                continue
            before[-1]["campaigns"].append(c)
        seen = {}
        for ev in events:
            cs = ev["campaigns"]
            if all(bool(c["continued"]) and not _finite(c["start_gps"]) and not c["manoeuvres"]
                   for c in cs):
                log.warning("%s:%s: continued CoM calibration of GRACE%s without an earlier "
                            "campaign within %g h; left out", sce.source, cs[0]["first_line"],
                            s, float(merge_gap_h))
                continue
            eid = f"{s}_{utc_day(ev['start']):%Y-%m-%d}"
            seen[eid] = seen.get(eid, 0) + 1
            if seen[eid] > 1:
                log.warning("%s: two events of GRACE%s start on the same UTC day; id %s_%d",
                            sce.source, s, eid, seen[eid])
                eid = f"{eid}_{seen[eid]}"
            if not (lo <= ev["start"] < hi):
                continue
            man = sorted((dict(m) for c in cs for m in c["manoeuvres"]),
                         key=lambda m: m["start_gps"])
            lines = sorted({n for c in cs
                            for n in range(int(c["first_line"]), int(c["last_line"]) + 1)})
            rows.append((eid, s, float(ev["start"]), float(ev["stop"]), len(cs), ev["brackets"], man,
                         int(sum(int(c["n_unknown_times"]) for c in cs)), lines,
                         bool(all(bool(c["test"]) for c in cs))))
    df = pd.DataFrame(rows, columns=EVENT_COLUMNS)
    return df.sort_values(["start", "satellite"], kind="stable").reset_index(drop=True)


# ---------------------------------------------------------------------------------------------
# trims

def trims_table(sce: Sce, satellite) -> pd.DataFrame:
    """One satellite's trims in the format of ``config/trims_gracefo_c.csv`` (paper Table 2).

    The moves of one UTC day and axis are summed (the paper's Table 2 lists 2018-07-18
    +103.0 µm in Y, the sum of two +51.5 µm moves), rounded to the SCE's 0.1 µm.

    Parameters
    ----------
    sce : Sce
        The parsed SCE (:func:`read_sce`).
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
    s = _sat_code(satellite)
    moves = sce.trims[sce.trims["satellite"] == s]
    rows = []
    for (date, axis), g in moves.groupby(["date", "axis"], sort=True):
        rows.append((str(date), str(axis), round(float(g["amount_um"].sum()), 1), "SRF",
                     int(len(g)), [int(n) for n in g["line"]]))
    return pd.DataFrame(rows, columns=TRIMS_TABLE_COLUMNS)


def _trim_key_amounts(table):
    out = {}
    for _, r in table.iterrows():
        key = (str(r["date"])[:10], str(r["axis"]).strip().upper())
        out[key] = out.get(key, 0.0) + float(r["amount_um"])
    return out


def compare_trims(sce_trims, other, tol_um=0.05) -> list[str]:
    """Disagreements between two trims tables (e.g. :func:`trims_table` and Table 2's CSV).

    Rows are matched by UTC date and axis (rows of one table on the same date and axis are
    summed first).

    Parameters
    ----------
    sce_trims : pandas.DataFrame
        A trims table with columns date, axis, amount_um (:func:`trims_table`).
    other : pandas.DataFrame
        The table to check against (same columns, e.g. from
        :func:`cmoffset.simulate.mission.read_trims`).
    tol_um : float, optional
        Largest amount difference taken as agreement (µm; default 0.05, half the SCE's
        0.1 µm resolution).

    Returns
    -------
    list of str
        One message per trim missing from ``other``, extra in ``other``, or with a
        different amount; empty when the tables agree.
    """
    a, b = _trim_key_amounts(sce_trims), _trim_key_amounts(other)
    problems = []
    for key in sorted(set(a) | set(b)):
        date, axis = key
        if key not in b:
            problems.append(f"{date} {axis}: {a[key]:+.1f} µm in the SCE, missing from the other table")
        elif key not in a:
            problems.append(f"{date} {axis}: {b[key]:+.1f} µm in the other table, not in the SCE")
        elif abs(a[key] - b[key]) > float(tol_um):
            problems.append(f"{date} {axis}: amount {a[key]:+.1f} µm in the SCE, {b[key]:+.1f} µm "
                            f"in the other table (tolerance {float(tol_um):g} µm)")
    return problems


#: largest difference (mm) between an SCE move (written to 0.1 mm) and its SOE MTEA record
MM_TOLERANCE = 0.05 + 1e-9


def soe_trim_moves(soe) -> pd.DataFrame:
    """Trim-mass moves from the SOE's ``MTEA`` records (3 values dX dY dZ, mm).

    The all-zero default record (time 0.0, every value 0) is not a trim and is skipped; a
    record of ``GRACEX`` is a move of each satellite; each non-zero component is one move.
    A record without 3 values is reported and skipped.

    Parameters
    ----------
    soe : cmoffset.io.soe.Soe
        The parsed SOE (:func:`cmoffset.io.soe.read_soe`).

    Returns
    -------
    pandas.DataFrame
        Columns satellite, date (UTC, ISO), time_gps, axis, mm, line.
    """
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


def check_trims_against_soe(sce_trims_moves, soe) -> list[str]:
    """Match the SCE's trim-mass moves with the SOE's ``MTEA`` records.

    A move matches a record component of the same satellite, UTC day and axis whose mm
    value agrees within :data:`MM_TOLERANCE` (the SCE writes mm to 0.1 mm); each record
    component matches one move at most. The default MTEA record is not a trim
    (:func:`soe_trim_moves`).

    Parameters
    ----------
    sce_trims_moves : pandas.DataFrame
        :attr:`Sce.trims` (satellite, date, axis, mm, line).
    soe : cmoffset.io.soe.Soe
        The parsed SOE.

    Returns
    -------
    list of str
        One message per SCE move without an SOE record and per SOE record component without
        an SCE move; empty when they agree.
    """
    soe_moves = soe_trim_moves(soe)
    used = set()
    problems = []
    for _, mv in sce_trims_moves.iterrows():
        match = None
        for j, r in soe_moves.iterrows():
            if (j not in used and r["satellite"] == mv["satellite"] and r["date"] == mv["date"]
                    and r["axis"] == str(mv["axis"]).upper()
                    and abs(r["mm"] - float(mv["mm"])) <= MM_TOLERANCE):
                match = j
                break
        if match is None:
            problems.append(f"SCE line {int(mv['line'])}: GRACE-{mv['satellite']} {mv['date']} "
                            f"{mv['axis']} {float(mv['mm']):+.1f} mm has no SOE MTEA record")
        else:
            used.add(match)
    for j, r in soe_moves.iterrows():
        if j not in used:
            problems.append(f"SOE line {r['line']}: MTEA GRACE{r['satellite']} {r['date']} "
                            f"{r['axis']} {r['mm']:+.3f} mm has no SCE trim move")
    return problems


# ---------------------------------------------------------------------------------------------
# writing

_KIND_NAME = {"pitch": "Pitch", "roll": "Roll", "yaw": "Yaw"}
_AUTHOR = "cmoffset-sim"
_SAME_DAY_WORDINGS = ("list", "cmcal", "fromto")
_MIDNIGHT_WORDINGS = ("until", "twoentry", "cmcal")


def _utc_minute(t_gps):
    """The UTC instant of ``t_gps`` rounded to the minute (the SCE's resolution)."""
    u = gps_to_utc(float(t_gps)) + _dt.timedelta(seconds=30)
    return u.replace(second=0, microsecond=0)


def _hm(t_gps):
    return f"{_utc_minute(t_gps):%H:%M}"


def _records(obj):
    if obj is None:
        return []
    if isinstance(obj, pd.DataFrame):
        return obj.to_dict("records")
    return [dict(r) for r in obj]


def _sorted_manoeuvres(c):
    return sorted((m for m in c.get("manoeuvres") or [] if _finite(m.get("start_gps"))),
                  key=lambda m: float(m["start_gps"]))


def _kind_lists(c):
    by_kind = {}
    for m in _sorted_manoeuvres(c):
        by_kind.setdefault(str(m["kind"]).lower(), []).append(_hm(m["start_gps"]))
    return by_kind


def _stop_form_lines(c):
    out = []
    for m in _sorted_manoeuvres(c):
        name = _KIND_NAME[str(m["kind"]).lower()]
        if _finite(m.get("stop_gps")):
            out.append(f"- {_hm(m['start_gps'])} - {_hm(m['stop_gps'])} {name} maneuver")
        else:
            out.append(f"- {name} maneuver at {_hm(m['start_gps'])}")
    return out


def _list_form_lines(c):
    out = []
    for kind, times in _kind_lists(c).items():
        plural = "s" if len(times) > 1 else ""
        out.append(f"- {_KIND_NAME[kind]} maneuver{plural} at {', '.join(times)}")
    return out


def _cmcal_block(c):
    sat = c["satellite"]
    u0, u1 = _utc_minute(c["start_gps"]), _utc_minute(c["stop_gps"])
    lines = [f"GRACE-{sat}: CMCal start: {u0:%Y%m%d %H:%M}, CMCal end: {u1:%Y%m%d %H:%M}"]
    kinds = list(_kind_lists(c).items())
    for i, (kind, times) in enumerate(kinds):
        lead = "         CMCal maneuvers: " if i == 0 else " " * 26
        lines.append(f"{lead}{_KIND_NAME[kind]}: {', '.join(times)}")
    return lines


def _test_word(c):
    return " test" if c.get("test") else ""


def _signed(lines):
    """The paragraph's lines with the operator's signature on the last, as in the real file."""
    return lines[:-1] + [f"{lines[-1]} - {_AUTHOR}"]


def _campaign_paragraphs(c, wording):
    """{utc date: [paragraph lines]} of one campaign in one wording (not 'cmcal')."""
    sat = c["satellite"]
    u0, u1 = _utc_minute(c["start_gps"]), _utc_minute(c["stop_gps"])
    tw = _test_word(c)
    if wording == "list":
        head = f"GRACE-{sat} performed CoM calibration{tw} - NOM-AH from {u0:%H:%M} - {u1:%H:%M}"
        body = _list_form_lines(c)
        pad = " " * (len(f"GRACE-{sat} performed CoM calibration{tw} "))
        return {u0.date(): _signed([head] + [pad + b for b in body])}
    if wording == "fromto":
        head = f"GRACE-{sat} performed a CoM calibration{tw} from {u0:%H:%M} to {u1:%H:%M}"
        return {u0.date(): _signed([head] + ["        " + b for b in _stop_form_lines(c)])}
    if wording == "until":
        head = f"Until {u1:%Y-%m-%d} GRACE-{sat} performed CoM calibration{tw}"
        body = [f"- NOM-AH {u0:%Y-%m-%d %H:%M} - {u1:%Y-%m-%d %H:%M}"] + _list_form_lines(c)
        return {u0.date(): _signed([head] + body)}
    if wording == "twoentry":
        head = (f"GRACE-{sat} performed a CoM calibration{tw} from {u0:%Y-%m-%d %H:%M} to "
                f"{u1:%Y-%m-%d %H:%M}")
        first = _signed([head] + ["        " + b for b in _stop_form_lines(c)])
        second = [f"GRACE-{sat} continued CoM calibration until {u1:%H:%M} - {_AUTHOR}"]
        return {u0.date(): first, u1.date(): second}
    raise ValueError(f"unknown SCE wording {wording!r}")


#: trim-mass travel per MTE step (mm): 2487 steps = 6.2 mm, 725 steps = 1.8 mm (SCE 2018-07-18/24)
MM_PER_STEP = 0.0025
#: CoM change per MTE step (µm): 2487 steps = 51.5 µm (0.02071), 725 steps = 15.0 µm (0.02069)
UM_PER_STEP = 0.0207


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


def _trim_paragraph(sat, moves, k):
    """Lines of one day's trim moves of one satellite ("performed mass trims" form)."""
    moves = sorted(moves, key=lambda m: float(m["time_gps"]))
    t_first, t_last = float(moves[0]["time_gps"]), float(moves[-1]["time_gps"])
    head = f"GRACE-{sat} performed mass trims - ACC commanded into LRM mode at {_hm(t_first - 300)}"
    pad = " " * len(f"GRACE-{sat} performed mass trims ")
    body = [f"- MTE-A switched on at {_hm(t_first - 120)}"]
    for j, m in enumerate(moves):
        if not (_finite(m.get("mm")) and _finite(m.get("steps"))):
            m = dict(m, **dict(zip(("steps", "mm"), trim_steps_mm(m["amount_um"]))))
        mm = float(m["mm"])
        amount = float(m["amount_um"])
        sign = "+" if (mm > 0 or (mm == 0 and amount >= 0)) else "-"
        what = (f"trim mass moved in {sign}{str(m['axis']).upper()} direction")
        tail = f"for a change in CoM of {amount:+.1f} microns"
        if (j + k) % 2 == 0:
            body.append(f"- At {_hm(m['time_gps'])} {what} {int(m['steps'])} steps ({mm:.1f} mm) {tail}")
        else:
            body.append(f"- {what[0].upper()}{what[1:]} by {int(m['steps'])} steps ({mm:.1f} mm) "
                        f"{tail} ({_hm(m['time_gps'])})")
    body.append(f"- ACC commanded into NRM mode at {_hm(t_last + 300)}")
    body.append(f"- MTE-A switched off at {_hm(t_last + 420)} - {_AUTHOR}")
    return [head] + [pad + b for b in body]


def _noise_paragraphs(first_day, last_day):
    """Look-alike entries that are not CoM calibrations (thruster, KBR, IPU, plateau test)."""
    before = first_day - _dt.timedelta(days=1)
    after = last_day + _dt.timedelta(days=1)
    return {
        before: [
            ["GRACE-C performed a calibration maneuver from 06:19:26 to 06:21:33 (2.0 cm/sec) "
             "using both OCT thrusters"],
            ["GRACE-D performed a drift stop  maneuver from 10:55:57 to 11:02:43 (6.0 cm/sec) "
             "using both OCT thrusters"],
        ],
        after: [
            ["GRACE-C and GRACE-D performed KBR calibration maneuvers from 04:10 to 04:40"],
            ["GRACE-D IPU reset at 11:00:00.0000, then KBR tracking start at 11:03"],
            [f"Thruster plateau test on both satellites beginning at ~13:30 - {_AUTHOR}"],
        ],
    }


def write_sce(path, campaigns, trims, wording_seed=0, note: str = "") -> Path:
    """Write a TN-01a-style SCE file (the real header, entries by date) atomically.

    The campaigns are written in the real wordings, rotating deterministically with
    ``wording_seed``: the "NOM-AH from HH:MM - HH:MM" list form, the "CMCal start:" form (the
    campaigns of both satellites that start on one UTC day in one entry), the "from HH:MM to
    HH:MM" form with "HH:MM - HH:MM Roll maneuver" lines; a campaign over midnight in the
    "Until YYYY-MM-DD" form, the two-entry "from <date> to <date>" + "continued CoM
    calibration until" form or the "CMCal start:" form. Trim moves are written in the
    "performed mass trims" form, one paragraph per satellite and UTC day, framed by ACC LRM
    mode 5 min before the first move and NRM mode 5 min after the last, and MTE-A on/off
    lines (the simulated log's narrative: :attr:`Sce.acc_modes` reads them back). Look-alike
    entries (a thruster calibration manoeuvre, a drift stop, a KBR calibration, an IPU
    reset, a thruster plateau test) go on the day before the first and after the last item.
    Times are rounded to the minute (UTC), as in the real file.

    Parameters
    ----------
    path : str or Path
        The file to write.
    campaigns : pandas.DataFrame or iterable of dict
        satellite ("C"/"D"), start_gps, stop_gps (GPS s), manoeuvres (list of dicts kind
        "pitch"/"roll"/"yaw", start_gps, stop_gps or None), test (optional bool).
    trims : pandas.DataFrame or iterable of dict
        Trim moves: satellite, time_gps, axis (X/Y/Z), amount_um (signed, µm), and optionally
        mm (signed) and steps (where absent or NaN: :func:`trim_steps_mm`).
    wording_seed : int, optional
        Shifts the rotation of the wordings (default 0).
    note : str, optional
        A comment line (``# ...``) written after the header, e.g. that the file is simulated.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        When a campaign has no finite start or stop, or names a satellite other than C/D.
    """
    camps = _records(campaigns)
    for c in camps:
        c["satellite"] = _sat_code(c["satellite"])
        if not (_finite(c.get("start_gps")) and _finite(c.get("stop_gps"))):
            raise ValueError(f"campaign of GRACE-{c['satellite']} needs a finite start_gps and "
                             f"stop_gps (got {c.get('start_gps')!r}, {c.get('stop_gps')!r})")
    camps.sort(key=lambda c: (float(c["start_gps"]), c["satellite"]))
    moves = _records(trims)
    for m in moves:
        m["satellite"] = _sat_code(m["satellite"])
    days: dict = {}

    def add(day, para):
        days.setdefault(day, []).append(para)

    groups: dict = {}
    for c in camps:
        groups.setdefault(_utc_minute(c["start_gps"]).date(), []).append(c)
    n_midnight = 0
    for g, (day, group) in enumerate(sorted(groups.items())):
        wording = _SAME_DAY_WORDINGS[(int(wording_seed) + g) % len(_SAME_DAY_WORDINGS)]
        tests = {bool(c.get("test")) for c in group}
        if wording == "cmcal" and len(tests) == 1:
            who = "both spacecraft" if len({c["satellite"] for c in group}) > 1 else \
                f"GRACE-{group[0]['satellite']}"
            over = any(_utc_minute(c["stop_gps"]).date() != day for c in group)
            head = (f"CoM calibration{' test' if tests == {True} else ''} on {who}"
                    f"{', extending into the next day' if over else ''} - {_AUTHOR}")
            add(day, [head])
            for c in group:
                add(day, _cmcal_block(c))
            continue
        for c in group:
            w = wording if wording != "cmcal" else "fromto"
            if _utc_minute(c["stop_gps"]).date() != _utc_minute(c["start_gps"]).date():
                w = _MIDNIGHT_WORDINGS[(int(wording_seed) + n_midnight) % len(_MIDNIGHT_WORDINGS)]
                n_midnight += 1
                if w == "cmcal":
                    add(day, [f"CoM calibration{_test_word(c)} on GRACE-{c['satellite']}, "
                              f"extending into the next day - {_AUTHOR}"])
                    add(day, _cmcal_block(c))
                    continue
            for d, para in _campaign_paragraphs(c, w).items():
                add(d, para)
    trim_days: dict = {}
    for m in moves:
        if not _finite(m.get("time_gps")):
            raise ValueError(f"trim move of GRACE-{m['satellite']} needs a finite time_gps")
        trim_days.setdefault((_utc_minute(m["time_gps"]).date(), m["satellite"]), []).append(m)
    for k, ((day, sat), ms) in enumerate(sorted(trim_days.items())):
        add(day, _trim_paragraph(sat, ms, k + int(wording_seed)))
    if days:
        for day, paras in _noise_paragraphs(min(days), max(days)).items():
            for p in paras:
                add(day, p)
    out = [SCE_HEADER.rstrip("\n")] + ([f"# {note}"] if note else [])
    for day in sorted(days):
        for i, para in enumerate(days[day]):
            lead = f"{day:%Y-%m-%d} " if i == 0 else " " * 11
            out.append(lead + para[0])
            out += [" " * 11 + line for line in para[1:]]
    return write_text_atomic(path, "\n".join(out) + "\n")
