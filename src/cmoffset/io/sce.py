"""GRACE-FO spacecraft events (TN-01a_SCE.txt): the CoM calibration campaigns, read from free text.

GRACE-FO's SOE has no ``CMCAL`` records; its CoM calibration campaigns are written only in
TN-01a_SCE, the operators' log, by hand, weekly, in wordings that change (docs/formats.md,
``../shared/real/README.md``). Layout::

    # comment lines (the header)
    YYYY-MM-DD GRACE-C performed CoM calibration - NOM-AH from 01:05 - 15:40
                                                 - Pitch maneuvers at 01:20, 11:02, 12:36
               GRACE-D performed ...

An *entry* starts with its UTC date; the column after the date is its text column. A line
that starts with a satellite designator (``GRACE-C``, ``GRACE-D:``, ``GRACE-C/D``, ``Until
<date> GRACE-C``), or a line indented to the text column (or less) that starts with a word,
starts a new *paragraph*; every other line (indented deeper, a bullet, a clock time, a
manoeuvre kind) continues the current one.

How a campaign is read (the rules, not a list of sentences; the tokens are in
:mod:`cmoffset.io.sce_text`):

1. **A mention is never lost.** Every paragraph that names a CoM calibration in any spelling
   (CMCal, CoM calibration, Center-of-Mass calibration ...) -- or a satellite's block under
   such a header ("CoM calibration on both spacecraft" over "GRACE-C: ...") -- makes a
   campaign of each satellite it names (both when it names none, reported), whatever its
   times say. Times that can be read bound it (``times_from = "text"``); where none can, it
   covers its entry day, and the next day too where the text says so ("following day",
   "next day", "continuing through <date>", "ended on <date>") (``times_from = "day"``); the
   windows then come from the data. What could not be read is in :attr:`Sce.unparsed`, what
   contradicts itself in :attr:`Sce.warnings`, each with its line: reported, never a reason
   to drop.
2. **The span** is read from the clock times of the lines that speak of the campaign (a CoM
   calibration, NOM-AH, CMCal, or a start/stop word next to the time): the first time is its
   start, a time after "to", "until", "end", "ended", a range dash ... its stop; a date or
   "the following day" written with a time dates it; a stop without a date is on the start's
   day, or the next one where it is earlier (over midnight).
3. **Manoeuvres**: the clock times on a line that names a kind (pitch / roll / yaw, any case)
   belong to that kind -- the times after it ("Pitch: 04:49, 06:37", "Yaw maneuver at
   14:40"), or the times before it where the line opens with them ("00:21 - 00:24 Yaw
   maneuver", ``04:49:00 – 04:52:00 / PITCH / ...``); ``t0 - t1`` (any dash, or "to") is a
   start and a stated stop. Repeats (the same kind within 150 s, e.g. a remark "Sun
   interference ... for Yaw calibration around 00:22") are one manoeuvre.
4. **Times resolved against the stated span**: a manoeuvre's clock time goes on the day that
   puts it inside the paragraph's span (a list that runs past midnight without saying so);
   a time that no day puts inside is reported with its line and kept on the nearest day.
   Without a span the campaign is the shortest stretch of the day circle that holds all its
   times, starting on the entry day (a list over midnight: "Yaw: 22:51, 00:25").
5. **Events**: the campaigns of one satellite that overlap or lie closer than
   ``merge_gap_h`` form one event (both halves of a campaign written on two days); a
   campaign without a time joins an event that covers its day, else makes its own.

Look-alikes (thruster "calibration maneuver", KBR calibrations, drift stops, plateau tests)
do not name a CoM calibration and are not campaigns. Trims: :mod:`cmoffset.io.sce_trims`;
checks against other documents: :mod:`cmoffset.io.coverage`; the simulated log's writer:
:mod:`cmoffset.simulate.sce_log`.
"""

from __future__ import annotations

import datetime as _dt
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from cmoffset.errors import Level1FormatError
from cmoffset.io import sce_text as tx
from cmoffset.io.sce_trims import TRIM_COLUMNS, trim_rows
from cmoffset.timeutil import utc_day, utc_to_gps

log = logging.getLogger(__name__)

#: assumed length of a manoeuvre whose stop is not stated (s): the real stated ones last 3 min
MANOEUVRE_DURATION_S = 180.0
#: the log writes clock times to the minute: a manoeuvre logged at HH:MM starts within ±30 s of it (s)
LOG_ROUNDING_S = 30.0
#: two manoeuvre times of one kind closer than this are one manoeuvre (s): a remark repeating it
SAME_MANOEUVRE_S = 150.0
#: a ``t0 - t1`` pair longer than this is two times, not one manoeuvre's start and stop (s)
LONGEST_MANOEUVRE_S = 1800.0
#: the longest campaign of the real log (GRACE-D 2019-06-22 20:26 .. 06-23 13:00: 16.6 h), rounded
#: up: the stretch before a stated stop that a campaign known only by its stop may cover (h)
LONGEST_CAMPAIGN_H = 18.0
#: how far outside its span a manoeuvre time may lie and still be inside (s): the span is written
#: to the minute, a manoeuvre that starts at the span's stop runs 3 min past it
SPAN_SLACK_S = MANOEUVRE_DURATION_S + 60.0

CAMPAIGN_COLUMNS = ["satellite", "entry_date", "start_gps", "stop_gps", "manoeuvres",
                    "n_unknown_times", "test", "short", "continued", "times_from",
                    "day_start_gps", "day_stop_gps", "first_line", "last_line", "text"]
ACC_MODE_COLUMNS = ["satellite", "start_gps", "stop_gps", "line"]
EVENT_COLUMNS = ["event_id", "satellite", "start", "stop", "n_brackets", "brackets", "manoeuvres",
                 "n_unknown_times", "sce_lines", "test", "times_from"]

_DATE_LINE = re.compile(r"^(\d{4}-\d{2}-\d{2})(\s+)(.*)$")
_UNTIL_PREFIX = re.compile(r"^\W*Until\s+(\d{4}-\d{2}-\d{2})\b", re.I)
_CONTINUES_LINE = re.compile(r"^(?:[-•*·(]|\d|\?\?)|^(?:pitch|roll|yaw)\b|^CMCal\s+man", re.I)
_CONTINUED = re.compile(r"\bcontinu\w*", re.I)
#: "test" on the line that names the CoM calibration ("CoM calibration test", "CMCal test started"),
#: not "to test" (a purpose)
_TEST = re.compile(r"(?<!\bto\s)\btest\b", re.I)
_SHORT = re.compile(r"\bshort\b", re.I)
#: "continuing through 2019-09-29", "ended on 2019-09-29", "until 2019-09-29", "into 2019-09-29"
_LAST_DAY = re.compile(r"\b(?:through|thru|until|till|ended\s+on|ending\s+on|into|to)\s+(?:the\s+)?"
                       r"(?=\d{4}[-/]\d{1,2}[-/]\d{1,2}|20\d{6}\b|[A-Za-z]{3,9}\.?\s+\d{1,2}\b|\d{1,2}\s+[A-Za-z]{3,9})", re.I)
_ACC_LRM_SPAN = re.compile(r"\bACC\b.*?\bLRM\s+mode\s+(?:from\s+)?(?P<t0>\d{1,2}:\d{2})\s*(?:to|-)\s*"
                           r"(?P<t1>\d{1,2}:\d{2})", re.I)
_ACC_COMMANDED = re.compile(r"\bACC\s+commanded\s+into\s+(?P<mode>LRM|NRM)\s+mode\s+at\s+"
                            r"(?P<t>\d{1,2}:\d{2})", re.I)
_ORPHAN_WORDS = re.compile(r"\btrim", re.I)


@dataclass
class Sce:
    """A parsed TN-01a_SCE file (:func:`read_sce`).

    Parameters
    ----------
    campaigns : pandas.DataFrame
        One row per satellite and CoM calibration paragraph, columns :data:`CAMPAIGN_COLUMNS`:
        satellite ("C"/"D"), entry_date (UTC, ISO), start_gps / stop_gps (the stated span, GPS
        s past J2000, NaN where not read), manoeuvres (list of dicts kind, start_gps, stop_gps
        (None where not stated), line), n_unknown_times (``??:??`` counted), test, short,
        continued (bool), times_from ("text": a time was read; "day": none was, the campaign
        covers ``day_start_gps`` .. ``day_stop_gps``, its entry day or two), first_line,
        last_line (1-based), text.
    trims : pandas.DataFrame
        One row per trim-mass move stated in prose (:mod:`cmoffset.io.sce_trims`).
    acc_modes : pandas.DataFrame
        ACC large-range-mode spans, columns :data:`ACC_MODE_COLUMNS` (stop NaN when no
        return to NRM is stated).
    unparsed : list of tuple, optional
        ``(line, text, reason)`` of what speaks of a CoM calibration or a trim but could not be
        read (the campaign is still made, from what could).
    warnings : list of tuple, optional
        ``(line, text, reason)`` of what was read but contradicts the paragraph (a time outside
        its span, a span that stops before it starts, no satellite named).
    first_date, last_date : datetime.date or None, optional
        The first and last entry dates: the stretch of time the file speaks for.
    source : str, optional
        The file's path.
    """

    campaigns: pd.DataFrame
    trims: pd.DataFrame
    acc_modes: pd.DataFrame
    unparsed: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    first_date: _dt.date | None = None
    last_date: _dt.date | None = None
    source: str = ""


@dataclass
class Paragraph:
    """One paragraph of an entry: its date and its lines ``(line_no, stripped text)``.

    Parameters
    ----------
    entry_date : datetime.date
        The entry's UTC date.
    lines : list of tuple
        ``(line number, text)``, 1-based, stripped.
    """

    entry_date: _dt.date
    lines: list

    @property
    def first_text(self) -> str:
        """The first line's text."""
        return self.lines[0][1]

    @property
    def first_line(self) -> int:
        """The first line's number."""
        return self.lines[0][0]

    @property
    def text(self) -> str:
        """All lines, joined by newlines."""
        return "\n".join(t for _, t in self.lines)


# ---------------------------------------------------------------------------------------------
# entries and paragraphs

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


def entry_paragraphs(day: _dt.date, col: int, lines) -> list[Paragraph]:
    """Split one entry's lines into paragraphs (see the module docstring).

    Parameters
    ----------
    day : datetime.date
        The entry's date.
    col : int
        The entry's text column (after the date).
    lines : list of tuple
        ``(line number, raw line)`` of the entry, the date replaced by blanks.

    Returns
    -------
    list of Paragraph
        In file order.
    """
    paras = []
    for line_no, raw in lines:
        stripped = raw.strip()
        indent = len(raw) - len(raw.lstrip())
        new = (not paras or tx.starts_with_satellite(stripped)
               or (indent <= col and not _CONTINUES_LINE.match(stripped)))
        if new:
            paras.append(Paragraph(day, [(line_no, stripped)]))
        else:
            paras[-1].lines.append((line_no, stripped))
    return paras


# ---------------------------------------------------------------------------------------------
# one paragraph: span, manoeuvres

_at = tx.at_clock
sat_code = tx.sat_code


def _has_span_words(text):
    return bool(tx.SPAN_CONTEXT.search(text) or tx.COM_CALIBRATION.search(text)
                or re.search(r"\b(?:from|start\w*|began|begin\w*|until|end(?:ed|s)?)\b", text, re.I))


@dataclass
class _Read:
    """What one paragraph's lines give: span points, manoeuvre clocks, unread lines."""

    span: list = field(default_factory=list)        # [(line_no, TimePoint)]
    manoeuvres: list = field(default_factory=list)  # [(kind, TimePoint, TimePoint or None, line_no, list date)]
    n_unknown: int = 0
    unread: list = field(default_factory=list)      # [(line_no, text, reason)]


def _kind_times(points, kinds, text):
    """[(kind, [TimePoint])] of a line with kinds: the times after each kind, or before it."""
    first_kind = kinds[0][0]
    before = [p for p in points if p.clock.end <= first_kind]
    if before:  # "00:21 - 00:24 Yaw maneuver", "04:49:00 – 04:52:00 / PITCH / ..."
        out, lo = [], 0
        for k0, _, kind in kinds:
            out.append((kind, [p for p in points if lo <= p.clock.start < k0]))
            lo = k0
        # times after the last kind, when the line opened with times: more of the last kind
        out[-1][1].extend(p for p in points if p.clock.start >= kinds[-1][1])
        return out
    out = []
    for j, (_, k1, kind) in enumerate(kinds):
        hi = kinds[j + 1][0] if j + 1 < len(kinds) else len(text)
        out.append((kind, [p for p in points if k1 <= p.clock.start < hi]))
    return out


def _pairs(points):
    """[(start TimePoint, stop TimePoint or None)] of one kind's times: ``t0 - t1`` pairs, else single times."""
    out, i = [], 0
    while i < len(points):
        p = points[i]
        q = points[i + 1] if i + 1 < len(points) else None
        if (q is not None and (q.dash_before or q.role == "stop") and p.clock.seconds is not None
                and q.clock.seconds is not None
                and 0 < (q.clock.seconds - p.clock.seconds) % 86400.0 <= LONGEST_MANOEUVRE_S):
            out.append((p, q))
            i += 2
        else:
            out.append((p, None))
            i += 1
    return out


def read_paragraph_times(para: Paragraph) -> _Read:
    """The span points and manoeuvre clock times a CoM calibration paragraph states.

    A line that names a kind gives manoeuvres (the module docstring, rule 3); the clock times
    of a line that speaks of the campaign (rule 2), or of the part of a kind's line before
    the kind where that part does, give the span; other clock times (an LRI command at
    14:10, an STR2 switch) are not the campaign's.

    Parameters
    ----------
    para : Paragraph
        The paragraph.

    Returns
    -------
    _Read
        ``span`` [(line, TimePoint)], ``manoeuvres`` [(kind, TimePoint, TimePoint or None, line,
        the date a line above states for the list or None)],
        ``n_unknown`` (``??:??`` manoeuvre times; each also a manoeuvre whose start TimePoint has
        no seconds), ``unread`` [(line, text, reason)].
    """
    out = _Read()
    list_date = None
    for line_no, text in para.lines:
        points = tx.time_points(text, para.entry_date)
        kinds = tx.kinds_on(text)
        if not points:  # "CMCal maneuvers were executed on 15-May:": the date of the times below
            near = [d for _, _, d in tx.find_dates(text, para.entry_date.year)
                    if abs((d - para.entry_date).days) <= 3]
            list_date = near[-1] if near else list_date
        if kinds:
            k0 = kinds[0][0]
            pre = [p for p in points if p.clock.end <= k0]
            if pre and _has_span_words(text[:k0]):
                out.span += [(line_no, p) for p in pre]
                points = [p for p in points if p.clock.end > k0]
            timed = False
            for kind, pts in _kind_times(points, kinds, text):
                for p0, p1 in _pairs(pts):
                    timed = True
                    if p0.clock.seconds is None:   # "??:??": the manoeuvre is named, its time is not
                        out.n_unknown += 1
                        out.manoeuvres.append((kind, p0, None, line_no, list_date))
                        continue
                    out.manoeuvres.append((kind, p0, p1 if (p1 and p1.clock.seconds is not None) else None,
                                           line_no, list_date))
            if not timed and tx.MANOEUVRE_WORD.search(text) and not points:
                out.unread.append((line_no, text, "names a pitch/roll/yaw manoeuvre but no time "
                                   "could be read"))
            continue
        if points and (_has_span_words(text) or any(p.role for p in points)):
            out.span += [(line_no, p) for p in points]
    return out


def _span_from_points(points, entry_date, until_day):
    """(start datetime or None, stop datetime or None, line, problem or None) of the span points."""
    start = stop = None
    line = None
    start_pt = stop_pt = None
    for ln, p in points:
        if p.clock.seconds is None:
            continue
        if start_pt is None and p.role != "stop":
            start_pt, line = p, ln
        elif p.role == "stop" or (start_pt is not None and stop_pt is None and not p.role):
            if start_pt is not None or stop_pt is None:
                stop_pt, line = p, (line or ln)
    if start_pt is not None:
        d0 = start_pt.date or (entry_date + _dt.timedelta(days=start_pt.day_shift))
        start = _at(d0, start_pt.clock.seconds)
    if stop_pt is not None:
        if stop_pt.date:
            stop = _at(stop_pt.date, stop_pt.clock.seconds)
        elif stop_pt.day_shift:
            stop = _at((start or _at(entry_date, 0)).date() + _dt.timedelta(days=1), stop_pt.clock.seconds)
        elif until_day is not None:
            stop = _at(until_day, stop_pt.clock.seconds)
        else:
            stop = _at(start.date() if start else entry_date, stop_pt.clock.seconds)
            if start is not None and stop < start:  # "22:30 - 10:00": over midnight
                stop += _dt.timedelta(days=1)
    if start is not None and stop is not None and stop < start:
        return None, None, line, (f"the span stops ({stop:%Y-%m-%d %H:%M}) before it starts "
                                  f"({start:%Y-%m-%d %H:%M}); its times are not used")
    if start is not None and stop is not None and (stop - start) > _dt.timedelta(hours=48):
        return start, stop, line, (f"the span {start:%Y-%m-%d %H:%M} .. {stop:%Y-%m-%d %H:%M} is "
                                   "longer than two days")
    return start, stop, line, None


def _circular_start(seconds):
    """The clock time that opens the shortest stretch of the day circle holding all ``seconds``."""
    s = sorted(set(seconds))
    if len(s) < 2:
        return s[0] if s else 0.0
    gaps = [(s[(i + 1) % len(s)] - s[i]) % 86400.0 for i in range(len(s))]
    return s[(int(np.argmax(gaps)) + 1) % len(s)]


def date_manoeuvres(manoeuvres, entry_date, start=None, stop=None):
    """Give each manoeuvre clock time its date; returns (manoeuvres, warnings).

    A time's day is counted from its list's stated date ("executed on 16-May:"), else the
    entry's. A time the text dates itself ("02:36 (next day)", "on 2019-09-29 at 00:02") keeps
    that date. Otherwise, with a span (``start`` and/or ``stop``), a time goes on the day that
    puts it inside the span (within :data:`SPAN_SLACK_S`; a span known only at one end reaches
    :data:`LONGEST_CAMPAIGN_H` the other way); without one, on the base day, except the times
    before the start of the shortest stretch of the day circle that holds them all, which go on
    the next day (a list over midnight). A time that no day puts inside the span is kept on the
    day nearest it and reported.

    Parameters
    ----------
    manoeuvres : list of tuple
        ``(kind, TimePoint start, TimePoint stop or None, line, list date or None)``.
    entry_date : datetime.date
        The entry's date.
    start, stop : datetime.datetime, optional
        The paragraph's span (UTC).

    Returns
    -------
    tuple
        (list of dicts kind, start_gps, stop_gps (None where not stated), line; a ``??:??``
        manoeuvre has start_gps None and ``after_gps``, the start of the timed manoeuvre written
        before it (None: none); list of ``(line, reason)`` for times outside the span).
    """
    out, problems = [], []
    slack = _dt.timedelta(seconds=SPAN_SLACK_S)
    reach = _dt.timedelta(hours=LONGEST_CAMPAIGN_H)
    lo = hi = None
    if start is not None or stop is not None:
        lo = (start if start is not None else stop - reach) - slack
        hi = (stop if stop is not None else start + reach) + slack
    free = [p0.clock.seconds for _, p0, _, _, _ in manoeuvres
            if p0.clock.seconds is not None and p0.date is None and not p0.day_shift]
    open_s = _circular_start(free) if (lo is None and free) else None
    anchor = None                  # the start of the timed manoeuvre before, in the text's order
    for kind, p0, p1, line, list_date in manoeuvres:
        base = list_date or entry_date
        sec = p0.clock.seconds
        if sec is None:            # "??:??": named, untimed; it follows the time written before it
            out.append({"kind": kind, "start_gps": None, "stop_gps": None, "line": int(line), "after_gps": anchor})
            continue
        if p0.date is not None or p0.day_shift:
            t0 = _at(p0.date or base + _dt.timedelta(days=p0.day_shift), sec)
            if lo is not None and not lo <= t0 <= hi:
                problems.append((line, f"{kind} at {p0.clock.text} ({t0:%Y-%m-%d}, as written) lies outside the "
                                 f"stated span ({(lo + slack):%Y-%m-%d %H:%M} .. {(hi - slack):%Y-%m-%d %H:%M})"))
        elif lo is not None:
            cands = [_at(base + _dt.timedelta(days=k), sec) for k in (0, 1, -1, 2)]
            inside = sorted(c for c in cands if lo <= c <= hi)
            if inside:
                t0 = inside[0]
            else:
                t0 = min(cands, key=lambda c: min(abs((c - lo).total_seconds()), abs((c - hi).total_seconds())))
                problems.append((line, f"{kind} at {p0.clock.text} lies outside the stated span "
                                 f"({(lo + slack):%Y-%m-%d %H:%M} .. {(hi - slack):%Y-%m-%d %H:%M}) "
                                 f"on every day; kept at {t0:%Y-%m-%d %H:%M}"))
        else:
            t0 = _at(base + _dt.timedelta(days=1 if sec < open_s else 0), sec)
        t1 = None
        if p1 is not None:
            t1 = _at(t0.date(), p1.clock.seconds)
            if t1 < t0:
                t1 += _dt.timedelta(days=1)
        out.append({"kind": kind, "start_gps": utc_to_gps(t0),
                    "stop_gps": utc_to_gps(t1) if t1 is not None else None, "line": int(line)})
        anchor = out[-1]["start_gps"]
    return unique_manoeuvres(out), problems


def unique_manoeuvres(manoeuvres) -> list[dict]:
    """Manoeuvres sorted by start, repeats (same kind within :data:`SAME_MANOEUVRE_S`) made one.

    Of a repeat the entry with a stated stop is kept (else the first). A manoeuvre without a time
    (``start_gps`` None, "??:??") is never a repeat: it goes right after the timed manoeuvre the
    text wrote before it (``after_gps``; first where None), so that the list keeps the log's order.

    Parameters
    ----------
    manoeuvres : iterable of dict
        kind, start_gps (None where untimed), stop_gps, line, after_gps (untimed ones).

    Returns
    -------
    list of dict
        Sorted by start (the untimed by their anchor).
    """
    ms = [dict(m) for m in manoeuvres]
    timed = [m for m in ms if m.get("start_gps") is not None]
    untimed = [m for m in ms if m.get("start_gps") is None]
    out = []
    for m in sorted(timed, key=lambda m: float(m["start_gps"])):
        same = next((o for o in out if o["kind"] == m["kind"]
                     and abs(float(o["start_gps"]) - float(m["start_gps"])) <= SAME_MANOEUVRE_S), None)
        if same is None:
            out.append(m)
        elif same.get("stop_gps") is None and m.get("stop_gps") is not None:
            same.update(m)
    # stable: a timed start equal to an anchor stays before the untimed entries it anchors
    keyed = [((float(m["start_gps"]), 0), m) for m in out]
    keyed += [((-np.inf if m.get("after_gps") is None else float(m["after_gps"]), 1), m) for m in untimed]
    return [m for _, m in sorted(keyed, key=lambda km: km[0])]


def _day_extent(para, until_day, header_next_day):
    """(first day, last day) the paragraph's words give it: its entry day, the next where said."""
    last = para.entry_date
    if until_day is not None and until_day > last:
        last = until_day
    text = para.text
    if tx.DAY_SHIFT.search(text) or header_next_day:
        last = max(last, para.entry_date + _dt.timedelta(days=1))
    for m in _LAST_DAY.finditer(text):
        for d0, _, d in tx.find_dates(text[m.end():m.end() + 40], para.entry_date.year)[:1]:
            if d0 == 0 and para.entry_date <= d <= para.entry_date + _dt.timedelta(days=3):
                last = max(last, d)
    return para.entry_date, last


def campaign_rows(para: Paragraph, sats, header: dict) -> tuple[list[dict], list, list]:
    """The campaign rows (one per satellite) of a CoM calibration paragraph; never none.

    Parameters
    ----------
    para : Paragraph
        The paragraph.
    sats : list of str
        The satellites it is about.
    header : dict
        What a header paragraph above it said: ``test``, ``short``, ``next_day`` (bool).

    Returns
    -------
    tuple
        (rows as dicts of :data:`CAMPAIGN_COLUMNS`, unread [(line, text, reason)],
        warnings [(line, text, reason)]).
    """
    text = para.text
    m = _UNTIL_PREFIX.match(para.first_text)
    until_day = _dt.date.fromisoformat(m.group(1)) if m else None
    got = read_paragraph_times(para)
    warnings = []
    start, stop, span_line, problem = _span_from_points(got.span, para.entry_date, until_day)
    if problem:
        warnings.append((span_line or para.first_line, text, problem))
    manoeuvres, outside = date_manoeuvres(got.manoeuvres, para.entry_date, start, stop)
    warnings += [(ln, text, why) for ln, why in outside]
    day0, day1 = _day_extent(para, until_day, header.get("next_day", False))
    # the line that names the calibration (not always the first: "At 01:57 LRI was powered on ...")
    naming = next((t for _, t in para.lines if tx.COM_CALIBRATION.search(t)), para.first_text)
    timed = start is not None or stop is not None or bool(_timed(manoeuvres))
    rows = [dict(satellite=s, entry_date=para.entry_date.isoformat(),
                 start_gps=utc_to_gps(start) if start is not None else np.nan,
                 stop_gps=utc_to_gps(stop) if stop is not None else np.nan,
                 manoeuvres=[dict(x) for x in manoeuvres], n_unknown_times=got.n_unknown,
                 test=bool(header.get("test") or _TEST.search(naming)),
                 short=bool(header.get("short") or _SHORT.search(text)),
                 continued=_CONTINUED.search(para.first_text) is not None,
                 times_from="text" if timed else "day",
                 day_start_gps=utc_to_gps(_at(day0, 0)),
                 day_stop_gps=utc_to_gps(_at(day1 + _dt.timedelta(days=1), 0)),
                 first_line=para.first_line, last_line=para.lines[-1][0], text=text) for s in sats]
    unread = list(got.unread)
    if not timed and not problem and not _CONTINUED.search(para.first_text):
        unread.append((para.first_line, text, "names a CoM calibration but no time could be read: "
                       f"the campaign covers {day0:%Y-%m-%d}" + (f" .. {day1:%Y-%m-%d}" if day1 != day0 else "")
                       + (f" ({got.n_unknown} times ??:??)" if got.n_unknown else "")))
    return rows, unread, warnings


def _acc_mode_rows(para, sats):
    rows, open_rows = [], {}
    for line_no, text in para.lines:
        m = _ACC_LRM_SPAN.search(text)
        if m and not _ACC_COMMANDED.search(text):
            t0 = utc_to_gps(_at(para.entry_date, tx.clock_seconds(*m.group("t0").split(":"))))
            t1 = utc_to_gps(_at(para.entry_date, tx.clock_seconds(*m.group("t1").split(":"))))
            rows += [dict(satellite=s, start_gps=t0, stop_gps=t1, line=line_no) for s in sats]
            continue
        for m in _ACC_COMMANDED.finditer(text):
            t = utc_to_gps(_at(para.entry_date, tx.clock_seconds(*m.group("t").split(":"))))
            for s in sats:
                if m.group("mode").upper() == "LRM":
                    open_rows[s] = dict(satellite=s, start_gps=t, stop_gps=np.nan, line=line_no)
                    rows.append(open_rows[s])
                elif s in open_rows:
                    open_rows.pop(s)["stop_gps"] = t
    return rows


def _is_header(para, paras, i):
    """A CoM paragraph stating no time over satellites' blocks ("CoM calibration on both spacecraft")."""
    if any(tx.find_clocks(t) for _, t, in para.lines):
        return False
    nxt = paras[i + 1] if i + 1 < len(paras) else None
    if nxt is None or not _is_block_of_header(nxt):
        return False
    own = tx.satellites_named(para.first_text)
    return tx.is_sub_block(nxt.first_text) or not own or re.search(r"\bboth\b", para.first_text, re.I) is not None


def _is_block_of_header(para):
    """A satellite's block under a CoM header: "GRACE-C: ...", or it names kinds, NOM-AH or CMCal."""
    text = para.text
    return tx.starts_with_satellite(para.first_text) and (
        tx.is_sub_block(para.first_text) or bool(tx.kinds_on(text)) or bool(tx.SPAN_CONTEXT.search(text)))


def read_sce(path) -> Sce:
    """Parse a TN-01a_SCE file into CoM calibration campaigns, trim moves and ACC modes.

    The rules are in the module docstring. Nothing that names a CoM calibration is dropped:
    what could not be read is in :attr:`Sce.unparsed`, what contradicts itself in
    :attr:`Sce.warnings`, and both are reported with one ``logging.warning`` each naming the
    file and the lines. The file is read as UTF-8, undecodable bytes replaced.

    Parameters
    ----------
    path : str or Path
        The SCE file (TN-01a_SCE.txt).

    Returns
    -------
    Sce
        Campaigns, trims, ACC modes, what was not read, and the dates the file covers.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        When an entry's date is not a calendar date (the file, the line, ``YYYY-MM-DD``).
    """
    path = Path(path)
    entries, orphans = _entries(path)
    campaigns, trims, modes, unparsed, warnings = [], [], [], [], []
    for line_no, text in orphans:
        if tx.COM_CALIBRATION.search(text) or tx.TRIM_SUBJECT.search(text):
            unparsed.append((line_no, text, "before the first dated entry"))
    for day, col, lines in entries:
        paras = entry_paragraphs(day, col, lines)
        header = None
        for i, para in enumerate(paras):
            text = para.text
            speaks_com = tx.COM_CALIBRATION.search(text) is not None
            if speaks_com and _is_header(para, paras, i):
                header = {"test": _TEST.search(text) is not None or
                          re.search(r"calibration\s+test\b", text, re.I) is not None,
                          "short": _SHORT.search(text) is not None,
                          "next_day": tx.DAY_SHIFT.search(text) is not None,
                          "sats": tx.satellites_named(text)}
                continue
            if header is not None and not _is_block_of_header(para):
                header = None
            in_block = header is not None
            sats = tx.satellites_named(para.first_text) or (tx.satellites_named(text) if speaks_com else [])
            modes += _acc_mode_rows(para, sats)
            if speaks_com or in_block:
                if not sats:
                    sats = (header or {}).get("sats") or ["C", "D"]
                    warnings.append((para.first_line, text, "names no satellite (GRACE-C, GRACE-D): "
                                     f"taken as {' and '.join('GRACE-' + s for s in sats)}"))
                rows, bad, warn = campaign_rows(para, sats, header or {})
                campaigns += rows
                unparsed += bad
                warnings += warn
            if tx.TRIM_SUBJECT.search(text):
                rows, bad = trim_rows(para, sats)
                trims += rows
                unparsed += bad
    if orphans:
        ignored = [n for n, text in orphans if not (tx.COM_CALIBRATION.search(text) or _ORPHAN_WORDS.search(text))]
        if ignored:
            log.warning("%s: %d lines before the first dated entry are not comments (lines %s); "
                        "ignored", path, len(ignored), ", ".join(map(str, ignored[:10])))
    for what, items in (("could not be read (the campaigns are made from what could)", unparsed),
                        ("contradict themselves", warnings)):
        if items:
            log.warning("%s: %d paragraphs about a CoM calibration or a trim %s (lines %s; first: %s)",
                        path, len(items), what, ", ".join(str(n) for n, _, _ in items), items[0][2])
    dates = [d for d, _, _ in entries]
    return Sce(campaigns=pd.DataFrame(campaigns, columns=CAMPAIGN_COLUMNS),
               trims=pd.DataFrame(trims, columns=TRIM_COLUMNS),
               acc_modes=pd.DataFrame(modes, columns=ACC_MODE_COLUMNS),
               unparsed=unparsed, warnings=warnings, first_date=min(dates) if dates else None,
               last_date=max(dates) if dates else None, source=str(path))


# ---------------------------------------------------------------------------------------------
# events

def _finite(x):
    return x is not None and np.isfinite(float(x))


def _day_bound(d):
    if d is None:
        return None
    if isinstance(d, str):
        return _dt.date.fromisoformat(d[:10])
    if isinstance(d, _dt.datetime):
        return d.date()
    return d


def campaign_extent(campaign) -> tuple[float, float] | None:
    """The time a campaign paragraph's text covers: its span, unioned with its manoeuvres.

    Without a stated span the extent is that of the manoeuvres: first start to last stop; a
    manoeuvre whose stop is not stated covers its logged minute ± :data:`LOG_ROUNDING_S` and
    :data:`MANOEUVRE_DURATION_S` after it (the search must not cut a burst that started 29 s
    after the minute the log gives). A paragraph that states
    only a stop ("continued ... until 03:30") is the instant of that stop (it extends the
    campaign before it). A paragraph whose text gives no time (``times_from = "day"``) has
    no extent of its own: see :func:`sce_events`.

    Parameters
    ----------
    campaign : mapping
        A row of :attr:`Sce.campaigns` (start_gps, stop_gps, manoeuvres).

    Returns
    -------
    tuple of float or None
        ``(start, stop)`` in GPS s past J2000; None when the text states no time.
    """
    lo, hi = [], []
    start, stop = campaign["start_gps"], campaign["stop_gps"]
    if _finite(start):
        lo.append(float(start))
        hi.append(float(start))
    if _finite(stop):
        hi.append(float(stop))
        if not _finite(start):
            lo.append(float(stop))
    for m in campaign["manoeuvres"]:
        if m.get("start_gps") is None:     # "??:??": no time to extend the campaign
            continue
        t0 = float(m["start_gps"])
        if _finite(m.get("stop_gps")):
            lo.append(t0)
            hi.append(float(m["stop_gps"]))
        else:
            lo.append(t0 - LOG_ROUNDING_S)
            hi.append(t0 + MANOEUVRE_DURATION_S + LOG_ROUNDING_S)
    if not lo or not hi:
        return None
    return min(lo), max(hi)


def _timed(manoeuvres):
    return [m for m in manoeuvres if m.get("start_gps") is not None]


def _only_stop(c):
    return _finite(c["stop_gps"]) and not _finite(c["start_gps"]) and not _timed(c["manoeuvres"])


def _only_start(c):
    return _finite(c["start_gps"]) and not _finite(c["stop_gps"]) and not _timed(c["manoeuvres"])


def sce_events(sce: Sce, satellites, start=None, stop=None, merge_gap_h=24.0) -> pd.DataFrame:
    """CoM calibration events from the SCE: every campaign paragraph in exactly one event.

    The campaigns of one satellite whose text gives times (their extents,
    :func:`campaign_extent`) form one event when they overlap or when the next starts less
    than ``merge_gap_h`` after the current one ends (a campaign over midnight written in two
    entries, a last manoeuvre logged the next day). An event made only of paragraphs that
    state a stop ("continued ... until 03:30") reaches :data:`LONGEST_CAMPAIGN_H` before it. A
    campaign whose text gives no time joins the event of its satellite that covers part of its
    day(s), else it is an event of its own over those days (``times_from = "day"``: the windows
    come from the data). ``event_id = f"{sat}_{YYYY-MM-DD}"`` of the UTC day of the start (of the
first entry's date where the start is not the log's); two
    events of one satellite starting on the same UTC day get ids suffixed ``_2``, ``_3`` ...
    (reported).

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
        (campaign paragraphs merged), brackets (list of ``[start, stop]``, GPS s, the extent of
        each merged paragraph that states a time, or the day(s) of one that does not),
        manoeuvres (list of dicts, sorted by start, repeats made one), n_unknown_times,
        sce_lines (list of int), test (every merged paragraph a test), times_from ("text":
        the bounds are the log's times; "day": at least one bound is a day's edge); sorted by
        start.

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
        s = sat_code(sat)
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
                ev = {"start": e0, "stop": e1, "campaigns": [], "brackets": [], "from": "text",
                      "named": utc_day(e0)}
                events.append(ev)
            ev["campaigns"].append(c)
            ev["brackets"].append([float(e0), float(e1)])
        reach = LONGEST_CAMPAIGN_H * 3600.0
        for ev in events:  # known only by a stated stop (start): the longest campaign before (after)
            for only, end in ((_only_stop, "stop"), (_only_start, "start")):
                if all(only(c) for c in ev["campaigns"]):
                    if end == "stop":
                        ev["start"] = ev["stop"] - reach
                    else:
                        ev["stop"] = ev["start"] + reach
                    ev["brackets"] = [[ev["start"], ev["stop"]]]
                    ev["from"] = "day"
                    ev["named"] = min(_dt.date.fromisoformat(c["entry_date"]) for c in ev["campaigns"])
                    log.warning("%s:%s: GRACE%s's CoM calibration is known only by its %s (%s); the "
                                "event covers the %g h %s it", sce.source, ev["campaigns"][0]["first_line"],
                                s, end, ev["campaigns"][0]["entry_date"], LONGEST_CAMPAIGN_H,
                                "before" if end == "stop" else "after")
        for _, c in untimed:
            a, b = float(c["day_start_gps"]), float(c["day_stop_gps"])
            host = next((ev for ev in events if ev["start"] < b and ev["stop"] > a), None)
            if host is not None:
                host["campaigns"].append(c)
                continue
            events.append({"start": a, "stop": b, "campaigns": [c], "brackets": [[a, b]], "from": "day",
                           "named": _dt.date.fromisoformat(c["entry_date"])})
        events.sort(key=lambda ev: ev["start"])
        seen = {}
        for ev in events:
            cs = ev["campaigns"]
            eid = f"{s}_{ev['named']:%Y-%m-%d}"
            seen[eid] = seen.get(eid, 0) + 1
            if seen[eid] > 1:
                log.warning("%s: two events of GRACE%s start on the same UTC day; id %s_%d",
                            sce.source, s, eid, seen[eid])
                eid = f"{eid}_{seen[eid]}"
            if not (lo <= ev["start"] < hi):
                continue
            man = unique_manoeuvres(m for c in cs for m in c["manoeuvres"])
            lines = sorted({n for c in cs for n in range(int(c["first_line"]), int(c["last_line"]) + 1)})
            rows.append((eid, s, float(ev["start"]), float(ev["stop"]), len(cs), ev["brackets"], man,
                         int(sum(int(c["n_unknown_times"]) for c in cs)), lines,
                         bool(all(bool(c["test"]) for c in cs)), ev["from"]))
    df = pd.DataFrame(rows, columns=EVENT_COLUMNS)
    return df.sort_values(["start", "satellite"], kind="stable").reset_index(drop=True)
