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

from cmoffset.atomic import replacing, write_bytes_atomic
from cmoffset.io.acc1a import ACC1A_FIELDS, ACC1A_HEADER_VARIABLES, DEFAULT_PROD_FLAG
from cmoffset.io.thr1b import THRUSTERS
from cmoffset.io.header import END_OF_HEADER, QUAT, SIMULATED_MARK, SIMULATED_TEXT
from cmoffset.io.mag1b import MAG1B_COLUMNS
from cmoffset.io.sca1b import SCA1B_COLUMNS
from cmoffset.timeutil import gps_to_iso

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
    "torque_cal": ("Mag torquer calibration factor", None),
    "time_intg": ("Seconds past 12:00:00 noon of January 1, 2000 in GPS time", "seconds"),
    "time_frac": ("Fractional portion of time tag, in microseconds", "microseconds"),
    "icu_blk_nr": ("ICU block number. Assigned with the millisecond of the day of the timestamp "
                   "for GRACE-FO", None),
    "Tenhz_count": ("10Hz clock count", None),
    "Mhz_count": ("Mhz clock count", None),
    "statusflag": ("Status flag", None),
    "rcv_time": ("Seconds past 12:00:00 noon of January 1, 2000 in Receiver Time", "seconds"),
    "clock_id": ("Clock ID", None),
    "eps_time": ("Clock offset.  GPS Time = rcv_time + eps_time", "seconds"),
    "eps_err": ("Formal error of eps_time", "seconds"),
    "eps_drift": ("Clock drift, or 1st time derivative of eps_time", "s/s"),
    "drift_err": ("Formal error of eps_drift", "s/s"),
    "obctime": ("Integer seconds past 12:00:00 noon of January 1, 2000 in OBC Time", "seconds"),
    "TS_suppid": ("OBC time tag supplementary ID", None),
    "first_icu_blknr": ("First ICU block number for time tag.  -1 indicates no ACC data available", None),
    "final_icu_blknr": ("Final ICU block number for time tag.  -1 indicates no ACC data available", None),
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
    with replacing(tgz_path) as tmp:
        with tarfile.open(tmp, "w:gz", compresslevel=compresslevel) as tar:
            for p in member_paths:
                p = Path(p)
                tar.add(p, arcname=p.name, recursive=False)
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


def _assemble(blocks, seps=None):
    """Join column blocks with separators (``seps[i]`` after column i; default single blanks),
    end rows with newlines, drop 0 fill bytes."""
    seps = [" "] * (len(blocks) - 1) if seps is None else list(seps)
    n = blocks[0].shape[0]
    width = sum(b.shape[1] for b in blocks) + sum(len(x) for x in seps) + 1
    out = np.empty((n, width), dtype=np.uint8)
    j = 0
    for k, b in enumerate(blocks):
        out[:, j:j + b.shape[1]] = b
        j += b.shape[1]
        sep = seps[k] if k < len(seps) else "\n"
        for ch in sep:
            out[:, j] = ord(ch)
            j += 1
    return out.tobytes().replace(b"\0", b"")


def _format_rows(columns, n, chunk=100_000, seps=None):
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
            yield _assemble(blocks, seps)
        except _SlowPath:
            yield _format_rows_slow(columns, i0, i1, seps)


def _format_rows_slow(columns, i0, i1, seps=None):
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
    seps = [" "] * (len(parts) - 1) if seps is None else list(seps)

    def row(fields):
        return "".join(f + (seps[k] if k < len(seps) else "") for k, f in enumerate(fields))

    return ("\n".join(map(row, zip(*parts))) + "\n").encode("ascii")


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

def _ordinal(i):
    suffix = "th" if 10 <= i % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(i % 10, "th")
    return f"{i}{suffix}"


def _yaml_text(v):
    return '"' + str(v).replace('\\', '\\\\').replace('"', '\\"') + '"'


def _header_text(num_records, title, level, doi, satellite, t0, t1, columns,
                 extra_global=None, software="cmoffset", comments=None, var_attrs=None):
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
    comments = comments or {}
    var_attrs = var_attrs or {}
    for i, name in enumerate(columns, start=1):
        long_name, units = _LONG_NAMES.get(name, (name, None))
        lines += [f"    - {name}:", f"        comment: {comments.get(name, _ordinal(i) + ' column')}"]
        for k, v in sorted(var_attrs.get(name, {}).items()):
            if isinstance(v, (list, tuple)):
                lines.append(f"        {k}:")
                lines += [f"          - {_yaml_text(x)}" for x in v]
            else:
                lines.append(f"        {k}: {_yaml_text(v)}")
        lines.append(f"        long_name: {_yaml_text(long_name)}")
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


#: the flight layout's separators after the six ACC1A lead columns (real rows:
#: ``738849600  7739  R  C  00000000   0000...111111  -1.06e-05 ...``); single blanks follow
ACC1A_LEAD_SEPARATORS = ["  ", "  ", "  ", "  ", "   ", "  "]

#: the real ACC1A header's meanings of the qualflg and prod_flag bits (2023-06-01)
ACC1A_QUALFLG_MEANINGS = [
    "bit 0 = 0 - Receiver Time, 1 - Spacecraft elapsed time",
    "bit 1 = 0 - Timing pulse sync, 1 - No Timing pulse sync",
    "bit 2 = Not defined", "bit 3 = Not defined",
    "bit 4 = ACC Mode. 0 - Normal range mode, 1 - Large range mode",
    "bit 5 = IPU nav/timing packet received", "bit 6 = No OBC-to-Receiver time mapping",
    "bit 7 = No ICU block number available for GRACE-FO"]
ACC1A_PROD_FLAG_MEANINGS = ([f"bit {b} = {'Vd' if f == 'vd' else f}" for b, f in enumerate(ACC1A_FIELDS[:25])]
                            + ["bit 25 = Not defined", "bit 26 = ICU block number",
                               "bit 27 = 10Hz clock count", "bit 28 = MHz clock count",
                               "bits 29-31 = Not defined"])


def write_acc1a(path, ds, satellite="C", qualflg=None, prod_flag=DEFAULT_PROD_FLAG,
                time_ref="R", layout="flight"):
    """Write an ACC1A file in the RL04 ASCII layout (YAML header, rows), atomically.

    ``ds`` is shaped like :func:`read_acc1a`'s output (``time``, ``lin_acc(time, axis)``,
    ``ang_acc(time, axis)``); ``time`` is written as it is (receiver time for ``time_ref``
    R: the caller converts). Fields that ``prod_flag`` announces beyond the accelerations
    are taken from ``ds`` variables of the same name; ``icu_blk_nr`` defaults to the whole
    seconds since the first epoch (as in the real file). ``qualflg``: None (all zero), integer
    bitmasks or 8-character strings. Values are printed with 16 significant digits
    (``%.15e``), times as ``rcvtime_intg rcvtime_frac`` (integer microseconds). The header
    lists every possible column (the real ``variables`` list, :data:`ACC1A_HEADER_VARIABLES`)
    with the real flag meanings.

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
        ``R`` (receiver time, as the real files) or ``G`` (GPS).
    layout : str
        ``flight`` (runs of blanks after the lead columns, :data:`ACC1A_LEAD_SEPARATORS`, as
        the real rows) or ``single`` (one blank between all fields).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        Non-finite values (Level-1 files carry none), a malformed ``prod_flag`` or ``qualflg``, a field it announces that ``ds`` lacks, or an unknown layout.
    """
    if len(prod_flag) != 32 or set(prod_flag) - {"0", "1"}:
        raise ValueError(f"prod_flag must be 32 characters of 0/1, got {prod_flag!r}")
    if layout not in ("flight", "single"):
        raise ValueError(f"layout must be 'flight' or 'single', got {layout!r}")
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
    seps = (ACC1A_LEAD_SEPARATORS if layout == "flight" else [" "] * 6) + [" "] * (len(fields) - 1)
    comments = {c: "next column, if prod_flag bit set" for c in ACC1A_HEADER_VARIABLES[6:]}
    head = _header_text(n, "GRACE-FO Level-1A Accelerometer Data", "1A", "10.5067/GFJPL-L1A04",
                        satellite, t[0] if n else None, t[-1] if n else None,
                        ACC1A_HEADER_VARIABLES, comments=comments,
                        var_attrs={"qualflg": {"flag_meanings": ACC1A_QUALFLG_MEANINGS},
                                   "prod_flag": {"flag_meanings": ACC1A_PROD_FLAG_MEANINGS}})
    return _write_atomic(path, [head, *(_format_rows(cols, n, seps=seps) if n else [])])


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
    """Write a MAG1B file in the real RL04 layout (2 Hz magnetometer and torquer currents, GPS).

    ``ds``: ``time`` (GPS), ``mag(time, axis)`` [microTesla], ``mtq_current(time, torquer)``
    [mA] (torquer labels 1A, 2A, 1B, 2B, 3A, 3B, written to the columns ``torque<label>`` in
    the real order 1A 2A 3A 1B 2B 3B); optional ``mag_cal(time, axis)`` (default = mag),
    ``torque_cal(time)`` (default 0), ``qualflg(time)``. Time as ``time_intg time_frac``
    (integer microseconds, as the real values are), ``time_ref`` G.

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
    intg, frac = _split_time(t)
    mag = np.asarray(ds["mag"].transpose("time", "axis").values, float)
    cur_ds = ds["mtq_current"].transpose("time", "torquer")
    cal = (np.asarray(ds["mag_cal"].transpose("time", "axis").values, float)
           if "mag_cal" in ds else mag)
    tcal = np.asarray(ds["torque_cal"].values, float) if "torque_cal" in ds else np.zeros(n)
    _require_finite(path, time=t, mag=mag, mtq_current=cur_ds.values, mag_cal=cal, torque_cal=tcal)
    cols = [("int", intg), ("int", frac), ("const", satellite), ("const", "G")]
    cols += [("e15", np.ascontiguousarray(mag[:, i])) for i in range(3)]
    for c in MAG1B_COLUMNS[7:13]:   # torque1A torque2A torque3A torque1B torque2B torque3B
        cols.append(("e15", np.ascontiguousarray(cur_ds.sel(torquer=c[len("torque"):]).values, float)))
    cols += [("e15", np.ascontiguousarray(cal[:, i])) for i in range(3)]
    cols += [("e15", tcal), _qualflg_strings(ds["qualflg"].values if "qualflg" in ds else None, n)]
    seps = [" "] * (len(cols) - 2) + ["  "]
    head = _header_text(n, "GRACE-FO Level-1B Magnetometer and Magnetic Torquer Data", "1B",
                        "10.5067/GFJPL-L1B04", satellite, t[0] if n else None,
                        t[-1] if n else None, MAG1B_COLUMNS)
    return _write_atomic(path, [head, *(_format_rows(cols, n, seps=seps) if n else [])])


def write_clk1b(path, rcv_time, eps_time, eps_drift, satellite="C", eps_err=None, drift_err=None,
                qualflg=None):
    """Write a CLK1B file in the real RL04 layout (receiver clock offset, GPS = rcv + eps).

    Parameters
    ----------
    path : str or Path
    rcv_time : array_like
        Receiver seconds past J2000 (whole seconds: 10 s rows in the real file).
    eps_time : array_like
        Clock offset [s].
    eps_drift : array_like
        Its rate [s/s].
    satellite : str
    eps_err, drift_err : array_like, optional
        Formal errors (default 1.6e-11 s and 1.65e-12 s/s, the real file's).
    qualflg : array_like, optional
        Integer bitmasks (default 0).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        Non-finite values, or receiver times that are not whole seconds.
    """
    r = np.asarray(rcv_time, float)
    n = r.size
    e = np.asarray(eps_time, float)
    d = np.broadcast_to(np.asarray(eps_drift, float), (n,))
    ee = np.full(n, 1.6e-11) if eps_err is None else np.asarray(eps_err, float)
    de = np.full(n, 1.65e-12) if drift_err is None else np.asarray(drift_err, float)
    _require_finite(path, rcv_time=r, eps_time=e, eps_drift=d)
    if np.any(r != np.round(r)):
        raise ValueError(f"{path}: CLK1B rcv_time must be whole seconds")
    cols = [("int", r), ("const", satellite), ("const", "-1"), ("e15", e), ("e15", ee),
            ("e15", np.ascontiguousarray(d)), ("e15", de), _qualflg_strings(qualflg, n)]
    seps = [" "] * 6 + ["  "]
    head = _header_text(n, "GRACE-FO Level-1B Clock Offset Data", "1B", "10.5067/GFJPL-L1B04",
                        satellite, r[0] if n else None, r[-1] if n else None,
                        ["rcv_time", "GRACEFO_id", "clock_id", "eps_time", "eps_err", "eps_drift",
                         "drift_err", "qualflg"])
    return _write_atomic(path, [head, *(_format_rows(cols, n, seps=seps) if n else [])])


def write_tim1b(path, obc_time, rcv_time, satellite="C", ts_suppid=0, qualflg=None):
    """Write a TIM1B file in the real RL04 layout (OBC time -> receiver time).

    Parameters
    ----------
    path : str or Path
    obc_time : array_like
        OBC whole seconds past J2000.
    rcv_time : array_like
        The receiver time of each (s; written as ``rcvtime_intg rcvtime_frac`` in ns).
    satellite : str
    ts_suppid : int
        OBC time tag kind (0 SCET, as the real rows).
    qualflg : array_like, optional
        Integer bitmasks (default 4: in sync with GPS, as the real rows).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        Non-finite values.
    """
    o = np.asarray(obc_time, float)
    r = np.asarray(rcv_time, np.float64)
    n = o.size
    _require_finite(path, obc_time=o, rcv_time=r)
    ri = np.floor(r).astype(np.int64)
    rf = np.rint((r - ri) * 1e9).astype(np.int64)
    carry = rf >= 1_000_000_000
    ri[carry] += 1
    rf[carry] -= 1_000_000_000
    cols = [("int", o), ("const", satellite), ("const", str(int(ts_suppid))), ("int", ri),
            ("int", rf), ("const", "-1"), ("const", "-1"),
            _qualflg_strings(np.full(n, 4) if qualflg is None else qualflg, n)]
    head = _header_text(n, "GRACE-FO Level-1B OBC to Receiver Time Mapping", "1B",
                        "10.5067/GFJPL-L1B04", satellite, o[0] if n else None, o[-1] if n else None,
                        ["obctime", "GRACEFO_id", "TS_suppid", "rcvtime_intg", "rcvtime_frac",
                         "first_icu_blknr", "final_icu_blknr", "qualflg"])
    return _write_atomic(path, [head, *(_format_rows(cols, n) if n else [])])


#: THR1B columns of the real header (47)
THR1B_COLUMNS = (["time_intg", "time_frac", "time_ref", "GRACEFO_id"]
                 + [f"thrust_count_{t}" for t in THRUSTERS[:12]] + ["thrust_count_undef_1", "thrust_count_undef_2"]
                 + [f"on_time_{t}" for t in THRUSTERS]
                 + ["accum_dur_att_ctrl"] + [f"accum_dur_undef_{i}" for i in range(1, 12)]
                 + ["accum_dur_orb_ctrl", "accum_dur_undef_12", "qualflg"])


def write_thr1b(path, start, thruster, on_time_ms, satellite="C", count0=None):
    """Write a THR1B file in the real RL04 layout: one row per activation.

    Each row: the activation's start (GPS, ``time_intg time_frac`` in microseconds), the
    cumulative work-cycle counters of the 12 attitude thrusters (``count0`` plus the
    activations so far), the on-time of the firing thruster (others 0), the accumulated
    attitude / orbit firing durations, qualflg 00000100 (branch 1 active).

    Parameters
    ----------
    path : str or Path
    start : array_like
        GPS seconds past J2000 of each activation (sorted).
    thruster : sequence of str
        The firing thruster's label (:data:`cmoffset.io.THRUSTERS`).
    on_time_ms : array_like
        On-times [ms], whole milliseconds.
    satellite : str
    count0 : array_like, optional
        The 12 attitude counters before the first row (default 0).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError
        An unknown thruster label, non-finite values or unsorted starts.
    """
    t = np.asarray(start, float)
    n = t.size
    on = np.asarray(on_time_ms, float)
    _require_finite(path, start=t, on_time_ms=on)
    if n > 1 and np.any(np.diff(t) < 0):
        raise ValueError(f"{path}: THR1B activations must be in time order")
    bad = sorted(set(thruster) - set(THRUSTERS))
    if bad:
        raise ValueError(f"{path}: unknown thruster labels {bad} (expected {THRUSTERS})")
    j = np.array([THRUSTERS.index(x) for x in thruster], dtype=np.int64)
    on_m = np.zeros((n, len(THRUSTERS)))
    on_m[np.arange(n), j] = np.rint(on)
    fired = (on_m > 0).astype(np.int64)
    c0 = np.zeros(12, np.int64) if count0 is None else np.asarray(count0, np.int64)
    counts = c0[None, :] + np.cumsum(fired[:, :12], axis=0)
    acc_att = np.cumsum(on_m[:, :12].sum(axis=1))
    acc_orb = np.cumsum(on_m[:, 12:].sum(axis=1))
    intg, frac = _split_time(t)
    cols = [("int", intg), ("int", frac), ("const", "G"), ("const", satellite)]
    cols += [("int", counts[:, k]) for k in range(12)] + [("const", "0"), ("const", "0")]
    cols += [("int", on_m[:, k]) for k in range(len(THRUSTERS))]
    cols += [("int", acc_att)] + [("const", "0")] * 11 + [("int", acc_orb), ("const", "0"),
                                                          ("const", "00000100")]
    seps = [" ", " ", " ", "   "] + [" "] * (len(cols) - 6) + ["   "]
    head = _header_text(n, "GRACE-FO Level-1B Thruster Activation Data", "1B", "10.5067/GFJPL-L1B04",
                        satellite, t[0] if n else None, t[-1] if n else None, THR1B_COLUMNS)
    return _write_atomic(path, [head, *(_format_rows(cols, n, seps=seps) if n else [])])
