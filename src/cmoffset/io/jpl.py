"""JPL's CoM values as a table the user gives (config ``jpl_file``), and their pairing with events.

The paper compares its offsets with "JPL's values". GRACE-FO's archive holds none: the SOE's
only ``VCM`` record is the all-zero default (``0.0 GRACEC VCM 3 0.00000 0.00000 0.00000 Initial
default by hywen``), and the values the paper uses come from the literature it cites. So they
enter as a CSV the user supplies, one row per published value::

    satellite,date,x_um,y_um,z_um,frame[,sigma_x_um,sigma_y_um,sigma_z_um]
    C,2018-06-08,96.1,-98.7,44.2,SRF

``satellite`` C or D; ``date`` the UTC date (or ISO date-time) from which the value is valid;
``x_um, y_um, z_um`` the CoM position relative to the ACC proof mass in the science reference
frame (SRF), µm — the quantity this project estimates; ``frame`` must be ``SRF``; the optional
``sigma_*_um`` are the published 1σ. Lines starting with ``#`` are comments.

Without a table the ``jpl`` rows of cm_offsets.csv say ``unavailable: ...`` and why; no value
is ever invented. The simulated mission writes its own table (``jpl_reference.csv``, the truth
plus noise, marked simulated) so that the comparison is exercised offline.
"""

from __future__ import annotations

import datetime as _dt
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from cmoffset.errors import CmoffsetError
from cmoffset.timeutil import utc_day, utc_to_gps

log = logging.getLogger(__name__)

JPL_COLUMNS = ["satellite", "date", "x_um", "y_um", "z_um", "frame"]
JPL_SIGMA_COLUMNS = ["sigma_x_um", "sigma_y_um", "sigma_z_um"]
JPL_MAX_AGE_D = 7.0  # default of events.jpl_max_age_d (see pair_jpl)
#: the reason of every jpl row when no table is given
NO_TABLE_REASON = ("unavailable: no jpl_file given (GRACE-FO's archive publishes no JPL CoM values: the SOE's "
                   "only VCM record is the all-zero default)")


class JplTableError(CmoffsetError):
    """A jpl_file that breaks its format: names the file, the line and what was expected."""


@dataclass
class JplPairing:
    """The JPL value paired with one calibration event, or why there is none (:func:`pair_jpl`).

    Parameters
    ----------
    paired : bool
        Whether the value is the event's.
    time : float or None
        The value's validity start (GPS s); None when ``paired`` is false.
    d_srf_m : ndarray, shape (3,), or None
        JPL's CoM position (m, SRF); None when ``paired`` is false.
    age_d : float or None
        The validity start's delay after the event's stop (days), when a value was found.
    reason : str
        Why the value was (not) taken, for the record.
    sigma_srf_m : ndarray, shape (3,), or None, optional
        The published 1σ (m, SRF) where the table gives it.
    status : str, optional
        ``ok``, ``unpaired`` (a value exists but the rules refuse it) or ``unavailable`` (no
        table, or no value for the satellite); default derived from ``paired``.
    """

    paired: bool
    time: float | None
    d_srf_m: np.ndarray | None
    age_d: float | None
    reason: str
    sigma_srf_m: np.ndarray | None = None
    status: str = ""

    def __post_init__(self):
        if not self.status:
            self.status = "ok" if self.paired else "unpaired"


def read_jpl_table(path) -> pd.DataFrame:
    """Read a jpl_file (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    pandas.DataFrame
        Columns satellite, date (ISO text as written), gps (validity start, GPS s), x_um, y_um,
        z_um, sigma_x_um, sigma_y_um, sigma_z_um (NaN where not given), frame, line (1-based line
        of the file), sorted by satellite and gps.

    Raises
    ------
    JplTableError
        A missing column, a frame other than SRF, a satellite other than C/D, a date or a number
        that does not parse: the message names the file and the line.
    FileNotFoundError
        No such file.
    """
    path = Path(path)
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    numbered = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not numbered:
        raise JplTableError(f"{path}: empty (expected a header line {','.join(JPL_COLUMNS)} and one row per value)")
    head_no, head = numbered[0]
    names = [c.strip() for c in head.split(",")]
    missing = [c for c in JPL_COLUMNS if c not in names]
    if missing:
        raise JplTableError(f"{path}:{head_no}: header lacks {missing} (expected the columns "
                            f"{','.join(JPL_COLUMNS)}[,{','.join(JPL_SIGMA_COLUMNS)}])")
    rows = []
    for no, ln in numbered[1:]:
        vals = [v.strip() for v in ln.split(",")]
        if len(vals) != len(names):
            raise JplTableError(f"{path}:{no}: {len(vals)} fields (expected {len(names)}: {','.join(names)})")
        r = dict(zip(names, vals))
        sat = r["satellite"].upper().removeprefix("GRACE-").removeprefix("GRACE")
        if sat not in ("C", "D"):
            raise JplTableError(f"{path}:{no}: satellite {r['satellite']!r} (expected C or D)")
        if r["frame"].upper() != "SRF":
            raise JplTableError(f"{path}:{no}: frame {r['frame']!r} (expected SRF: give the values in the "
                                "science reference frame)")
        try:
            gps = utc_to_gps(r["date"])
        except (ValueError, TypeError) as exc:
            raise JplTableError(f"{path}:{no}: date {r['date']!r} is not an ISO date (expected YYYY-MM-DD, "
                                f"the UTC date the value is valid from)") from exc
        out = {"satellite": sat, "date": r["date"], "gps": float(gps), "frame": "SRF", "line": no}
        for c in ["x_um", "y_um", "z_um"] + JPL_SIGMA_COLUMNS:
            text = r.get(c, "")
            if c in JPL_SIGMA_COLUMNS and text == "":
                out[c] = np.nan
                continue
            try:
                out[c] = float(text)
            except ValueError:
                raise JplTableError(f"{path}:{no}: {c} = {text!r} is not a number (expected µm)") from None
            if not np.isfinite(out[c]) or (c in JPL_SIGMA_COLUMNS and out[c] < 0):
                raise JplTableError(f"{path}:{no}: {c} = {text!r} (expected a finite"
                                    f"{' non-negative' if c in JPL_SIGMA_COLUMNS else ''} number of µm)")
        rows.append(out)
    cols = ["satellite", "date", "gps", "x_um", "y_um", "z_um"] + JPL_SIGMA_COLUMNS + ["frame", "line"]
    df = pd.DataFrame(rows, columns=cols)
    return df.sort_values(["satellite", "gps"], kind="stable").reset_index(drop=True)


def write_jpl_table(path, rows, comment_lines=()) -> Path:
    """Write a jpl_file atomically (the simulated mission's reference values, tests).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    rows : pandas.DataFrame or iterable of dict
        Columns satellite, date, x_um, y_um, z_um, frame and optionally the sigma columns.
    comment_lines : iterable of str, optional
        Written first, each behind ``# ``.

    Returns
    -------
    Path
        ``path``.
    """
    from cmoffset.atomic import write_csv_atomic

    df = pd.DataFrame(rows)
    cols = JPL_COLUMNS + [c for c in JPL_SIGMA_COLUMNS if c in df.columns]
    head = "".join(f"# {c}\n" for c in comment_lines)
    return write_csv_atomic(path, df[cols], head=head, float_format="%.3f")


def _sat(satellite) -> str:
    from cmoffset.io.sce_text import sat_code

    return sat_code(satellite)


def pair_jpl(table: pd.DataFrame | None, satellite, event_stop_gps: float, max_age_d: float = JPL_MAX_AGE_D,
             trim_times_gps=(), next_start_gps: float | None = None,
             event_start_gps: float | None = None) -> JplPairing:
    """Pair JPL's published CoM value with a CoM calibration event (paper section 3.3: the "JPL" reference).

    JPL derives a CoM value from each calibration and makes it valid from shortly after the
    event. The first value of the satellite whose validity starts at or after the event's UTC
    day (``event_start_gps``, else the stop) is the event's only when

    - its validity starts at most ``max_age_d`` days after the event's stop (a later one
      cannot be told from a routine update unrelated to the calibration);
    - no CoM trim lies between the stop and the validity start: a trim moves the CoM, so a
      value valid after it describes the trimmed spacecraft. A trim known only by its UTC day
      counts as between when its day [t, t + 1 d) overlaps (stop, validity start];
    - it starts before the satellite's next calibration (``next_start_gps``), if given.

    Otherwise there is no pairing; ``reason`` says which rule refused it (status
    ``unpaired``), or that there is no table or no value at all (status ``unavailable``).

    Parameters
    ----------
    table : pandas.DataFrame or None
        :func:`read_jpl_table`; None: no jpl_file was given.
    satellite : str
        "C" or "D".
    event_stop_gps : float
        Stop of the event (GPS s).
    max_age_d : float, optional
        Largest delay of the validity start after the stop (days; ``events.jpl_max_age_d``).
    trim_times_gps : array_like, optional
        The trims' times (GPS s; a trim's UTC day as its 00:00).
    next_start_gps : float, optional
        Start of the satellite's next calibration event (GPS s).
    event_start_gps : float, optional
        Start of the event (GPS s): values valid from its UTC day on are candidates (a table
        that gives dates only may date the event's value on the event's own day).

    Returns
    -------
    JplPairing
        The pairing, or why there is none.

    Raises
    ------
    ValueError
        When ``satellite`` is not C or D.
    """
    s = _sat(satellite)
    if table is None:
        return JplPairing(False, None, None, None, NO_TABLE_REASON, status="unavailable")
    stop = float(event_stop_gps)
    rows = table[table["satellite"] == s]
    if rows.empty:
        return JplPairing(False, None, None, None, f"unavailable: the jpl_file holds no value for GRACE-FO {s}",
                          status="unavailable")
    lo = stop if event_start_gps is None else utc_to_gps(utc_day(float(event_start_gps)))
    later = rows[rows["gps"] >= lo]
    if later.empty:
        return JplPairing(False, None, None, None, "no jpl_file value valid from the event on")
    r = later.iloc[0]
    t = float(r["gps"])
    age_d = (t - stop) / 86400.0
    if age_d > float(max_age_d):
        return JplPairing(False, None, None, age_d,
                          f"the first jpl_file value after the event is valid from {age_d:.1f} d after it "
                          f"(> events.jpl_max_age_d = {float(max_age_d):g} d)")
    if next_start_gps is not None and t >= float(next_start_gps):
        return JplPairing(False, None, None, age_d,
                          "the first jpl_file value after the event is valid only from the next calibration on")
    for tt in sorted(float(x) for x in np.atleast_1d(np.asarray(trim_times_gps, dtype=float))):
        if tt <= t and tt + 86400.0 > stop:
            return JplPairing(False, None, None, age_d,
                              f"a CoM trim ({utc_day(tt):%Y-%m-%d}) lies between the event and the jpl_file value "
                              f"({age_d:.1f} d later)")
    d = np.array([r["x_um"], r["y_um"], r["z_um"]], float) * 1e-6
    sig = np.array([r[c] for c in JPL_SIGMA_COLUMNS], float) * 1e-6
    return JplPairing(True, t, d, age_d, f"jpl_file line {int(r['line'])}, valid from {r['date']} "
                      f"({age_d:+.2f} d after the event's stop)",
                      sigma_srf_m=None if np.isnan(sig).all() else sig)


def validity_date(t_gps: float) -> _dt.date:
    """The UTC date a value valid from GPS time ``t_gps`` is listed under.

    Parameters
    ----------
    t_gps : float
        GPS s past J2000.

    Returns
    -------
    datetime.date
    """
    return utc_day(float(t_gps))
