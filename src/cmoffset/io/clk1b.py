"""CLK1B reader and the receiver -> GPS time conversion of ACC1A.

CLK1B (real header, ``CLK1B_2023-06-01_C_04.txt``): one row every 10 s of receiver time,
``rcv_time GRACEFO_id clock_id eps_time eps_err eps_drift drift_err qualflg``, where
``eps_time`` is the receiver clock offset, "GPS Time = rcv_time + eps_time" (-0.0167 s on
2023-06-01), ``eps_drift`` its rate (s/s, -1.5e-8 that day) and ``qualflg`` bit 0/1 say a
linear extrapolation of ``eps_time`` is not valid after/before ``rcv_time``.

:func:`receiver_to_gps` interpolates ``eps_time`` linearly in ``rcv_time`` (the offset changes
by 1.5e-7 s per 10 s row: a linear interpolation is exact to far below the 0.1 s sampling of
ACC1A). Outside the CLK1B span it extrapolates with the end row's ``eps_drift`` for at most
:data:`MAX_EXTRAPOLATION_S` (1 day: 86 400 s x 1.5e-8 s/s = 1.3 ms of drift, still far below
the 10 Hz sampling); beyond that it refuses.
"""

from __future__ import annotations

import logging

import numpy as np
import xarray as xr

from cmoffset.errors import CmoffsetError
from cmoffset.io.header import _concat_files, _named_table, _qualflg_int, _sort_dedupe, _uniques, _window_mask

log = logging.getLogger("cmoffset.io")

#: columns the reader needs (found by name in the header's variables)
CLK1B_COLUMNS = ["rcv_time", "GRACEFO_id", "clock_id", "eps_time", "eps_err", "eps_drift",
                 "drift_err", "qualflg"]
#: the longest extrapolation of eps_time beyond the CLK1B span (s)
MAX_EXTRAPOLATION_S = 86400.0


class ClockCoverageError(CmoffsetError, ValueError):
    """Epochs lie further outside the CLK1B span than it may be extrapolated."""


def read_clk1b(path, start=None, stop=None) -> xr.Dataset:
    """Read one CLK1B file: the receiver clock offset against GPS time.

    Returns coordinate ``rcv_time`` (receiver time, s past J2000, sorted, unique) and
    ``eps_time`` [s] (GPS time = rcv_time + eps_time), ``eps_err`` [s], ``eps_drift`` [s/s],
    ``drift_err`` [s/s], ``clock_id``, ``qualflg`` (int bitmask). Duplicate epochs (the real
    file repeats its first row, once with qualflg bit 1) keep the first row, counted in
    ``n_duplicates_dropped``.

    Parameters
    ----------
    path : str or Path
        A plain file or ``"<archive.tgz>::<member>"``.
    start, stop : float, optional
        Receiver seconds past J2000: only ``start <= rcv_time <= stop`` is read.

    Returns
    -------
    xarray.Dataset
        As above; attrs ``product``, ``source``, ``satellite``, counts.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        The file breaks the format (truncated: ``num_records`` differs from the rows).
    FileNotFoundError
        No such file.
    """
    name, hdr, vattrs, cols, nrows, windowed = _named_table(
        path, start, stop, CLK1B_COLUMNS, int_cols=("clock_id",), str_cols=("GRACEFO_id", "qualflg"),
        product="CLK1B")
    t = np.asarray(cols["rcv_time"], float)
    m = _window_mask(t, start, stop) if windowed else np.ones(nrows, bool)
    sel = np.flatnonzero(m)
    t = t[sel]
    vals = {c: np.asarray(cols[c], float)[sel] for c in ("eps_time", "eps_err", "eps_drift", "drift_err")}
    qf = _qualflg_int(cols["qualflg"])[sel] if nrows else np.zeros(0, np.uint8)
    cid = np.asarray(cols["clock_id"]).astype(np.int64)[sel]
    idx, counts = _sort_dedupe(np.rint(t * 1e6).astype(np.int64), name, (vals["eps_time"],))

    def units(c, default):
        return str((vattrs.get(c) or {}).get("units", default))

    ds = xr.Dataset({c: ("rcv_time", v[idx], {"units": units(c, "s")}) for c, v in vals.items()},
                    coords={"rcv_time": ("rcv_time", t[idx], {"units": "s past 2000-01-01 12:00:00 "
                                                              "(receiver time)"})})
    ds["clock_id"] = ("rcv_time", cid[idx])
    ds["qualflg"] = ("rcv_time", qf[idx])
    sats = _uniques(cols["GRACEFO_id"]) if nrows else []
    ds.attrs.update({"product": "CLK1B", "source": name, "satellite": ",".join(sats),
                     "time_ref": "R", "n_rows_read": nrows, "n_unsorted_repaired": 0,
                     "n_duplicates_dropped": 0, "n_duplicates_conflicting": 0})
    ds.attrs.update(counts)
    return ds


_CLK_COUNTS = ("n_duplicates_dropped", "n_duplicates_conflicting", "n_unsorted_repaired", "n_rows_read")


def read_clk1b_files(paths, start=None, stop=None) -> xr.Dataset:
    """Several CLK1B files (consecutive days) as one Dataset, boundary duplicates dropped.

    Parameters
    ----------
    paths : iterable of str or Path
        Files as :func:`read_clk1b` takes them.
    start, stop : float, optional
        Receiver seconds past J2000.

    Returns
    -------
    xarray.Dataset
        As :func:`read_clk1b`.

    Raises
    ------
    ValueError
        No file given.
    cmoffset.errors.Level1FormatError
        As :func:`read_clk1b`.
    """
    return _concat_files(read_clk1b, list(paths), start, stop, np.inf, _CLK_COUNTS, dim="rcv_time")


def _eps(t_rcv, clk):
    """eps_time at receiver times ``t_rcv`` (linear in rcv_time; drift-extrapolated outside)."""
    t = np.asarray(t_rcv, dtype=np.float64)
    r = np.asarray(clk["rcv_time"].values, float)
    e = np.asarray(clk["eps_time"].values, float)
    d = np.asarray(clk["eps_drift"].values, float)
    src = clk.attrs.get("source", "CLK1B")
    if r.size == 0:
        raise ClockCoverageError(f"{src}: CLK1B holds no rows: no receiver -> GPS conversion")
    if t.size == 0:
        return np.zeros(0)
    before = r[0] - t.min()
    after = t.max() - r[-1]
    if before > MAX_EXTRAPOLATION_S or after > MAX_EXTRAPOLATION_S:
        raise ClockCoverageError(
            f"{src}: CLK1B spans receiver time {r[0]:.1f} .. {r[-1]:.1f} s, the epochs "
            f"{t.min():.1f} .. {t.max():.1f} s; eps_time is extrapolated at most "
            f"{MAX_EXTRAPOLATION_S:.0f} s (expected the CLK1B of the same days)")
    eps = np.interp(t, r, e)
    lo = t < r[0]
    hi = t > r[-1]
    if lo.any():
        eps[lo] = e[0] + d[0] * (t[lo] - r[0])
    if hi.any():
        eps[hi] = e[-1] + d[-1] * (t[hi] - r[-1])
    return eps


def receiver_to_gps(t_rcv, clk_ds) -> np.ndarray:
    """GPS time of receiver times: ``t_gps = t_rcv + eps_time(t_rcv)`` (CLK1B header).

    ``eps_time`` is interpolated linearly in ``rcv_time``; outside the CLK1B span it is
    extrapolated with the end row's ``eps_drift`` for at most :data:`MAX_EXTRAPOLATION_S`.

    Parameters
    ----------
    t_rcv : array_like
        Receiver seconds past J2000 (ACC1A ``rcvtime_intg + rcvtime_frac * 1e-6``).
    clk_ds : xarray.Dataset
        :func:`read_clk1b` / :func:`read_clk1b_files`.

    Returns
    -------
    numpy.ndarray
        GPS seconds past J2000.

    Raises
    ------
    ClockCoverageError
        An epoch further than :data:`MAX_EXTRAPOLATION_S` outside the CLK1B span, or no rows.
    """
    t = np.asarray(t_rcv, dtype=np.float64)
    return t + _eps(t, clk_ds)


def gps_to_receiver(t_gps, clk_ds) -> np.ndarray:
    """Receiver time of GPS times (the inverse of :func:`receiver_to_gps`, by two fixed-point
    steps: eps changes by < 1e-7 s over the 17 ms between the two scales, so the second step
    leaves an error below 1e-15 s).

    Parameters
    ----------
    t_gps : array_like
        GPS seconds past J2000.
    clk_ds : xarray.Dataset
        CLK1B.

    Returns
    -------
    numpy.ndarray
        Receiver seconds past J2000.

    Raises
    ------
    ClockCoverageError
        As :func:`receiver_to_gps`.
    """
    t = np.asarray(t_gps, dtype=np.float64)
    r = t - _eps(t, clk_ds)
    return t - _eps(r, clk_ds)
