"""Level-1 writers: GRACE-FO RL04 ASCII files (YAML header, rows) and daily tgz archives.

They serve the simulated mission (:mod:`cmoffset.simulate.mission`) and tests that need files;
the readers are in :mod:`cmoffset.io`. Every file written carries the simulator's header mark
(:data:`cmoffset.io.SIMULATED_MARK`), so simulated bytes are recognised wherever they end up.

Rows are formatted with vectorised numpy code (``%.15e`` exactly as C printf gives it, but for
the last digit of values within ~1e-3 units of a rounding tie) and written atomically
(:func:`cmoffset.atomic.write_bytes_atomic`).
"""

from __future__ import annotations

import tarfile
from pathlib import Path

import numpy as np

from ..atomic import part_file, write_bytes_atomic
from ..io.acc1a import ACC1A_FIELDS, ACC1A_LEAD, DEFAULT_PROD_FLAG
from ..io.header import archive_relpath, product_filename  # noqa: F401  (the simulator names its files)
from ..io.header import END_OF_HEADER, QUAT, SIMULATED_MARK, SIMULATED_TEXT, TORQUERS
from ..io.mag1b import MAG1B_COLUMNS
from ..io.sca1b import SCA1B_COLUMNS
from ..timeutil import gps_to_iso

_write_atomic = write_bytes_atomic

_LONG_NAMES = {
    "rcvtime_intg": ("Integer portion of time, in seconds past 12:00:00 noon of January 1, "
                     "2000 in OBC Time", "seconds"),
    "rcvtime_frac": ("Fractional portion of time tag, in microseconds", "microseconds"),
    "time_ref": ("Time reference frame (R = OBC, G = GPS)", None),
    "GRACEFO_id": ("GRACE-FO satellite identifier", None),
    "qualflg": ("Data quality flag", None),
    "prod_flag": ("Product flag", None),
    "lin_accl_x": ("Linear acceleration along X-axis", "m/s2"),
    "lin_accl_y": ("Linear acceleration along Y-axis", "m/s2"),
    "lin_accl_z": ("Linear acceleration along Z-axis", "m/s2"),
    "ang_accl_x": ("Angular acceleration about X-axis", "rad/s2"),
    "ang_accl_y": ("Angular acceleration about Y-axis", "rad/s2"),
    "ang_accl_z": ("Angular acceleration about Z-axis", "rad/s2"),
    "icu_blk_nr": ("ICU block number", None),
    "gps_time": ("Continuous seconds past 01-Jan-2000 11:59:47 UTC", "seconds"),
    "sca_id": ("Star camera identifier", None),
    "quatangle": ("Cos mu/2 element of quaternion", None),
    "quaticoeff": ("I element of quaternion", None),
    "quatjcoeff": ("J element of quaternion", None),
    "quatkcoeff": ("K element of quaternion", None),
    "qual_rss": ("Root sum square of left and right residuals", "arcsec"),
    "MfvX_RAW": ("Magnetic field vector X component, raw", "microTesla"),
    "MfvY_RAW": ("Magnetic field vector Y component, raw", "microTesla"),
    "MfvZ_RAW": ("Magnetic field vector Z component, raw", "microTesla"),
    "torque1A": ("Magnetic torquer 1A current", "mA"),
    "torque2A": ("Magnetic torquer 2A current", "mA"),
    "torque1B": ("Magnetic torquer 1B current", "mA"),
    "torque2B": ("Magnetic torquer 2B current", "mA"),
    "torque3A": ("Magnetic torquer 3A current", "mA"),
    "torque3B": ("Magnetic torquer 3B current", "mA"),
    "MF_BCalX": ("Calibrated magnetic field X component", "microTesla"),
    "MF_BCalY": ("Calibrated magnetic field Y component", "microTesla"),
    "MF_BCalZ": ("Calibrated magnetic field Z component", "microTesla"),
    "torque_cal": ("Calibrated torque", None),
}



def write_daily_archive(tgz_path, member_paths, compresslevel: int = 1) -> Path:
    """Pack files as top-level members of a gzip tar archive, written atomically.

    Parameters
    ----------
    tgz_path : str or Path
        The archive (``...ascii.noLRI.tgz``); its directory is created when missing.
    member_paths : iterable of str or Path
        Files to pack; each becomes a top-level member under its own name.
    compresslevel : int
        gzip level, 1 (fast) by default: ASCII Level-1 files compress ~3x even so, and the
        simulated mission writes millions of rows.

    Returns
    -------
    Path
        ``tgz_path``.
    """
    tgz_path = Path(tgz_path)
    tmp = part_file(tgz_path)
    try:
        with tarfile.open(tmp, "w:gz", compresslevel=compresslevel) as tar:
            for p in member_paths:
                p = Path(p)
                tar.add(p, arcname=p.name, recursive=False)
        tmp.replace(tgz_path)
    finally:
        tmp.unlink(missing_ok=True)
    return tgz_path


# ----------------------------------------------------------------------------------------
# fast vectorised formatting (the writers)
# ----------------------------------------------------------------------------------------

class _SlowPath(Exception):
    """A value the vectorised formatter does not handle (non-finite, huge exponent)."""


def _p10_longdouble():
    p = [np.longdouble(1)]
    for _ in range(27):
        p.append(p[-1] * np.longdouble(10))  # exact up to 1e27 in x87 extended precision
    return np.array(p, dtype=np.longdouble)


_P10_LD = _p10_longdouble()
_P10_I = 10 ** np.arange(19, dtype=np.int64)
_EXACT_LD = np.finfo(np.longdouble).nmant >= 63
#: ASCII digits of 0000 .. 9999, for formatting four digits per lookup.
_T4 = np.frombuffer("".join(f"{i:04d}" for i in range(10000)).encode(), np.uint8).reshape(-1, 4)


_T4U = np.ascontiguousarray(_T4).view(np.uint32).ravel()


def _digits(a, ngroups):
    """ASCII digits of non-negative int64 ``a`` as (n, 4 * ngroups) uint8, zero padded."""
    out = np.empty((a.size, ngroups), dtype=np.uint32)
    for g in range(ngroups):
        p = _P10_I[4 * (ngroups - 1 - g)]
        q = a // p if p > 1 else a
        out[:, g] = _T4U[q % 10000 if g else q]
    return out.view(np.uint8).reshape(a.size, 4 * ngroups)


def _mantissa16(ax, e):
    """round(ax * 10**(15-e)) as int64, computed in extended precision (scaling by exact
    powers of ten of at most 1e27 per step, so the 16th digit is correctly rounded except
    for values within ~1e-3 units of a rounding tie)."""
    k = 15 - e
    s = ax.astype(np.longdouble)
    while k.size:
        step = np.clip(k, -27, 27)
        if not step.any():
            break
        pos = step > 0
        neg = step < 0
        s[pos] *= _P10_LD[step[pos]]
        s[neg] /= _P10_LD[-step[neg]]
        k = k - step
    return np.rint(s).astype(np.int64)


def _float_e15(x):
    """``%.15e`` of a float64 array as an (n, 22) uint8 block (0 bytes are dropped later)."""
    x = np.asarray(x, dtype=np.float64)
    if not _EXACT_LD or not np.isfinite(x).all():
        raise _SlowPath
    n = x.size
    ax = np.abs(x)
    zero = ax == 0
    with np.errstate(divide="ignore"):
        e = np.floor(np.log10(np.where(zero, 1.0, ax))).astype(np.int64)
    m = _mantissa16(ax, e)
    for _ in range(3):
        hi = m >= 10 ** 16
        lo = (m < 10 ** 15) & ~zero
        if not (hi.any() or lo.any()):
            break
        e[hi] += 1
        e[lo] -= 1
        fix = hi | lo
        m[fix] = _mantissa16(ax[fix], e[fix])
    else:
        raise _SlowPath
    m[zero] = 0
    e[zero] = 0
    if np.abs(e).max(initial=0) > 99:
        raise _SlowPath
    out = np.empty((n, 22), dtype=np.uint8)
    out[:, 0] = np.where(np.signbit(x), ord("-"), 0)
    digits = _digits(m, 4)
    out[:, 1] = digits[:, 0]
    out[:, 2] = ord(".")
    out[:, 3:18] = digits[:, 1:]
    out[:, 18] = ord("e")
    out[:, 19] = np.where(e < 0, ord("-"), ord("+"))
    ae = np.abs(e)
    out[:, 20] = ae // 10 + 48
    out[:, 21] = ae % 10 + 48
    return out


def _int_block(v):
    """Decimal integers (no leading zeros) as an (n, w) uint8 block."""
    v = np.asarray(v)
    if v.dtype.kind == "f":
        if not np.isfinite(v).all() or np.any(v != np.round(v)):
            raise _SlowPath
    v = v.astype(np.int64)
    neg = v < 0
    a = np.abs(v)
    w = max(1, len(str(int(a.max(initial=0)))))
    if w > 18:
        raise _SlowPath
    ng = (w + 3) // 4
    d = _digits(a, ng)
    nd = np.maximum(np.searchsorted(_P10_I, a, side="right"), 1)
    lead = np.arange(4 * ng)[None, :] < (4 * ng - nd)[:, None]
    d[lead] = 0
    out = np.empty((v.size, 4 * ng + 1), dtype=np.uint8)
    out[:, 0] = np.where(neg, ord("-"), 0)
    out[:, 1:] = d
    return out


def _fixed_block(x, decimals):
    """``%.{decimals}f`` of moderate floats (|x| < 1e18/10**decimals) as a uint8 block."""
    x = np.asarray(x, dtype=np.float64)
    if not np.isfinite(x).all() or np.abs(x).max(initial=0) * 10.0 ** decimals >= 9e17:
        raise _SlowPath
    s = x.astype(np.longdouble) * _P10_LD[decimals]
    m = np.rint(np.abs(s)).astype(np.int64)
    ip = m // _P10_I[decimals]
    fp = m % _P10_I[decimals]
    ib = _int_block(ip)
    ib[:, 0] = np.where(np.signbit(x) & (m > 0), ord("-"), 0)
    ngf = (decimals + 3) // 4
    fd = _digits(fp, ngf)[:, 4 * ngf - decimals:]
    out = np.empty((x.size, ib.shape[1] + 1 + decimals), dtype=np.uint8)
    out[:, :ib.shape[1]] = ib
    out[:, ib.shape[1]] = ord(".")
    out[:, ib.shape[1] + 1:] = fd
    return out


def _str_block(values, width):
    """Fixed-width ASCII strings (all the same length) as an (n, width) uint8 block."""
    a = np.asarray(values).astype(f"S{width}")
    return a.view(np.uint8).reshape(len(a), width)


def _const_block(n, text):
    b = np.frombuffer(text.encode("ascii"), dtype=np.uint8)
    return np.broadcast_to(b, (n, b.size))


def _assemble(blocks):
    """Join column blocks with single blanks, end rows with newlines, drop 0 fill bytes."""
    n = blocks[0].shape[0]
    width = sum(b.shape[1] for b in blocks) + len(blocks)
    out = np.empty((n, width), dtype=np.uint8)
    j = 0
    for b in blocks:
        out[:, j:j + b.shape[1]] = b
        j += b.shape[1]
        out[:, j] = ord(" ") if j < width - 1 else ord("\n")
        j += 1
    return out.tobytes().replace(b"\0", b"")


def _format_rows(columns, n, chunk=100_000):
    """Yield the data block of a file in chunks.

    ``columns``: list of (kind, data) with kind in ``e15`` (float, ``%.15e``), ``int``,
    ``const`` (str), ``str`` (array of equal-length str), ``f16``/``f6`` (fixed decimals),
    ``g`` (``%.15g``, slow path only). Falls back to Python formatting when a value is out of
    the fast formatter's range.
    """
    for i0 in range(0, n, chunk):
        i1 = min(n, i0 + chunk)
        try:
            blocks = []
            for kind, data in columns:
                if kind == "const":
                    blocks.append(_const_block(i1 - i0, data))
                elif kind == "e15":
                    blocks.append(_float_e15(data[i0:i1]))
                elif kind == "int":
                    blocks.append(_int_block(data[i0:i1]))
                elif kind == "str":
                    d = data[i0:i1]
                    blocks.append(_str_block(d, len(d[0]) if len(d) else 1))
                elif kind.startswith("f"):
                    blocks.append(_fixed_block(data[i0:i1], int(kind[1:])))
                else:
                    raise _SlowPath
            yield _assemble(blocks)
        except _SlowPath:
            yield _format_rows_slow(columns, i0, i1)


def _format_rows_slow(columns, i0, i1):
    parts = []
    for kind, data in columns:
        if kind == "const":
            parts.append([data] * (i1 - i0))
        elif kind == "e15":
            parts.append(["%.15e" % v for v in np.asarray(data[i0:i1], float).tolist()])
        elif kind == "int":
            parts.append(["%d" % v for v in np.asarray(data[i0:i1]).astype(np.int64).tolist()])
        elif kind == "str":
            parts.append([str(v) for v in data[i0:i1]])
        elif kind.startswith("f"):
            fmt = "%." + kind[1:] + "f"
            parts.append([fmt % v for v in np.asarray(data[i0:i1], float).tolist()])
        else:
            parts.append(["%.15g" % v for v in np.asarray(data[i0:i1], float).tolist()])
    return ("\n".join(map(" ".join, zip(*parts))) + "\n").encode("ascii")


# ----------------------------------------------------------------------------------------
# headers
# ----------------------------------------------------------------------------------------

_GLOBAL_DEFAULTS = {
    "acknowledgement": "GRACE-FO is a joint mission of NASA and GFZ.",
    "conventions": "CF-1.6, ACDD-1.3, ISO 8601",
    "creator_institution": "NASA/JPL",
    "creator_name": "GRACE Follow-On Science Data System",
}


def _iso2(t):
    return gps_to_iso(t, "microseconds")[:22]


#: non-standard header attribute of every Level-1 file this package writes (the simulator's)

def _header_text(num_records, title, level, doi, satellite, t0, t1, columns,
                 extra_global=None, software="cmoffset"):
    g = dict(_GLOBAL_DEFAULTS)
    g.update({"id": doi, "institution": "NASA/JPL", "platform": f"GRACE {satellite}",
              "processing_level": level, "product_version": "04", "title": title,
              "time_coverage_start": _iso2(t0) if t0 is not None else "",
              "time_coverage_stop": _iso2(t1) if t1 is not None else ""})
    if extra_global:
        g.update(extra_global)
    lines = ["header:", "  dimensions:", f"    num_records: {int(num_records)}",
             "  global_attributes:"]
    lines += [f"    {k}: {g[k]}" for k in sorted(g)]
    lines += ["  non-standard_attributes:", "    epoch_time: 2000-01-01T12:00:00.00",
              f"    software_version: {software}",
              # these writers serve the simulated mission: every file they write says so, so
              # that simulated bytes are recognised wherever they end up (even in a "local" mirror)
              f"    {SIMULATED_MARK}: {SIMULATED_TEXT}", "  variables:"]
    for i, name in enumerate(columns, start=1):
        long_name, units = _LONG_NAMES.get(name, (name, None))
        lines += [f"    - {name}:", f"        comment: {i}th column",
                  f"        long_name: {long_name}"]
        if units:
            lines.append(f"        units: {units}")
    lines.append(END_OF_HEADER)
    return ("\n".join(lines) + "\n").encode("ascii")


# ----------------------------------------------------------------------------------------
# writers
# ----------------------------------------------------------------------------------------

def _split_time(t):
    """GPS/OBC seconds -> (integer seconds, integer microseconds)."""
    t = np.asarray(t, dtype=np.float64)
    intg = np.floor(t).astype(np.int64)
    frac = np.rint((t - intg) * 1e6).astype(np.int64)
    carry = frac >= 1_000_000
    intg[carry] += 1
    frac[carry] -= 1_000_000
    return intg, frac


def _require_finite(path, **arrays):
    for k, v in arrays.items():
        bad = ~np.isfinite(np.asarray(v, dtype=float))
        if bad.any():
            raise ValueError(f"{path}: {k} holds {int(bad.sum())} non-finite values; Level-1 "
                             "files carry none (drop those epochs instead)")


def _qualflg_strings(qualflg, n, width=8):
    if qualflg is None:
        return ("const", "0" * width)
    q = np.asarray(qualflg)
    if q.dtype.kind in "iu":
        bits = (q.astype(np.int64)[:, None] >> np.arange(width - 1, -1, -1)) & 1
        return ("str", (bits + 48).astype(np.uint8).view(f"S{width}").ravel().astype(str))
    q = q.astype(str)
    bad = [s for s in q[:1000] if len(s) != width or set(s) - {"0", "1"}]
    if len(q) != n or bad:
        raise ValueError(f"qualflg must be {n} strings of {width} 0/1 characters or ints")
    return ("str", q)


def write_acc1a(path, ds, satellite="C", qualflg=None, prod_flag=DEFAULT_PROD_FLAG,
                time_ref="R"):
    """Write an ACC1A file in the RL04 ASCII layout (YAML header, rows), atomically.

    ``ds`` is shaped like :func:`read_acc1a`'s output (``time``, ``lin_acc(time, axis)``,
    ``ang_acc(time, axis)``). Fields that ``prod_flag`` announces beyond the accelerations
    are taken from ``ds`` variables of the same name; ``icu_blk_nr`` defaults to the whole
    seconds since the first epoch. ``qualflg``: None (all zero), integer bitmasks or
    8-character strings. Values are printed with 16 significant digits (``%.15e``), times as
    ``rcvtime_intg rcvtime_frac`` (integer microseconds).

    Parameters
    ----------
    path : str or Path
    ds : xarray.Dataset
        ``time`` [s], ``lin_acc`` [m/s²], ``ang_acc`` [rad/s²] (time, axis) in AF.
    satellite : str
        ``GRACEFO_id`` column (C or D).
    qualflg : array_like, optional
    prod_flag : str
        32 characters of 0/1 (bit 0 rightmost): the fields written.
    time_ref : str
        ``R`` (OBC time) or ``G`` (GPS).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        Non-finite values (Level-1 files carry none), a malformed ``prod_flag`` or ``qualflg``, or a field it announces that ``ds`` lacks.
    """
    if len(prod_flag) != 32 or set(prod_flag) - {"0", "1"}:
        raise ValueError(f"prod_flag must be 32 characters of 0/1, got {prod_flag!r}")
    bits = [i for i in range(32) if prod_flag[31 - i] == "1"]
    if any(b >= len(ACC1A_FIELDS) for b in bits):
        raise ValueError(f"prod_flag {prod_flag} sets undefined bits")
    t = np.asarray(ds["time"].values, dtype=np.float64)
    n = t.size
    intg, frac = _split_time(t)
    lin = np.asarray(ds["lin_acc"].transpose("time", "axis").values, dtype=np.float64)
    ang = np.asarray(ds["ang_acc"].transpose("time", "axis").values, dtype=np.float64)
    _require_finite(path, time=t, lin_acc=lin, ang_acc=ang)
    fields = [ACC1A_FIELDS[b] for b in bits]
    cols = [("int", intg), ("int", frac), ("const", time_ref), ("const", satellite),
            _qualflg_strings(qualflg, n), ("const", prod_flag)]
    for name in fields:
        if name.startswith(("lin_accl_", "ang_accl_")):
            src = lin if name.startswith("lin") else ang
            cols.append(("e15", np.ascontiguousarray(src[:, "xyz".index(name[-1])])))
        elif name in ds:
            v = np.asarray(ds[name].values)
            integral = v.dtype.kind in "iu" or (np.isfinite(v).all() and np.all(v == np.round(v)))
            cols.append(("int", v) if integral else ("e15", v.astype(float)))
        elif name == "icu_blk_nr":
            cols.append(("int", intg - (intg[0] if n else 0)))
        else:
            raise ValueError(f"prod_flag announces {name!r} but the dataset has no such variable")
    head = _header_text(n, "GRACE-FO Level-1A Accelerometer Data", "1A", "10.5067/GFJPL-L1A04",
                        satellite, t[0] if n else None, t[-1] if n else None,
                        ACC1A_LEAD + fields)
    return _write_atomic(path, [head, *(_format_rows(cols, n) if n else [])])


def write_sca1b(path, ds, satellite="C"):
    """Write an SCA1B file (1 Hz quaternions, scalar first) in the RL04 ASCII layout.

    ``ds``: ``time``, ``quat(time, q)`` with q = w, x, y, z; optional ``sca_id(time)``
    (default 1), ``qual_rss(time)`` (default 0), ``qualflg(time)`` (int bitmask, default 0).
    Quaternion elements are printed with 16 decimals, ``gps_time`` as an integer when every
    time is whole, else with 6 decimals.

    Parameters
    ----------
    path : str or Path
    ds : xarray.Dataset
    satellite : str

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        Non-finite values (Level-1 files carry none).
    """
    t = np.asarray(ds["time"].values, dtype=np.float64)
    n = t.size
    q = np.asarray(ds["quat"].transpose("time", "q").sel(q=QUAT).values, dtype=np.float64)
    sca_id = np.asarray(ds["sca_id"].values) if "sca_id" in ds else np.ones(n, np.int64)
    rss = np.asarray(ds["qual_rss"].values, float) if "qual_rss" in ds else np.zeros(n)
    _require_finite(path, time=t, quat=q, qual_rss=rss)
    tcol = ("int", t) if np.all(t == np.round(t)) else ("f6", t)
    cols = [tcol, ("const", satellite), ("int", sca_id)]
    cols += [("f16", np.ascontiguousarray(q[:, i])) for i in range(4)]
    cols += [("e15", rss), _qualflg_strings(ds["qualflg"].values if "qualflg" in ds else None, n)]
    head = _header_text(n, "GRACE-FO Level-1B Star Camera Data", "1B", "10.5067/GFJPL-L1B04",
                        satellite, t[0] if n else None, t[-1] if n else None, SCA1B_COLUMNS)
    return _write_atomic(path, [head, *(_format_rows(cols, n) if n else [])])


def write_mag1b(path, ds, satellite="C"):
    """Write a MAG1B file (1 Hz magnetometer and torquer currents) in the RL04 ASCII layout.

    ``ds``: ``time``, ``mag(time, axis)``, ``mtq_current(time, torquer)`` (torquer =
    1A, 2A, 1B, 2B, 3A, 3B); optional ``mag_cal(time, axis)`` (default = mag),
    ``torque_cal(time)`` (default 0), ``qualflg(time)``.

    Parameters
    ----------
    path : str or Path
    ds : xarray.Dataset
    satellite : str

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        Non-finite values (Level-1 files carry none).
    """
    t = np.asarray(ds["time"].values, dtype=np.float64)
    n = t.size
    mag = np.asarray(ds["mag"].transpose("time", "axis").values, float)
    cur = np.asarray(ds["mtq_current"].transpose("time", "torquer").sel(torquer=TORQUERS).values,
                     float)
    cal = (np.asarray(ds["mag_cal"].transpose("time", "axis").values, float)
           if "mag_cal" in ds else mag)
    tcal = np.asarray(ds["torque_cal"].values, float) if "torque_cal" in ds else np.zeros(n)
    _require_finite(path, time=t, mag=mag, mtq_current=cur, mag_cal=cal, torque_cal=tcal)
    tcol = ("int", t) if np.all(t == np.round(t)) else ("f6", t)
    cols = [tcol, ("const", satellite)]
    cols += [("e15", np.ascontiguousarray(mag[:, i])) for i in range(3)]
    cols += [("e15", np.ascontiguousarray(cur[:, i])) for i in range(6)]
    cols += [("e15", np.ascontiguousarray(cal[:, i])) for i in range(3)]
    cols += [("e15", tcal), _qualflg_strings(ds["qualflg"].values if "qualflg" in ds else None, n)]
    head = _header_text(n, "GRACE-FO Level-1B Magnetometer and Magnetic Torquer Data", "1B",
                        "10.5067/GFJPL-L1B04", satellite, t[0] if n else None,
                        t[-1] if n else None, MAG1B_COLUMNS)
    return _write_atomic(path, [head, *(_format_rows(cols, n) if n else [])])


