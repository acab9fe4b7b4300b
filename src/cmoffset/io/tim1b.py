"""TIM1B reader: the mapping of OBC time to receiver time.

Real header (``TIM1B_2023-06-01_C_04.txt``): ``obctime GRACEFO_id TS_suppid rcvtime_intg
rcvtime_frac first_icu_blknr final_icu_blknr qualflg``, one row per OBC time tag (every 8 s in
the real file), ``rcvtime_frac`` in nanoseconds (``738849620 999999881``), ``TS_suppid`` the
kind of OBC time tag (0 SCET ... 7 receiver time + pulse sync + IPU time packet), ICU block
numbers -1 when no ACC data, ``qualflg`` bit 3 "Receiver Time mapping not defined", bit 6
"Unable to compute Receiver Time mapping".

ACC1A rows are already time-tagged in receiver time (their ``qualflg`` bit 6 says when that
mapping was missing); TIM1B is read for checks and diagnostics, CLK1B gives GPS time.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from cmoffset.errors import Level1FormatError
from cmoffset.io.header import _concat_files, _named_table, _qualflg_int, _sort_dedupe, _uniques, _window_mask

TIM1B_COLUMNS = ["obctime", "GRACEFO_id", "TS_suppid", "rcvtime_intg", "rcvtime_frac",
                 "first_icu_blknr", "final_icu_blknr", "qualflg"]


def read_tim1b(path, start=None, stop=None) -> xr.Dataset:
    """Read one TIM1B file: ``obc_time`` (coordinate, s past J2000, OBC time) ->
    ``rcv_time`` (``rcvtime_intg + rcvtime_frac * 1e-9``, receiver time; a float64 resolves
    1.2e-7 s at 7.4e8 s, so the exact integers are kept too: ``rcvtime_intg``,
    ``rcvtime_frac_ns``), ``ts_suppid``, ``first_icu_blknr``, ``final_icu_blknr`` and
    ``qualflg`` (int bitmask).

    Parameters
    ----------
    path : str or Path
        A plain file or ``"<archive.tgz>::<member>"``.
    start, stop : float, optional
        OBC seconds past J2000: only ``start <= obc_time <= stop`` is read.

    Returns
    -------
    xarray.Dataset
        As above; attrs ``product``, ``source``, ``satellite``, counts.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        The file breaks the format (truncated; ``rcvtime_frac`` outside [0, 1e9)).
    FileNotFoundError
        No such file.
    """
    ints = ("obctime", "TS_suppid", "rcvtime_intg", "rcvtime_frac", "first_icu_blknr", "final_icu_blknr")
    name, hdr, vattrs, cols, nrows, windowed = _named_table(
        path, start, stop, TIM1B_COLUMNS, int_cols=ints, str_cols=("GRACEFO_id", "qualflg"),
        product="TIM1B")
    obc = np.asarray(cols["obctime"]).astype(np.int64)
    m = _window_mask(obc.astype(float), start, stop) if windowed else np.ones(nrows, bool)
    sel = np.flatnonzero(m)
    intg = np.asarray(cols["rcvtime_intg"]).astype(np.int64)[sel]
    frac = np.asarray(cols["rcvtime_frac"]).astype(np.int64)[sel]
    bad = np.flatnonzero((frac < 0) | (frac >= 1_000_000_000))
    if bad.size:
        raise Level1FormatError(name, None, f"{bad.size} rows with rcvtime_frac outside [0, 1e9) "
                                f"(first: {int(frac[bad[0]])})", "nanoseconds 0 .. 999999999")
    obc = obc[sel]
    idx, counts = _sort_dedupe(obc * 1_000_000, name)
    ds = xr.Dataset(
        {"rcv_time": ("obc_time", intg[idx] + frac[idx] * 1e-9,
                      {"units": "s past 2000-01-01 12:00:00 (receiver time)"}),
         "rcvtime_intg": ("obc_time", intg[idx], {"units": "s"}),
         "rcvtime_frac_ns": ("obc_time", frac[idx], {"units": "ns"}),
         "ts_suppid": ("obc_time", np.asarray(cols["TS_suppid"]).astype(np.int64)[sel][idx]),
         "first_icu_blknr": ("obc_time", np.asarray(cols["first_icu_blknr"]).astype(np.int64)[sel][idx]),
         "final_icu_blknr": ("obc_time", np.asarray(cols["final_icu_blknr"]).astype(np.int64)[sel][idx]),
         "qualflg": ("obc_time", (_qualflg_int(cols["qualflg"]) if nrows else np.zeros(0, np.uint8))[sel][idx])},
        coords={"obc_time": ("obc_time", obc[idx].astype(np.float64),
                             {"units": "s past 2000-01-01 12:00:00 (OBC time)"})})
    ds.attrs.update({"product": "TIM1B", "source": name,
                     "satellite": ",".join(_uniques(cols["GRACEFO_id"])) if nrows else "",
                     "n_rows_read": nrows, "n_unsorted_repaired": 0, "n_duplicates_dropped": 0,
                     "n_duplicates_conflicting": 0})
    ds.attrs.update(counts)
    return ds


def read_tim1b_files(paths, start=None, stop=None) -> xr.Dataset:
    """Several TIM1B files as one Dataset (boundary duplicates dropped).

    Parameters
    ----------
    paths : iterable of str or Path
        Files as :func:`read_tim1b` takes them.
    start, stop : float, optional
        OBC seconds past J2000.

    Returns
    -------
    xarray.Dataset
        As :func:`read_tim1b`.

    Raises
    ------
    ValueError
        No file given.
    cmoffset.errors.Level1FormatError
        As :func:`read_tim1b`.
    """
    return _concat_files(read_tim1b, list(paths), start, stop, np.inf,
                         ("n_duplicates_dropped", "n_duplicates_conflicting", "n_unsorted_repaired",
                          "n_rows_read"), dim="obc_time")
