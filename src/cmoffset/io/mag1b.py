"""MAG1B reader: 2 Hz magnetometer and magnetic torquer currents (optional input, docs/formats.md).

Real layout (``MAG1B_2023-06-01_C_04.txt``, RL04): ``time_intg time_frac GRACEFO_id time_ref
MfvX_RAW MfvY_RAW MfvZ_RAW torque1A torque2A torque3A torque1B torque2B torque3B MF_BCalX
MF_BCalY MF_BCalZ torque_cal qualflg``, 2 Hz, GPS time (``time_ref: G``), the magnetic field in
microTesla and the torquer currents in mA. Columns are located by the header's variable names.

``time_frac``: the real header gives its units as nanoseconds, but its values step by 500 000
between the 2 Hz samples (``738849600 83329``, ``738849600 583329``, ``738849601 83329``):
they are microseconds, so ``time = time_intg + time_frac * 1e-6``; a value outside [0, 1e6)
is refused. Files in the earlier single-column layout (``gps_time``, as this project's
simulator once wrote) are read too, by that header name.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from cmoffset.errors import Level1FormatError
from cmoffset.io.header import (
    AXES,
    TORQUERS,
    _concat_files,
    _gaps,
    _header_variables,
    _named_table,
    _qualflg_int,
    _sort_dedupe,
    _uniques,
    _window_mask,
)

#: GRACE-FO RL04 MAG1B columns, as the real header names them (2023-06-01).
MAG1B_COLUMNS = ["time_intg", "time_frac", "GRACEFO_id", "time_ref", "MfvX_RAW", "MfvY_RAW",
                 "MfvZ_RAW", "torque1A", "torque2A", "torque3A", "torque1B", "torque2B",
                 "torque3B", "MF_BCalX", "MF_BCalY", "MF_BCalZ", "torque_cal", "qualflg"]
MAG1B_SAMPLING_HZ = 2.0
#: a step longer than two sampling intervals is a gap
_GAP_S = 2.0 / MAG1B_SAMPLING_HZ
_VALUES = ["MfvX_RAW", "MfvY_RAW", "MfvZ_RAW"] + [f"torque{k}" for k in TORQUERS] + [
    "MF_BCalX", "MF_BCalY", "MF_BCalZ", "torque_cal", "qualflg"]


def _time_columns(path):
    """(time columns, int columns, str columns) of a MAG1B file from its header names."""
    from cmoffset.io.header import _open_source, _read_header

    f, name = _open_source(path)
    with f:
        hdr, _, _ = _read_header(f, name, "MAG1B")
    names, _ = _header_variables(hdr)
    if "time_intg" in names or "gps_time" not in names:
        return ["time_intg", "time_frac"], ("time_intg", "time_frac"), ("GRACEFO_id", "time_ref", "qualflg")
    return ["gps_time"], (), ("GRACEFO_id", "qualflg")


def read_mag1b(path, start=None, stop=None) -> xr.Dataset:
    """Read one MAG1B file: ``mag(time, axis)`` (MfvX/Y/Z_RAW), ``mag_cal(time, axis)``
    (MF_BCalX/Y/Z), ``mtq_current(time, torquer)`` (torquer labels 1A 2A 1B 2B 3A 3B, each
    from the column ``torque<label>``), ``torque_cal(time)``, ``qualflg(time)``; units as the
    file header gives them (attrs ``units``; mA for the currents).

    Time is GPS (``time_ref`` G): ``time_intg + time_frac * 1e-6`` (see the module notes on
    the unit of ``time_frac``). Sorting and duplicates as for ACC1A; gaps are steps over 1 s
    (two 2 Hz samples).

    Parameters
    ----------
    path : str or Path
        A plain file or ``"<archive.tgz>::<member>"``.
    start, stop : float, optional
        GPS seconds past J2000: only ``start <= time <= stop`` is read (by bisection).

    Returns
    -------
    xarray.Dataset
        ``mag``, ``mag_cal`` (time, axis), ``mtq_current`` (time, torquer), ``torque_cal``, ``qualflg``.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        The file breaks the format: the error names the file, the line and what was expected
        (a header without the MAG1B variables, a truncated file, ``time_frac`` out of range,
        a ``time_ref`` other than G).
    cmoffset.errors.MissingDataError
        The archive has no such member.
    FileNotFoundError
        No such file.
    """
    tcols, ints, strs = _time_columns(path)
    name, hdr, vattrs, cols, nrows, windowed = _named_table(
        path, start, stop, tcols + ["GRACEFO_id"] + _VALUES, int_cols=ints, str_cols=strs,
        product="MAG1B")
    if tcols == ["gps_time"]:
        t = np.asarray(cols["gps_time"], float)
    else:
        intg = np.asarray(cols["time_intg"]).astype(np.int64)
        frac = np.asarray(cols["time_frac"]).astype(np.int64)
        bad = np.flatnonzero((frac < 0) | (frac >= 1_000_000))
        if bad.size:
            raise Level1FormatError(name, None, f"{bad.size} rows with time_frac outside [0, 1e6) "
                                    f"(first: {int(frac[bad[0]])})",
                                    "microseconds 0 .. 999999 (the values step by 500000 at 2 Hz)")
        t = intg.astype(np.float64) + frac * 1e-6
        refs = _uniques(cols["time_ref"]) if nrows else []
        if any(r != "G" for r in refs):
            raise Level1FormatError(name, None, f"time_ref {refs}", "G (GPS time) on every row")
    m = _window_mask(t, start, stop) if windowed else np.ones(nrows, bool)
    sel = np.flatnonzero(m)

    def stack(cs):
        return np.column_stack([np.asarray(cols[c], float)[sel] for c in cs]) if nrows \
            else np.zeros((0, len(cs)))

    t = t[sel]
    mag = stack(["MfvX_RAW", "MfvY_RAW", "MfvZ_RAW"])
    cal = stack(["MF_BCalX", "MF_BCalY", "MF_BCalZ"])
    cur = stack([f"torque{k}" for k in TORQUERS])
    tcal = np.asarray(cols["torque_cal"], float)[sel]
    qf = (_qualflg_int(cols["qualflg"])[sel] if nrows else np.zeros(0, np.uint8))
    idx, counts = _sort_dedupe(np.rint(t * 1e6).astype(np.int64), name, (mag, cur))

    def units(c, default):
        return str((vattrs.get(c) or {}).get("units", default))

    gs, ge = _gaps(t[idx], _GAP_S)
    ds = xr.Dataset(
        {"mag": (("time", "axis"), mag[idx], {"units": units("MfvX_RAW", "unknown")}),
         "mag_cal": (("time", "axis"), cal[idx], {"units": units("MF_BCalX", "unknown")}),
         "mtq_current": (("time", "torquer"), cur[idx], {"units": units("torque1A", "unknown")}),
         "torque_cal": ("time", tcal[idx], {"units": units("torque_cal", "unknown")}),
         "qualflg": ("time", qf[idx])},
        coords={"time": ("time", t[idx], {"units": "s past 2000-01-01 12:00:00 (GPS)"}),
                "axis": ("axis", AXES), "torquer": ("torquer", TORQUERS)})
    ds.attrs.update({"product": "MAG1B", "source": name, "sampling_hz": MAG1B_SAMPLING_HZ,
                     "time_ref": "G",
                     "satellite": ",".join(_uniques(cols["GRACEFO_id"])) if nrows else "",
                     "n_rows_read": nrows, "gap_starts": gs, "gap_stops": ge,
                     "gap_threshold_s": _GAP_S})
    ds.attrs.update(counts)
    return ds


_MAG_COUNTS = ("n_duplicates_dropped", "n_duplicates_conflicting", "n_unsorted_repaired",
               "n_rows_read")


def read_mag1b_files(paths, start=None, stop=None) -> xr.Dataset:
    """Several MAG1B files as one Dataset (counts summed, boundary duplicates dropped).

    Parameters
    ----------
    paths : iterable of str or Path
        Files as :func:`read_mag1b` takes them.
    start, stop : float, optional
        GPS seconds past J2000.

    Returns
    -------
    xarray.Dataset
        As :func:`read_mag1b`.

    Raises
    ------
    ValueError
        No file given.
    cmoffset.errors.Level1FormatError
        As :func:`read_mag1b`.
    """
    return _concat_files(read_mag1b, list(paths), start, stop, _GAP_S, _MAG_COUNTS)
