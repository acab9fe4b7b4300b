"""THR1B reader: every thruster activation (GPS time), and the list of firings.

Real layout (``THR1B_2023-06-01_C_04.txt``, 47 columns): ``time_intg time_frac time_ref
GRACEFO_id``, then ``thrust_count_att_ctrl_1_1 .. _2_6`` (cumulative number of commanded work
cycles of each of the 12 attitude thrusters, branch 1 and 2, wrapping at 2**32),
``thrust_count_undef_1/2``, ``on_time_att_ctrl_1_1 .. _2_6`` and ``on_time_orb_ctrl_1/2`` (the
on-time of each thruster "for this time tag", ms), ``accum_dur_att_ctrl`` and
``accum_dur_orb_ctrl`` (accumulated firing durations, ms), undefined accumulators, ``qualflg``
(bit 0 on-time not calculated, bit 1 multiple unaccounted thrusts before this record, bit 2/3
branch 1/2 active, bit 6 no OBC-to-receiver mapping, bit 7 no clock correction). Time is GPS:
``time_intg + time_frac * 1e-6`` (microseconds).

One row per activation: its time tag is the start of the firing, and each thruster with a
non-zero on-time fired for that long from it (the first real row: ``att_ctrl_1_1`` and
``att_ctrl_2_1`` 50 ms each, their counters and ``accum_dur_att_ctrl`` advancing by one and
by 100 ms). :func:`thruster_activations` lists those firings.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd
import xarray as xr

from cmoffset.errors import Level1FormatError
from cmoffset.io.header import (
    _concat_files,
    _header_variables,
    _named_table,
    _qualflg_int,
    _sort_dedupe,
    _uniques,
    _window_mask,
)

log = logging.getLogger("cmoffset.io")

#: the 12 attitude and 2 orbit thrusters, as the header names them after ``on_time_``
THRUSTERS = [f"att_ctrl_{b}_{k}" for b in (1, 2) for k in range(1, 7)] + ["orb_ctrl_1", "orb_ctrl_2"]
#: qualflg bit 0: the on-time of the record was not calculated
THR1B_ON_TIME_NOT_CALCULATED_BIT = 0


def read_thr1b(path, start=None, stop=None) -> xr.Dataset:
    """Read one THR1B file.

    Returns coordinate ``time`` (GPS s past J2000: the start of the activation) and
    ``thruster`` (labels from the header's ``on_time_<label>`` names, :data:`THRUSTERS` in the
    real header); ``on_time_ms(time, thruster)`` [ms]; ``thrust_count(time, thruster)`` (the
    cumulative work-cycle counter ``thrust_count_<label>``; NaN for a thruster the header
    gives no counter, the orbit thrusters); ``accum_dur_att_ctrl_ms``,
    ``accum_dur_orb_ctrl_ms`` (time) where the header has them; ``qualflg(time)`` (int
    bitmask). attrs ``n_on_time_not_calculated``: rows with qualflg bit 0.

    Parameters
    ----------
    path : str or Path
        A plain file or ``"<archive.tgz>::<member>"``.
    start, stop : float, optional
        GPS seconds past J2000: only ``start <= time <= stop`` is read.

    Returns
    -------
    xarray.Dataset
        As above.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        The file breaks the format (truncated, no ``on_time_*`` columns, ``time_frac``
        outside [0, 1e6), a ``time_ref`` other than G).
    FileNotFoundError
        No such file.
    """
    from cmoffset.io.header import _open_source, _read_header

    f, name = _open_source(path)
    with f:
        hdr, _, _ = _read_header(f, name, "THR1B")
    names, _ = _header_variables(hdr)
    labels = [n[len("on_time_"):] for n in names if n.startswith("on_time_")]
    if not labels:
        raise Level1FormatError(name, 1, "header variables lack on_time_* columns",
                                "on_time_att_ctrl_1_1 .. on_time_orb_ctrl_2 (THR1B)")
    counters = {lb: f"thrust_count_{lb}" for lb in labels if f"thrust_count_{lb}" in names}
    required = ["time_intg", "time_frac", "time_ref", "GRACEFO_id", "qualflg"] + [
        f"on_time_{lb}" for lb in labels]
    name, hdr, vattrs, cols, nrows, windowed = _named_table(
        path, start, stop, required, int_cols=("time_intg", "time_frac"),
        str_cols=("time_ref", "GRACEFO_id", "qualflg"), product="THR1B")
    intg = np.asarray(cols["time_intg"]).astype(np.int64)
    frac = np.asarray(cols["time_frac"]).astype(np.int64)
    bad = np.flatnonzero((frac < 0) | (frac >= 1_000_000))
    if bad.size:
        raise Level1FormatError(name, None, f"{bad.size} rows with time_frac outside [0, 1e6)",
                                "microseconds 0 .. 999999")
    refs = _uniques(cols["time_ref"]) if nrows else []
    if any(r != "G" for r in refs):
        raise Level1FormatError(name, None, f"time_ref {refs}", "G (GPS time) on every row")
    t = intg.astype(np.float64) + frac * 1e-6
    m = _window_mask(t, start, stop) if windowed else np.ones(nrows, bool)
    sel = np.flatnonzero(m)
    t = t[sel]
    on = (np.column_stack([np.asarray(cols[f"on_time_{lb}"], float)[sel] for lb in labels])
          if nrows else np.zeros((0, len(labels))))
    cnt = np.full(on.shape, np.nan)
    for j, lb in enumerate(labels):
        if lb in counters and nrows:
            cnt[:, j] = np.asarray(cols[counters[lb]], float)[sel]
    qf = (_qualflg_int(cols["qualflg"])[sel] if nrows else np.zeros(0, np.uint8))
    idx, counts = _sort_dedupe(np.rint(t * 1e6).astype(np.int64), name, (on,))
    ds = xr.Dataset(
        {"on_time_ms": (("time", "thruster"), on[idx], {"units": "ms",
                                                        "long_name": "on-time of the activation"}),
         "thrust_count": (("time", "thruster"), cnt[idx],
                          {"long_name": "cumulative commanded work cycles (wraps at 2**32)"}),
         "qualflg": ("time", qf[idx])},
        coords={"time": ("time", t[idx], {"units": "s past 2000-01-01 12:00:00 (GPS)",
                                          "long_name": "start of the activation"}),
                "thruster": ("thruster", labels)})
    for acc in ("accum_dur_att_ctrl", "accum_dur_orb_ctrl"):
        if acc in cols:
            ds[f"{acc}_ms"] = ("time", np.asarray(cols[acc], float)[sel][idx], {"units": "ms"})
    ds.attrs.update({"product": "THR1B", "source": name, "time_ref": "G",
                     "satellite": ",".join(_uniques(cols["GRACEFO_id"])) if nrows else "",
                     "n_rows_read": nrows, "n_unsorted_repaired": 0, "n_duplicates_dropped": 0,
                     "n_duplicates_conflicting": 0,
                     "n_on_time_not_calculated": int(np.count_nonzero(
                         qf[idx] & (1 << THR1B_ON_TIME_NOT_CALCULATED_BIT)))})
    ds.attrs.update(counts)
    return ds


def read_thr1b_files(paths, start=None, stop=None) -> xr.Dataset:
    """Several THR1B files as one Dataset (boundary duplicates dropped).

    Parameters
    ----------
    paths : iterable of str or Path
        Files as :func:`read_thr1b` takes them.
    start, stop : float, optional
        GPS seconds past J2000.

    Returns
    -------
    xarray.Dataset
        As :func:`read_thr1b`.

    Raises
    ------
    ValueError
        No file given.
    cmoffset.errors.Level1FormatError
        As :func:`read_thr1b`.
    """
    return _concat_files(read_thr1b, list(paths), start, stop, np.inf,
                         ("n_duplicates_dropped", "n_duplicates_conflicting", "n_unsorted_repaired",
                          "n_rows_read", "n_on_time_not_calculated"))


def thruster_activations(ds) -> pd.DataFrame:
    """One row per thruster firing: every (record, thruster) with a positive on-time.

    Parameters
    ----------
    ds : xarray.Dataset
        :func:`read_thr1b` / :func:`read_thr1b_files`.

    Returns
    -------
    pandas.DataFrame
        ``start_gps`` (the record's time tag), ``stop_gps`` (= start + on-time), ``thruster``
        (label), ``on_time_ms``; sorted by start, then thruster order.
    """
    on = np.asarray(ds["on_time_ms"].transpose("time", "thruster").values, float)
    i, j = np.nonzero(on > 0)
    t = np.asarray(ds["time"].values, float)
    labels = np.asarray(ds["thruster"].values).astype(str)
    return pd.DataFrame({"start_gps": t[i], "stop_gps": t[i] + on[i, j] * 1e-3,
                         "thruster": labels[j], "on_time_ms": on[i, j]})
