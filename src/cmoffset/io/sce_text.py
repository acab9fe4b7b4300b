"""The words and times of the operators' log (TN-01a_SCE): the vocabulary the SCE reader reads by.

TN-01a_SCE is free text, written by hand every week; its wordings change from operator to
operator and year to year. The reader (:mod:`cmoffset.io.sce`) therefore does not match whole
sentences: it finds *tokens* -- clock times, dates, "the following day", manoeuvre kinds,
satellite designators -- and reads their roles from the few words around them. This module
holds those tokens and nothing else: pure functions of a string.

- **Clock times** (UTC): ``HH:MM``, ``HH:MM:SS[.s]``, ``HHMM UTC`` / ``HHMMZ``, the compact stop
  ``101430`` after a range dash (``10:11:30 - 101430``), and the unknown ``??:??``.
- **Dates**: ``YYYY-MM-DD``, ``YYYY/MM/DD``, ``YYYYMMDD``, ``MM-DD`` (directly before a clock),
  month names (``Sep 29``, ``29 September 2019``, ``01-Feb``, ``15-May-2020``).
- **Day shifts** after or before a clock: "the following day", "next day", "the day after",
  ``(+1)``, ``+1 day``; "the previous day", "the day before".
- **Roles**: a clock preceded by "to", "until", "end(ed)", "through", a range dash ... is a stop;
  by "from", "start(ed)", "began" ... a start.
- **Kinds**: pitch, roll, yaw in any case (plural forms too).
- **Satellites**: ``GRACE-C``, ``GRACE D``, ``GRACE-FO-C``, ``GF1`` / ``GF-2`` (the real log's "mass
  trim on GF1"), ``GRACE-C/D``, ``GRACE-C and D``, ``GRACE-C, GRACE-D``, "both spacecraft".
- **CoM calibration** in any spelling: CMCal, CM-Cal, CoM calibration, C.o.M. cal, COM-calibrations,
  Center/Centre-of-Mass calibration, calibration of the centre of mass.
"""

from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass

#: a CoM calibration named in any case or spelling (not "change in CoM of", not "CoM offset")
COM_CALIBRATION = re.compile(
    r"\bC\.?\s?M\.?[\s-]*cal(?:ib\w*)?\b"                                   # CMCal, CM-Cal, CM cal
    r"|\bC\.?\s?o\.?\s?M\.?[\s-]*cal(?:ib\w*)?\b"                            # CoM calibration, C.o.M. cal
    r"|\bcent(?:er|re)[\s-]*of[\s-]*mass[\s-]*cal(?:ib\w*)?\b"              # Center-of-Mass Calibrations
    r"|\bcalibrat\w*\s+of\s+(?:the\s+)?(?:CoM|C\.o\.M\.?|cent(?:er|re)[\s-]*of[\s-]*mass)\b",
    re.I)
#: a trim-mass subject: trim mass, mass trim(s), MTE-A/B, trim mechanism
TRIM_SUBJECT = re.compile(r"\btrim[\s-]*mass|\bmass[\s-]*trims?\b|\bMTE[\s-]?[AB]?\b.*\b(?:move|moved|steps?)\b"
                          r"|\btrim\s+mechanism", re.I)
#: a manoeuvre kind (SRF rotation axis: roll X, pitch Y, yaw Z)
KIND = re.compile(r"\b(?P<kind>pitch|roll|yaw)(?:e?s)?\b", re.I)
#: the word "manoeuvre" in its spellings
MANOEUVRE_WORD = re.compile(r"\bman(?:eu|oeu|u)v(?:er|re)s?\b|\bmnvrs?\b", re.I)
#: a span keyword that makes a line speak of the campaign's times
SPAN_CONTEXT = re.compile(r"NOM[\s-]*AH|\bcalibrat\w*|\bCMCal\b", re.I)

_MONTH_NAMES = ("jan", "feb", "mar", "apr", "may", "jun", "jul", "aug", "sep", "oct", "nov", "dec")
_MON = (r"(?:jan(?:uary)?|feb(?:ruary)?|mar(?:ch)?|apr(?:il)?|may|june?|july?|aug(?:ust)?|"
        r"sep(?:t(?:ember)?)?|oct(?:ober)?|nov(?:ember)?|dec(?:ember)?)\b\.?")
_CLOCK = re.compile(
    r"(?P<unknown>\?\?:\?\?(?::\?\?)?)"
    r"|(?<![\d:.])(?P<h>[01]?\d|2[0-4]):(?P<mi>[0-5]\d)(?::(?P<s>[0-5]\d)(?:\.\d+)?)?(?![\d:])"
    r"|(?<![\d.:])(?P<hc>[01]\d|2[0-3])(?P<mc>[0-5]\d)(?P<sc>[0-5]\d)?\s*(?:UTC|Z)\b", re.I)
_COMPACT_STOP = re.compile(r"\s*[-–—]\s*(?P<h>[01]\d|2[0-3])(?P<mi>[0-5]\d)(?P<s>[0-5]\d)(?![\d.:])")
_DATE = re.compile(
    r"(?<!\d)(?P<y>(?:19|20)\d\d)[-/](?P<m>\d{1,2})[-/](?P<d>\d{1,2})(?!\d)"
    r"|(?<!\d)(?P<cy>20\d\d)(?P<cm>[01]\d)(?P<cd>[0-3]\d)(?!\d)"
    rf"|\b(?P<mon>{_MON})\s+(?P<md>\d{{1,2}})(?:st|nd|rd|th)?\b(?:,?\s+(?P<my>(?:19|20)\d\d)\b)?"
    rf"|\b(?P<dm>\d{{1,2}})(?:st|nd|rd|th)?[\s-]+(?P<mon2>{_MON})(?:[,-]?\s*(?P<my2>(?:19|20)\d\d)\b)?",
    re.I)
_SHORT_DATE = re.compile(r"(?<![\d-])(?P<m>[01]\d)-(?P<d>[0-3]\d)\s+$")
#: what may stand between a date and the clock it dates ("2018-10-30 15:57", "on 2019-09-29 at 00:02")
_DATE_TO_CLOCK = re.compile(r"^[\s,]*(?:at\s+|@\s*)?$", re.I)
_CLOCK_TO_DATE = re.compile(r"^\s*(?:UTC\s*)?(?:on\s+|of\s+|\(\s*)?(?:the\s+)?$", re.I)
#: "the previous day", "the day before": a clock time of the day before the entry
PREVIOUS_DAY = re.compile(r"\b(?:on\s+)?(?:the\s+)?(?:previous|preceding|prior)\s+day\b|\bday\s+before\b"
                          r"|\byesterday\b|\(\s*-\s*1\s*(?:d|day)?\s*\)", re.I)
DAY_SHIFT = re.compile(r"\b(?:on\s+)?(?:the\s+)?(?:following|next)\s+day\b|\bday\s+after\b|\(\s*\+\s*1\s*(?:d|day)?\s*\)"
                       r"|\+\s*1\s*day\b|\bnext\s+morning\b|\btomorrow\b", re.I)
_START_WORDS = re.compile(r"\b(?:from|start(?:ed|ing|s)?|began|begin\w*|commenc\w*|since|initiat\w*)\b", re.I)
_STOP_ANY = re.compile(r"\b(?:to|until|till|til|thru|through|end(?:ed|ing|s)?|finish\w*|complet\w*|"
                       r"stop(?:ped|s)?|conclud\w*|lasted)\b", re.I)
_SAT = re.compile(
    r"\b(?:GRACE[\s-]?(?:FO[\s-]?)?|GF[\s-]?)(?P<a>[CD12])(?![A-Za-z0-9])"
    r"(?P<more>(?:\s*(?:/|,|&|\band\b)\s*(?:GRACE[\s-]?(?:FO[\s-]?)?)?-?[CD12](?![A-Za-z0-9]))*)", re.I)
_SAT_MORE = re.compile(r"([CD12])(?![A-Za-z0-9])", re.I)
_BOTH = re.compile(r"\bboth\s+(?:spacecraft|satellites|S/C|s/c|GRACE-FO)\b|\bGRACE-FO\s+C\s*(?:/|and|&)\s*D\b", re.I)
_SAT_LEAD = re.compile(r"^\W*(?:Until\s+\S+\s+)?(?:GRACE[\s-]?(?:FO[\s-]?)?|GF[\s-]?)[CD12](?![A-Za-z0-9])", re.I)
_SUB_BLOCK = re.compile(r"^\W*GRACE[\s-]?(?:FO[\s-]?)?[CD12](?:\s*(?:/|,|&|and)\s*(?:GRACE[\s-]?)?[CD12])*\s*:", re.I)


@dataclass(frozen=True)
class Clock:
    """One clock time on a line.

    Parameters
    ----------
    seconds : float or None
        Seconds of the (UTC) day; None for ``??:??``.
    start, end : int
        Its character span on the line.
    text : str
        As written.
    """

    seconds: float | None
    start: int
    end: int
    text: str


@dataclass(frozen=True)
class TimePoint:
    """A clock time with what the words around it say: its date, a day shift, its role.

    Parameters
    ----------
    clock : Clock
        The clock time.
    date : datetime.date or None
        A date written with it ("2018-10-30 15:57", "on 2019-09-29 at 00:02").
    day_shift : int
        1 where "the following day" (or the like) is said of it, -1 for "the previous day", else 0.
    role : str
        "start", "stop" or "" (no word says).
    dash_before : bool
        The clock follows a range dash directly ("01:05 - 15:40").
    """

    clock: Clock
    date: _dt.date | None
    day_shift: int
    role: str
    dash_before: bool


def clock_seconds(h, mi, s=None) -> float:
    """Seconds of day of a clock reading; ``24:00`` is the end of the day.

    Parameters
    ----------
    h, mi, s : str or int
        Hours, minutes and (optionally) seconds.

    Returns
    -------
    float
        Seconds since 00:00.

    Raises
    ------
    ValueError
        When the reading is not a time of day (minutes ≥ 60, past 24:00).
    """
    h, mi, s = int(h), int(mi), int(s or 0)
    if not (0 <= h <= 24 and 0 <= mi < 60 and 0 <= s < 60) or (h == 24 and (mi or s)):
        raise ValueError(f"clock time {h:02d}:{mi:02d}:{s:02d} is not a time of day")
    return float(h * 3600 + mi * 60 + s)


def find_clocks(line: str) -> list[Clock]:
    """Every clock time on a line, in order (``HH:MM[:SS]``, ``HHMM UTC``, ``??:??``, the compact stop).

    Parameters
    ----------
    line : str
        One line of the log.

    Returns
    -------
    list of Clock
        The clock times, by position.
    """
    out = []
    for m in _CLOCK.finditer(line):
        if m.group("unknown"):
            out.append(Clock(None, m.start(), m.end(), m.group(0)))
            continue
        h, mi, s = (m.group("h"), m.group("mi"), m.group("s")) if m.group("h") else \
            (m.group("hc"), m.group("mc"), m.group("sc"))
        try:
            out.append(Clock(clock_seconds(h, mi, s), m.start(), m.end(), m.group(0)))
        except ValueError:
            continue
        c = _COMPACT_STOP.match(line, m.end())
        if c:  # "10:11:30 - 101430": the stop written without colons
            out.append(Clock(clock_seconds(c.group("h"), c.group("mi"), c.group("s")),
                             c.start("h"), c.end(), c.group(0).strip(" -–—")))
    out.sort(key=lambda c: c.start)
    return out


def _date_of(m, year_hint: int) -> _dt.date | None:
    try:
        if m.group("y"):
            return _dt.date(int(m.group("y")), int(m.group("m")), int(m.group("d")))
        if m.group("cy"):
            return _dt.date(int(m.group("cy")), int(m.group("cm")), int(m.group("cd")))
        mon = m.group("mon") or m.group("mon2")
        day = m.group("md") or m.group("dm")
        year = m.group("my") or m.group("my2") or year_hint
        return _dt.date(int(year), _MONTH_NAMES.index(mon[:3].lower()) + 1, int(day))
    except ValueError:
        return None


def find_dates(line: str, year_hint: int) -> list[tuple[int, int, _dt.date]]:
    """Every calendar date on a line: ``(start, end, date)``, in order.

    Parameters
    ----------
    line : str
        One line of the log.
    year_hint : int
        The year of a date written without one ("Sep 29": the entry's year).

    Returns
    -------
    list of tuple
        ``(start, end, datetime.date)``; strings that look like dates but are not calendar
        dates are skipped.
    """
    out = []
    for m in _DATE.finditer(line):
        d = _date_of(m, year_hint)
        if d is not None:
            out.append((m.start(), m.end(), d))
    return out


def time_points(line: str, entry_date: _dt.date) -> list[TimePoint]:
    """The clock times of a line with their dates, day shifts and roles (start / stop / none).

    A date dates the clock it stands next to: right before it (``2018-10-30 15:57``,
    ``20190523 23:30``, ``on 2019-09-29 at 00:02``, ``05-28 17:44``) or right after it
    (``00:02 on 2019-09-29``). "The following day" (and the like) written between the previous
    clock and this one's successor shifts it by a day. The role comes from the last word before
    it since the previous clock: "to", "until", "end", a range dash ... make it a stop; "from",
    "start", "began" ... a start.

    Parameters
    ----------
    line : str
        One line of the log.
    entry_date : datetime.date
        The entry's date (the year of dates written without one).

    Returns
    -------
    list of TimePoint
        In order of the line.
    """
    clocks = find_clocks(line)
    dates = find_dates(line, entry_date.year)
    gaps = [line[(clocks[i - 1].end if i else 0):c.start] for i, c in enumerate(clocks)]
    gaps.append(line[clocks[-1].end:] if clocks else line)
    shifts = [0] * len(clocks)
    for i, gap in enumerate(gaps):
        for pattern, shift in ((DAY_SHIFT, 1), (PREVIOUS_DAY, -1)):
            m = pattern.search(gap)
            if m is None:
                continue
            if i > 0 and not gap[:m.start()].strip(" ,;("):
                shifts[i - 1] = shift  # "03:27 the following day": said of the clock before it
            elif i < len(clocks):
                shifts[i] = shift      # "and ended the following day at 03:27"
    points = []
    for i, c in enumerate(clocks):
        prev_end = clocks[i - 1].end if i else 0
        next_start = clocks[i + 1].start if i + 1 < len(clocks) else len(line)
        date = None
        for d0, d1, d in dates:
            if d0 >= prev_end and d1 <= c.start and _DATE_TO_CLOCK.match(line[d1:c.start]):
                date = d
            elif (date is None and d0 >= c.end and d1 <= next_start
                  and _CLOCK_TO_DATE.match(line[c.end:d0])):
                date = d
        if date is None:
            short = _SHORT_DATE.search(line[prev_end:c.start])
            if short:
                try:
                    date = _dt.date(entry_date.year, int(short.group("m")), int(short.group("d")))
                except ValueError:
                    date = None
        words = gaps[i]
        for d0, d1, _ in dates:  # a date is no role word: "to 2018-10-31 03:30" is a stop
            if d0 >= prev_end and d1 <= c.start:
                words = words.replace(line[d0:d1], " ")
        words = PREVIOUS_DAY.sub(" ", DAY_SHIFT.sub(" ", words))
        dash = i > 0 and re.search(r"[-–—~]\s*$", words) is not None
        last_stop = max([m.end() for m in _STOP_ANY.finditer(words)]
                        + ([len(words)] if dash else []), default=-1)
        last_start = max([m.end() for m in _START_WORDS.finditer(words)], default=-1)
        role = "stop" if last_stop > last_start else ("start" if last_start >= 0 else "")
        points.append(TimePoint(c, date, shifts[i], role, dash))
    return points


def kinds_on(line: str) -> list[tuple[int, int, str]]:
    """The manoeuvre kinds named on a line: ``(start, end, kind)``, kind pitch | roll | yaw.

    Parameters
    ----------
    line : str
        One line of the log.

    Returns
    -------
    list of tuple
        In order of the line.
    """
    return [(m.start(), m.end(), m.group("kind").lower()) for m in KIND.finditer(line)]


def satellites_named(text: str) -> list[str]:
    """The satellites a text names ("C", "D"): GRACE-C, GRACE-D, GRACE-C/D, GRACE-C and D, both spacecraft.

    GRACE-FO's satellites are also numbered: GRACE-FO 1 (the log's "GF1") is GRACE-C, 2 is GRACE-D.

    Parameters
    ----------
    text : str
        The text (usually a paragraph's first line).

    Returns
    -------
    list of str
        Sorted, without repeats; empty when none is named.
    """
    sats = set()
    for m in _SAT.finditer(text):
        for code in [m.group("a")] + _SAT_MORE.findall(m.group("more") or ""):
            sats.add({"1": "C", "2": "D"}.get(code.upper(), code.upper()))
    if _BOTH.search(text):
        sats |= {"C", "D"}
    return sorted(sats)


def starts_with_satellite(text: str) -> bool:
    """Whether a line opens with a satellite designator (a new paragraph of the log).

    Parameters
    ----------
    text : str
        A stripped line.

    Returns
    -------
    bool
        True for "GRACE-C ...", "GRACE-D: ...", "Until 2018-07-29 GRACE-C ...".
    """
    return _SAT_LEAD.match(text) is not None


def is_sub_block(text: str) -> bool:
    """Whether a line opens a satellite's block under a header ("GRACE-C: CMCal start ...").

    Parameters
    ----------
    text : str
        A stripped line.

    Returns
    -------
    bool
        True when a satellite designator is followed by a colon.
    """
    return _SUB_BLOCK.match(text) is not None


def at_clock(day: _dt.date, seconds: float) -> _dt.datetime:
    """The UTC instant of a clock time on a day.

    Parameters
    ----------
    day : datetime.date
        The UTC day.
    seconds : float
        Seconds since 00:00 (86400 is the end of the day).

    Returns
    -------
    datetime.datetime
        Naive, UTC.
    """
    return _dt.datetime(day.year, day.month, day.day) + _dt.timedelta(seconds=float(seconds))


def sat_code(satellite) -> str:
    """"C" or "D" from C, D, GRACEC, GRACED, GRACE-C (any case).

    Parameters
    ----------
    satellite : str
        A satellite name.

    Returns
    -------
    str
        "C" or "D".

    Raises
    ------
    ValueError
        For any other name.
    """
    s = str(satellite).upper().replace("-", "")
    s = s[-1] if s.startswith("GRACE") else s
    if s not in ("C", "D"):
        raise ValueError(f"satellite must be 'C' or 'D', got {satellite!r}")
    return s
