"""MAG1B reader: 1 Hz magnetometer and magnetic torquer currents (optional input, DESIGN.md section 3)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from .header import AXES, TORQUERS, _concat_files, _gaps, _named_table, _qualflg_int, _sort_dedupe, _uniques, _window_mask

#: GRACE-FO RL04 MAG1B columns. Source: the project brief; not confirmed against a real
#: MAG1B header here, which is why the reader locates columns by the header's variable names.
MAG1B_COLUMNS = ["gps_time", "GRACEFO_id", "MfvX_RAW", "MfvY_RAW", "MfvZ_RAW",
                 "torque1A", "torque2A", "torque1B", "torque2B", "torque3A", "torque3B",
                 "MF_BCalX", "MF_BCalY", "MF_BCalZ", "torque_cal", "qualflg"]


def read_mag1b(path, start=None, stop=None) -> xr.Dataset:
    """Read one MAG1B file: ``mag(time, axis)`` (MfvX/Y/Z_RAW), ``mag_cal(time, axis)``
    (MF_BCalX/Y/Z), ``mtq_current(time, torquer)`` (torque1A..3B), ``torque_cal(time)``,
    ``qualflg(time)``; units as the file header gives them (attrs ``units``).

    Column names follow the GRACE-FO RL04 MAG1B layout as documented to this project; they
    are located by the header's variable names, not by position.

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
        The file breaks the format: the error names the file, the line and what was expected.
    cmoffset.errors.MissingDataError
        The archive has no such member.
    FileNotFoundError
        No such file.
    """
    name, hdr, vattrs, cols, nrows, windowed = _named_table(
        path, start, stop, MAG1B_COLUMNS, str_cols=("GRACEFO_id", "qualflg"))
    t = np.asarray(cols["gps_time"], float)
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

    gs, ge = _gaps(t[idx], 2.0)
    ds = xr.Dataset(
        {"mag": (("time", "axis"), mag[idx], {"units": units("MfvX_RAW", "unknown")}),
         "mag_cal": (("time", "axis"), cal[idx], {"units": units("MF_BCalX", "unknown")}),
         "mtq_current": (("time", "torquer"), cur[idx], {"units": units("torque1A", "unknown")}),
         "torque_cal": ("time", tcal[idx], {"units": units("torque_cal", "unknown")}),
         "qualflg": ("time", qf[idx])},
        coords={"time": ("time", t[idx]), "axis": ("axis", AXES),
                "torquer": ("torquer", TORQUERS)})
    ds.attrs.update({"product": "MAG1B", "source": name, "sampling_hz": 1.0,
                     "satellite": ",".join(_uniques(cols["GRACEFO_id"])) if nrows else "",
                     "n_rows_read": nrows, "gap_starts": gs, "gap_stops": ge,
                     "gap_threshold_s": 2.0})
    ds.attrs.update(counts)
    return ds


_MAG_COUNTS = ("n_duplicates_dropped", "n_duplicates_conflicting", "n_unsorted_repaired",
               "n_rows_read")


def read_mag1b_files(paths, start=None, stop=None) -> xr.Dataset:
    """Several MAG1B files as one Dataset (counts summed, boundary duplicates dropped).

    Parameters
    ----------
    paths : iterable of str or Path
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
    return _concat_files(read_mag1b, list(paths), start, stop, 2.0, _MAG_COUNTS)
