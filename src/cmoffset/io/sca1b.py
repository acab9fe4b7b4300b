"""SCA1B reader: 1 Hz star-camera quaternions, SRF -> inertial (docs/formats.md)."""

from __future__ import annotations

import logging

import numpy as np
import xarray as xr

from cmoffset.io.header import (
    QUAT,
    _concat_files,
    _gaps,
    _named_table,
    _qualflg_int,
    _sort_dedupe,
    _uniques,
    _window_mask,
)

log = logging.getLogger("cmoffset.io")

SCA1B_COLUMNS = ["gps_time", "GRACEFO_id", "sca_id", "quatangle", "quaticoeff",
                 "quatjcoeff", "quatkcoeff", "qual_rss", "qualflg"]

_SCA_COUNTS = ("n_sign_flips", "n_invalid_dropped", "n_duplicates_dropped",
               "n_duplicates_conflicting", "n_unsorted_repaired", "n_rows_read")


def read_sca1b(path, start=None, stop=None) -> xr.Dataset:
    """Read one SCA1B file into ``time``, ``quat(time, q)`` (q = w, x, y, z, scalar first),
    ``sca_id(time)``, ``qual_rss(time)`` [as the header's units, arcsec], ``qualflg(time)``.

    The quaternion rotates SRF vectors into the inertial frame (v_i = R(q) v_SRF, docs/formats.md). Each is normalised; rows with a zero or non-finite quaternion are dropped
    (``n_invalid_dropped``). Signs are made continuous (q and -q are the same rotation):
    q_i is flipped when its dot product with q_(i-1) is negative (``n_sign_flips`` counts the
    flips); the first quaternion is taken with w >= 0. ``qualflg`` is kept as an integer
    bitmask and no epoch is dropped because of it (the combined-camera product carries no
    documented "do not use" bit). Sorting, duplicates and gaps (> 2 s, i.e. twice the 1 s
    sampling) as for ACC1A.

    Parameters
    ----------
    path : str or Path
        A plain file or ``"<archive.tgz>::<member>"``.
    start, stop : float, optional
        GPS seconds past J2000: only ``start <= time <= stop`` is read (by bisection).

    Returns
    -------
    xarray.Dataset
        ``quat`` (time, q), ``sca_id``, ``qual_rss``, ``qualflg``; counts in ``attrs``.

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
        path, start, stop, SCA1B_COLUMNS, int_cols=("sca_id",),
        str_cols=("GRACEFO_id", "qualflg"), product="SCA1B")
    t = np.asarray(cols["gps_time"], float)
    q = np.column_stack([np.asarray(cols[c], float) for c in
                         ("quatangle", "quaticoeff", "quatjcoeff", "quatkcoeff")]) \
        if nrows else np.zeros((0, 4))
    sca_id = np.asarray(cols["sca_id"]).astype(np.int64)
    rss = np.asarray(cols["qual_rss"], float)
    qf = _qualflg_int(cols["qualflg"]) if nrows else np.zeros(0, np.uint8)
    sat = ",".join(_uniques(cols["GRACEFO_id"])) if nrows else ""
    m = _window_mask(t, start, stop) if windowed else np.ones(nrows, bool)
    norm = np.sqrt(np.sum(q * q, axis=1))
    valid = np.isfinite(norm) & (norm > 0)
    n_invalid = int(np.sum(~valid & m))
    if n_invalid:
        log.warning("%s: %d epochs with a zero or non-finite quaternion dropped", name, n_invalid)
    keep = np.flatnonzero(valid & m)
    t, q, sca_id, rss, qf = t[keep], q[keep] / norm[keep, None], sca_id[keep], rss[keep], qf[keep]
    key = np.rint(t * 1e6).astype(np.int64)
    idx, counts = _sort_dedupe(key, name, (q,))
    t, q, sca_id, rss, qf = t[idx], q[idx], sca_id[idx], rss[idx], qf[idx]
    q, n_flips = sign_continuous(q)
    if n_flips:
        log.info("%s: %d quaternion sign flips removed", name, n_flips)
    gs, ge = _gaps(t, 2.0)
    units = (vattrs.get("qual_rss") or {}).get("units", "arcsec")
    ds = xr.Dataset(
        {"quat": (("time", "q"), q, {"long_name": "SRF->inertial quaternion, scalar first"}),
         "sca_id": ("time", sca_id), "qual_rss": ("time", rss, {"units": str(units)}),
         "qualflg": ("time", qf)},
        coords={"time": ("time", t, {"units": "s past 2000-01-01 12:00:00 (GPS)"}),
                "q": ("q", QUAT)})
    ga = hdr.get("global_attributes") or {}
    ds.attrs.update({"frame": "SRF->inertial", "product": "SCA1B",
                     "satellite": sat or str(ga.get("platform", ""))[-1:], "time_ref": "G",
                     "source": name, "sampling_hz": 1.0, "n_sign_flips": n_flips,
                     "n_invalid_dropped": n_invalid, "n_rows_read": nrows,
                     "gap_starts": gs, "gap_stops": ge, "gap_threshold_s": 2.0})
    ds.attrs.update(counts)
    return ds


def sign_continuous(q):
    """Quaternions (n, 4) with signs made continuous (q and -q are the same rotation).

    q_i is flipped when its dot product with the (already continuous) q_(i-1) is negative;
    then the whole series is negated if needed so that the first quaternion has w >= 0 (a
    choice of the global sign, not counted).

    Parameters
    ----------
    q : array_like
        (n, 4) quaternions, scalar first.

    Returns
    -------
    numpy.ndarray
        (n, 4) quaternions with continuous signs.
    int
        The number of flips.
    """
    q = np.array(q, dtype=float, copy=True)
    if q.shape[0] == 0:
        return q, 0
    dots = np.sum(q[1:] * q[:-1], axis=1)
    flip = np.concatenate([[False], dots < 0])
    sign = np.where(np.cumsum(flip) % 2 == 1, -1.0, 1.0)
    if q[0, 0] < 0:
        sign = -sign
    q *= sign[:, None]
    return q, int(flip.sum())


def read_sca1b_files(paths, start=None, stop=None) -> xr.Dataset:
    """Several SCA1B files as one Dataset; signs made continuous across file boundaries.

    Parameters
    ----------
    paths : iterable of str or Path
    start, stop : float, optional
        GPS seconds past J2000.

    Returns
    -------
    xarray.Dataset
        As :func:`read_sca1b`.

    Raises
    ------
    ValueError
        No file given.
    cmoffset.errors.Level1FormatError
        As :func:`read_sca1b`.
    """
    ds = _concat_files(read_sca1b, list(paths), start, stop, 2.0, _SCA_COUNTS)
    q, n = sign_continuous(ds["quat"].values)
    if n:
        ds["quat"] = (("time", "q"), q, ds["quat"].attrs)
        ds.attrs["n_sign_flips"] = int(ds.attrs.get("n_sign_flips", 0)) + n
    return ds

