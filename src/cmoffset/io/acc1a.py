"""ACC1A reader: 10 Hz accelerometer data in the accelerometer frame AF (DESIGN.md section 3)."""

from __future__ import annotations

import logging

import numpy as np
import xarray as xr

from ..errors import Level1FormatError
from .header import (AXES, _bitstring_check, _check_count, _concat_files, _data_slice, _decimal_bits,
                     _gaps, _header_variables, _line_of_row, _open_source, _parse_block, _read_header,
                     _sort_dedupe, _str_values, _uniques)

log = logging.getLogger("cmoffset.io")

#: ACC1A prod_flag bit -> field name (bit 0 is the rightmost character; DESIGN.md section 3).
ACC1A_FIELDS = [
    "lin_accl_x", "lin_accl_y", "lin_accl_z", "ang_accl_x", "ang_accl_y", "ang_accl_z",
    "bias_vol", "vd", "x1_out", "x2_out", "x3_out", "y1_out", "y2_out", "z1_out",
    "tesu", "taicu", "tisu", "v15picu", "v15micu", "vr5picu", "tcicu",
    "v15psu", "v15msu", "v48psu", "v48msu", "status", "icu_blk_nr", "Tenhz_count",
    "Mhz_count",
]
#: lin acc xyz, ang acc xyz and icu_blk_nr: the usual ACC1A content (13 columns).
DEFAULT_PROD_FLAG = "00000100000000000000000000111111"
ACC1A_LEAD = ["rcvtime_intg", "rcvtime_frac", "time_ref", "GRACEFO_id", "qualflg", "prod_flag"]
#: ACC1A epochs with one of these qualflg bits set are dropped (1: no pulse sync,
#: 3: invalid time tag).
ACC1A_DROP_BITS = (1, 3)

def _acc_timefn(line):
    a, b, _ = line.split(None, 2)
    return int(a) + int(b) * 1e-6


def _acc_columns(prod_flag):
    bits = [i for i in range(32) if prod_flag[31 - i] == "1"]
    return bits, [ACC1A_FIELDS[b] for b in bits]


def read_acc1a(path, start=None, stop=None) -> xr.Dataset:
    """Read one ACC1A file (plain path or ``"archive.tgz::member"``) into a Dataset.

    Returns coords ``time`` (sorted, unique, s past J2000) and ``axis``; ``lin_acc(time,
    axis)`` [m/s2], ``ang_acc(time, axis)`` [rad/s2] in AF, plus every further field that
    ``prod_flag`` announces (e.g. ``icu_blk_nr``). The columns after ``prod_flag`` are exactly
    the announced fields in bit order (bit 0 rightmost); every row must carry the same
    ``prod_flag``. ``qualflg`` must be 8 characters of 0/1 (the width is checked on the first
    row, the digits on every row); ``time_ref`` and ``GRACEFO_id`` are taken from the first
    row (constant within a file).

    Time is ``rcvtime_intg + rcvtime_frac * 1e-6``: OBC time (``time_ref`` R). It is used as
    GPS time: after the on-board sync the OBC-GPS offset is below 1 ms, irrelevant at the
    83 mHz manoeuvre band, and the SCA1B comparison cross-correlates the series anyway.

    Repairs (counted in ``attrs``, logged): epochs with qualflg bit 1 (no pulse sync) or
    bit 3 (invalid time tag) dropped (``n_flagged_dropped``); ``rcvtime_frac >= 1e6``
    carried into the seconds (``n_frac_normalised``); unsorted rows sorted
    (``n_unsorted_repaired``); duplicate epochs dropped (``n_duplicates_dropped``); gaps
    > 0.2 s listed in ``gap_starts``/``gap_stops``. ``start``/``stop`` (GPS s) select
    ``start <= time <= stop`` by bisection; then ``num_records`` is not checked.

    Parameters
    ----------
    path : str or Path
        A plain file or ``"<archive.tgz>::<member>"``.
    start, stop : float, optional
        GPS seconds past J2000: only ``start <= time <= stop`` is read (by bisection).

    Returns
    -------
    xarray.Dataset
        ``lin_acc``, ``ang_acc`` (time, axis) in AF [m/s², rad/s²]; repairs counted in ``attrs``.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        The file breaks the format: the error names the file, the line and what was expected.
    cmoffset.errors.MissingDataError
        The archive has no such member.
    FileNotFoundError
        No such file.
    """
    import pyarrow as pa

    f, name = _open_source(path)
    with f:
        hdr, nhead, data_off = _read_header(f, name)
        f.seek(data_off)
        first = f.readline()
        while first and not first.strip():
            first = f.readline()
        if not first:
            _check_count(name, hdr, 0, start is not None or stop is not None)
            return _acc_dataset(name, hdr, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), {},
                                {}, "R", "")
        toks = first.split()
        if len(toks) < 6:
            raise Level1FormatError(name, nhead + 1, f"{len(toks)} columns",
                                    "at least 6 columns (" + " ".join(ACC1A_LEAD) + ")")
        prod_flag = toks[5].decode("ascii", errors="replace")
        if len(prod_flag) != 32 or set(prod_flag) - {"0", "1"}:
            raise Level1FormatError(name, nhead + 1, f"prod_flag = {prod_flag!r}",
                                    "32 characters of 0/1")
        bits, fields = _acc_columns(prod_flag)
        if any(b >= len(ACC1A_FIELDS) for b in bits):
            raise Level1FormatError(name, nhead + 1, f"prod_flag {prod_flag} sets undefined "
                                    f"bits {[b for b in bits if b >= len(ACC1A_FIELDS)]}",
                                    f"bits 0-{len(ACC1A_FIELDS) - 1} only")
        if bits[:6] != [0, 1, 2, 3, 4, 5]:
            raise Level1FormatError(name, nhead + 1, f"prod_flag {prod_flag} lacks linear or "
                                    "angular acceleration", "bits 0-5 set")
        hnames, _ = _header_variables(hdr)
        if hnames and hnames != ACC1A_LEAD + fields:
            log.warning("%s: header variables %s differ from the columns prod_flag announces %s;"
                        " using prod_flag", name, hnames, ACC1A_LEAD + fields)
        qual0 = toks[4].decode("ascii", errors="replace")
        if _bitstring_check(8)(qual0):
            raise Level1FormatError(name, nhead + 1, f"qualflg = {qual0!r}",
                                    "8 characters of 0/1")
        tref = [toks[2].decode("ascii", errors="replace")]
        sat = [toks[3].decode("ascii", errors="replace")]
        names = ACC1A_LEAD + fields
        types = {c: pa.float64() for c in fields}
        # qualflg is read as a decimal number (its digits are the bits, bit 0 rightmost);
        # time_ref and GRACEFO_id are constant in a file and taken from the first row (the
        # parser still checks every row's column count)
        types.update({"rcvtime_intg": pa.int64(), "rcvtime_frac": pa.int64(),
                      "time_ref": pa.string(), "GRACEFO_id": pa.string(),
                      "qualflg": pa.int64(), "prod_flag": pa.string()})
        skip = ("time_ref", "GRACEFO_id")
        checks = ([("rcvtime_intg", "int"), ("rcvtime_frac", "int"), ("time_ref", None),
                   ("GRACEFO_id", None), ("qualflg", _bitstring_check(8)),
                   ("prod_flag", lambda s: None if s == prod_flag else
                    f"differs from the first row's {prod_flag}")]
                  + [(c, "float") for c in fields])
        windowed = start is not None or stop is not None
        data, slice_off = _data_slice(f, name, data_off, start, stop, _acc_timefn)
        cols = _parse_block(f, name, data, slice_off, nhead, names, types, checks, skip=skip)
        nrows = len(cols["rcvtime_intg"])
        _check_count(name, hdr, nrows, windowed)
        if nrows == 0:
            return _acc_dataset(name, hdr, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), {},
                                {}, "R", "")
        pf = _uniques(cols["prod_flag"])
        if len(pf) > 1:
            badv = next(u for u in pf if u != prod_flag)
            idx = int(np.flatnonzero(_str_values(cols["prod_flag"]) == badv)[0])
            raise Level1FormatError(name, _line_of_row(f, data, slice_off, nhead, idx),
                                    f"prod_flag = {badv!r} differs from the first row's",
                                    f"{prod_flag} on every row")
        drop = _decimal_bits(cols["qualflg"], ACC1A_DROP_BITS, 8, name, "qualflg", f,
                             slice_off, nhead, data)
    intg = cols["rcvtime_intg"]
    frac = cols["rcvtime_frac"]
    n_frac = 0
    if frac.size and (frac.min() < 0 or frac.max() >= 1_000_000):
        n_frac = int(np.sum((frac >= 1_000_000) | (frac < 0)))
    if n_frac:
        intg = intg + frac // 1_000_000
        frac = frac % 1_000_000
        log.warning("%s: %d time tags with rcvtime_frac outside [0, 1e6) normalised", name,
                    n_frac)
    n_flag = int(drop.sum())
    if n_flag:
        log.info("%s: %d epochs dropped for qualflg bits %s", name, n_flag, ACC1A_DROP_BITS)
    key = intg * 1_000_000 + frac
    sel = None if not n_flag else np.flatnonzero(~drop)
    if windowed:
        lo = -np.inf if start is None else round(float(start) * 1e6)
        hi = np.inf if stop is None else round(float(stop) * 1e6)
        inw = (key >= lo) & (key <= hi)
        if sel is None and not inw.all():
            sel = np.flatnonzero(inw)
        elif sel is not None:
            sel = sel[inw[sel]]

    def pick(v, index):
        return v if index is None else v[index]

    order, counts = _sort_dedupe(pick(key, sel), name,
                                 tuple(pick(cols[c], sel) for c in fields[:6]))
    if order.size != (key.size if sel is None else sel.size) or counts["n_unsorted_repaired"]:
        sel = order if sel is None else sel[order]
    # the same double as (key // 10**6) + (key % 10**6) * 1e-6, without integer division
    t = pick(intg, sel).astype(np.float64) + pick(frac, sel) * 1e-6
    lin = np.empty((t.size, 3))
    ang = np.empty((t.size, 3))
    for i, a in enumerate(AXES):
        lin[:, i] = pick(cols[f"lin_accl_{a}"], sel)
        ang[:, i] = pick(cols[f"ang_accl_{a}"], sel)
    extra = {c: pick(cols[c], sel) for c in fields[6:]}
    counts.update(n_flagged_dropped=n_flag, n_frac_normalised=n_frac, n_rows_read=nrows)
    return _acc_dataset(name, hdr, t, lin, ang, extra, counts, ",".join(tref), ",".join(sat))


def _acc_dataset(name, hdr, t, lin, ang, extra, counts, time_ref, sat):
    gs, ge = _gaps(t, 0.2)
    ds = xr.Dataset(
        {"lin_acc": (("time", "axis"), lin, {"units": "m/s2", "long_name": "linear acceleration"}),
         "ang_acc": (("time", "axis"), ang, {"units": "rad/s2",
                                             "long_name": "angular acceleration"})},
        coords={"time": ("time", t, {"units": "s past 2000-01-01 12:00:00",
                                     "long_name": "OBC time used as GPS time"}),
                "axis": ("axis", AXES)})
    for k, v in extra.items():
        ds[k] = ("time", v)
    ga = hdr.get("global_attributes") or {}
    ds.attrs.update({
        "frame": "AF", "product": "ACC1A", "satellite": sat or str(ga.get("platform", ""))[-1:],
        "time_ref": time_ref or "R", "source": str(name), "sampling_hz": 10.0,
        "n_flagged_dropped": 0, "n_duplicates_dropped": 0, "n_duplicates_conflicting": 0,
        "n_frac_normalised": 0, "n_unsorted_repaired": 0, "n_rows_read": 0,
        "gap_starts": gs, "gap_stops": ge, "gap_threshold_s": 0.2,
    })
    ds.attrs.update(counts)
    return ds



_ACC_COUNTS = ("n_flagged_dropped", "n_duplicates_dropped", "n_duplicates_conflicting",
               "n_frac_normalised", "n_unsorted_repaired", "n_rows_read")


def read_acc1a_files(paths, start=None, stop=None) -> xr.Dataset:
    """Several ACC1A files (e.g. consecutive days) as one Dataset; counts are summed and
    duplicates across file boundaries dropped (added to ``n_duplicates_dropped``).

    Parameters
    ----------
    paths : iterable of str or Path
        Files as :func:`read_acc1a` takes them.
    start, stop : float, optional
        GPS seconds past J2000.

    Returns
    -------
    xarray.Dataset
        As :func:`read_acc1a`; ``gap_starts``/``gap_stops`` over the whole span.

    Raises
    ------
    ValueError
        No file given.
    cmoffset.errors.Level1FormatError
        As :func:`read_acc1a`.
    """
    return _concat_files(read_acc1a, list(paths), start, stop, 0.2, _ACC_COUNTS)


