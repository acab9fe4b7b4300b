"""Time scales. Internally every time is GPS seconds past 2000-01-01 12:00:00 (GPS), as
in the GRACE-FO Level-1 products; UTC is used for display and for file names (days).

GPS - UTC (leap seconds) is tabulated; GPS time 0 (J2000 noon, GPS) is 11:59:47 UTC.
"""

from __future__ import annotations

import datetime as _dt

import numpy as np

J2000_GPS = _dt.datetime(2000, 1, 1, 12, 0, 0)  # naive, on the GPS time scale

# (UTC date from which it applies, GPS-UTC in seconds); GPS-UTC was 13 s at J2000.
_LEAPS = [
    (_dt.datetime(2000, 1, 1), 13),
    (_dt.datetime(2006, 1, 1), 14),
    (_dt.datetime(2009, 1, 1), 15),
    (_dt.datetime(2012, 7, 1), 16),
    (_dt.datetime(2015, 7, 1), 17),
    (_dt.datetime(2017, 1, 1), 18),
]


def gps_minus_utc(utc: _dt.datetime) -> int:
    """Leap-second offset GPS - UTC (s) in force at a UTC instant.

    Parameters
    ----------
    utc : datetime.datetime
        A naive UTC instant (from 2000 on; earlier instants get the 2000 value, 13 s).

    Returns
    -------
    int
        GPS - UTC (s): 13 at J2000, 18 since 2017-01-01.
    """
    off = _LEAPS[0][1]
    for since, value in _LEAPS:
        if utc >= since:
            off = value
    return off


def utc_to_gps(utc) -> float:
    """UTC -> GPS seconds past J2000 (2000-01-01 12:00:00 GPS).

    Parameters
    ----------
    utc : datetime.datetime, datetime.date or str
        A UTC instant: a datetime (naive = UTC; an aware one is converted to UTC), a date
        (its 00:00 UTC) or an ISO 8601 string (a trailing ``Z`` allowed).

    Returns
    -------
    float
        GPS seconds past J2000.
    """
    if isinstance(utc, str):
        utc = _dt.datetime.fromisoformat(utc.replace("Z", ""))
    elif isinstance(utc, _dt.date) and not isinstance(utc, _dt.datetime):
        utc = _dt.datetime(utc.year, utc.month, utc.day)
    if utc.tzinfo is not None:
        utc = utc.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    gps = utc + _dt.timedelta(seconds=gps_minus_utc(utc))
    return (gps - J2000_GPS).total_seconds()


def gps_to_utc(t_gps: float) -> _dt.datetime:
    """GPS seconds past J2000 -> naive UTC datetime.

    Parameters
    ----------
    t_gps : float
        GPS seconds past J2000.

    Returns
    -------
    datetime.datetime
        The UTC instant (naive), leap seconds removed.
    """
    gps = J2000_GPS + _dt.timedelta(seconds=float(t_gps))
    guess = gps - _dt.timedelta(seconds=18)
    return gps - _dt.timedelta(seconds=gps_minus_utc(guess))


def gps_to_iso(t_gps: float, timespec: str = "seconds") -> str:
    """GPS seconds -> ISO 8601 string on the GPS time scale (the results contract, docs/outputs.md).

    No leap seconds are removed: the string is 18 s ahead of UTC since 2017.

    Parameters
    ----------
    t_gps : float
        GPS seconds past J2000.
    timespec : str, optional
        Precision of ``datetime.isoformat`` (default "seconds": truncated to the second).

    Returns
    -------
    str
        E.g. ``2018-07-18T10:00:00`` (GPS scale, no zone).
    """
    return (J2000_GPS + _dt.timedelta(seconds=float(t_gps))).isoformat(timespec=timespec)


def iso_to_gps(iso: str) -> float:
    """ISO 8601 string on the GPS time scale -> GPS seconds past J2000.

    Parameters
    ----------
    iso : str
        A naive ISO 8601 time on the GPS scale (a trailing ``Z`` is ignored), as
        :func:`gps_to_iso` writes it.

    Returns
    -------
    float
        GPS seconds past J2000.
    """
    return (_dt.datetime.fromisoformat(iso.replace("Z", "")) - J2000_GPS).total_seconds()


def utc_day(t_gps: float) -> _dt.date:
    """The UTC calendar day holding a GPS instant (daily Level-1 files are per UTC day).

    Parameters
    ----------
    t_gps : float
        GPS seconds past J2000.

    Returns
    -------
    datetime.date
        The UTC day.
    """
    return gps_to_utc(t_gps).date()


def days_spanned(start_gps: float, stop_gps: float) -> list[_dt.date]:
    """Every UTC day that [start, stop] touches, in order.

    Parameters
    ----------
    start_gps, stop_gps : float
        The interval (GPS seconds past J2000).

    Returns
    -------
    list of datetime.date
        The UTC days from that of ``start_gps`` to that of ``stop_gps``, both included.
    """
    d0, d1 = utc_day(start_gps), utc_day(stop_gps)
    return [d0 + _dt.timedelta(days=i) for i in range((d1 - d0).days + 1)]


def gps_to_datetime64(t_gps) -> np.ndarray:
    """GPS seconds -> numpy datetime64[ns] on the GPS scale (for plotting axes).

    Parameters
    ----------
    t_gps : float or array_like
        GPS seconds past J2000.

    Returns
    -------
    ndarray of datetime64[ns]
        The instants on the GPS scale (no leap seconds removed), same shape as ``t_gps``.
    """
    t = np.asarray(t_gps, dtype=float)
    return np.datetime64("2000-01-01T12:00:00", "ns") + (t * 1e9).astype("timedelta64[ns]")


#: the time scale of the time columns of each result table (docs/outputs.md): the ISO epochs,
#: starts and stops are on the GPS scale (no leap seconds: 18 s ahead of UTC since 2017); trim
#: dates (paper Table 2) are UTC calendar days. The written file says so in a last column.
TIME_SCALES = {"cm_offsets.csv": "GPS", "cm_timeseries.csv": "GPS", "events.csv": "GPS", "index.csv": "GPS",
               "trims.csv": "UTC", "table2.csv": "UTC", "trim_advice.csv": "UTC"}


def with_time_scale(df, name: str):
    """The table ``name`` as it is written: a last column ``time_scale``.

    The column ("GPS" or "UTC", :data:`TIME_SCALES`) names the scale of the table's time
    columns in every row, so the file says it without a comment line that would break plain
    CSV readers. Tables without time columns are returned unchanged.

    Parameters
    ----------
    df : pandas.DataFrame
        The table.
    name : str
        The file name (e.g. ``cm_offsets.csv``).

    Returns
    -------
    pandas.DataFrame
        A copy with the column ``time_scale``, or ``df`` itself when ``name`` is not in
        :data:`TIME_SCALES`.
    """
    scale = TIME_SCALES.get(str(name))
    if scale is None:
        return df
    return df.assign(time_scale=scale)
