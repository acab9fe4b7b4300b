"""Level-1 readers and writers for the GRACE-FO RL04 ASCII products (DESIGN.md section 3).

Products: ACC1A (10 Hz accelerometer, AF), SCA1B (1 Hz star camera quaternions, SRF ->
inertial), MAG1B (1 Hz magnetometer and torquer currents, optional) and the daily tgz
archives that hold them.

Every file starts with a YAML header (top key ``header``) closed by the line
``# End of YAML header``; whitespace separated rows follow. Readers

* parse the header with a YAML parser and check ``dimensions.num_records`` against the
  rows read (a mismatch means a truncated or padded file and raises
  :class:`~cmoffset.errors.Level1FormatError` naming both numbers). With ``start``/``stop``
  only a slice of the file is parsed, so the count cannot be checked cheaply and is not;
* parse the numeric block with the multithreaded ``pyarrow.csv`` C parser (single-space
  delimited, the layout JPL writes). If that parser rejects the block, a line-by-line scan
  finds the first bad line and raises an error with its 1-based file line number (header
  lines included). If the scan finds no bad line (e.g. runs of several blanks or tabs
  between fields), the block is parsed again with the whitespace-tolerant pandas C parser
  and a warning is logged;
* repair what can still serve, counted in the returned ``attrs`` and logged: flagged epochs
  dropped (ACC1A qualflg bit 1 or 3), ``rcvtime_frac >= 1e6`` carried into the integer
  seconds, unsorted rows sorted (``n_unsorted_repaired`` = number of rows that were out of
  order), duplicate epochs dropped (the first row of an epoch is kept; ``n_duplicates_conflicting``
  counts dropped duplicates whose values differed), gaps recorded in ``gap_starts`` and
  ``gap_stops`` (the times of the samples either side of each gap).

Windowed reads (``start``/``stop``, GPS seconds past J2000): rows are time-sorted, so a
bisection on byte offsets (seek, skip the partial line, read one line) finds the slice;
only the slice (widened by ``_WINDOW_MARGIN_S`` each side) is parsed and then masked exactly
to ``start <= time <= stop``. A file whose rows are out of order by more than the margin
can lose rows in a windowed read; a full read sorts them.

Paths are plain files or ``"<archive.tgz>::<member>"`` (the member is read into memory).

Writers format with vectorised numpy code (``%.15e`` exactly as C printf gives it, but for
the last digit of values within ~1e-3 units of a rounding tie) and write atomically
(a ``.part`` file in the same directory, then ``os.replace``).

Needs ``pyarrow`` at run time (the fast C parser).
"""

from __future__ import annotations

import datetime as _dt
import io as _io
import logging
import os
import tarfile
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from .errors import Level1FormatError, MissingDataError
from .timeutil import gps_to_iso

log = logging.getLogger(__name__)

END_OF_HEADER = "# End of YAML header"
AXES = ["x", "y", "z"]
QUAT = ["w", "x", "y", "z"]
TORQUERS = ["1A", "2A", "1B", "2B", "3A", "3B"]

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
SCA1B_COLUMNS = ["gps_time", "GRACEFO_id", "sca_id", "quatangle", "quaticoeff",
                 "quatjcoeff", "quatkcoeff", "qual_rss", "qualflg"]
#: GRACE-FO RL04 MAG1B columns. Source: the project brief; not confirmed against a real
#: MAG1B header here, which is why the reader locates columns by the header's variable names.
MAG1B_COLUMNS = ["gps_time", "GRACEFO_id", "MfvX_RAW", "MfvY_RAW", "MfvZ_RAW",
                 "torque1A", "torque2A", "torque1B", "torque2B", "torque3A", "torque3B",
                 "MF_BCalX", "MF_BCalY", "MF_BCalZ", "torque_cal", "qualflg"]

#: ACC1A epochs with one of these qualflg bits set are dropped (1: no pulse sync,
#: 3: invalid time tag).
ACC1A_DROP_BITS = (1, 3)
_WINDOW_MARGIN_S = 2.0
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available
_BISECT_STOP_BYTES = 1 << 16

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


# ----------------------------------------------------------------------------------------
# names of files and archives
# ----------------------------------------------------------------------------------------

def _as_date(day) -> _dt.date:
    if isinstance(day, _dt.datetime):
        return day.date()
    if isinstance(day, _dt.date):
        return day
    return _dt.date.fromisoformat(str(day)[:10])


def product_filename(product: str, day, satellite: str) -> str:
    """Member name of a daily product, e.g. ``ACC1A_2018-06-06_C_04.txt`` (RL04)."""
    return f"{product}_{_as_date(day):%Y-%m-%d}_{satellite}_04.txt"


def archive_relpath(level: str, day) -> str:
    """Path of a daily archive below the archive root (ISDC tree, DESIGN.md section 3).

    ``level`` is ``"1A"`` (holds ACC1A) or ``"1B"`` (holds SCA1B, MAG1B).
    """
    level = str(level).upper().replace("LEVEL-", "")
    if level not in ("1A", "1B"):
        raise ValueError(f"level must be '1A' or '1B', got {level!r}")
    d = _as_date(day)
    return (f"Level-{level}/JPL/INSTRUMENT/RL04/{d:%Y}/"
            f"gracefo_{level}_{d:%Y-%m-%d}_RL04.ascii.noLRI.tgz")


# ----------------------------------------------------------------------------------------
# atomic writes and archives
# ----------------------------------------------------------------------------------------

def _atomic_target(path):
    from .atomic import part_file

    path = Path(path)
    return path, part_file(path)


def _write_atomic(path, chunks) -> Path:
    """Write an iterable of bytes to ``path`` via a temporary file in the same directory."""
    path, tmp = _atomic_target(path)
    try:
        with open(tmp, "wb") as f:
            for c in chunks:
                f.write(c)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_daily_archive(tgz_path, member_paths, compresslevel: int = 1) -> Path:
    """Pack files as top-level members of a gzip tar archive, written atomically.

    ``compresslevel`` 1 (fast) by default: ASCII Level-1 files compress ~3x even so, and
    the simulated mission writes millions of rows.
    """
    tgz_path, tmp = _atomic_target(tgz_path)
    try:
        with tarfile.open(tmp, "w:gz", compresslevel=compresslevel) as tar:
            for p in member_paths:
                p = Path(p)
                tar.add(p, arcname=p.name, recursive=False)
        os.replace(tmp, tgz_path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tgz_path


def _open_tar(tgz_path):
    try:
        return tarfile.open(tgz_path, "r:*")
    except FileNotFoundError:
        raise
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise Level1FormatError(tgz_path, None, f"corrupt or unreadable archive ({exc})",
                                "a gzip-compressed tar archive") from exc


def _find_member(tar, tgz_path, name):
    try:
        members = tar.getmembers()
    except (tarfile.TarError, OSError, EOFError) as exc:
        raise Level1FormatError(tgz_path, None, f"corrupt archive ({exc})",
                                "a complete gzip-compressed tar archive") from exc
    by_name = {m.name: m for m in members}
    m = by_name.get(name)
    if m is None:
        base = [x for x in members if Path(x.name).name == Path(name).name]
        m = base[0] if len(base) == 1 else None
    if m is None or not m.isfile():
        raise MissingDataError(f"{tgz_path}: no member {name!r} in the archive "
                               f"(members: {sorted(by_name)[:20]})")
    return m


def _read_member(tgz_path, name) -> bytes:
    with _open_tar(tgz_path) as tar:
        m = _find_member(tar, tgz_path, name)
        try:
            return tar.extractfile(m).read()
        except (tarfile.TarError, OSError, EOFError) as exc:
            raise Level1FormatError(tgz_path, None, f"corrupt member {name!r} ({exc})",
                                    "a complete gzip-compressed tar archive") from exc


def extract_members(tgz_path, names, dest_dir) -> dict:
    """Extract the named members of a daily archive into ``dest_dir`` (atomically each).

    Returns ``{name: Path}``. A corrupt archive raises Level1FormatError, a missing member
    :class:`~cmoffset.errors.MissingDataError`; nothing half-written is left behind.
    """
    dest_dir = Path(dest_dir)
    out = {}
    with _open_tar(tgz_path) as tar:
        members = {n: _find_member(tar, tgz_path, n) for n in names}
        for n, m in members.items():
            try:
                data = tar.extractfile(m).read()
            except (tarfile.TarError, OSError, EOFError) as exc:
                raise Level1FormatError(tgz_path, None, f"corrupt member {n!r} ({exc})",
                                        "a complete gzip-compressed tar archive") from exc
            out[n] = _write_atomic(dest_dir / Path(m.name).name, [data])
    return out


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
SIMULATED_MARK = "simulated_by"
SIMULATED_TEXT = "cmoffset simulated mission (not GRACE-FO measurements)"


def marked_simulated(path, max_bytes: int = 1 << 16) -> bool:
    """True when a Level-1 file's YAML header carries the simulator's mark (:data:`SIMULATED_MARK`).

    Reads the header only (up to ``# End of YAML header`` or ``max_bytes``)."""
    with open(path, "rb") as fh:
        head = fh.read(max_bytes)
    end = head.find(END_OF_HEADER.encode())
    head = head if end < 0 else head[:end]
    return f"\n    {SIMULATED_MARK}:".encode() in head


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


# ----------------------------------------------------------------------------------------
# readers: sources, header, bisection, parsing
# ----------------------------------------------------------------------------------------

def _open_source(path):
    """(binary seekable file object, display name) for a plain path or ``tgz::member``."""
    s = str(path)
    if "::" in s:
        tgz, member = s.split("::", 1)
        return _io.BytesIO(_read_member(tgz, member)), s
    try:
        return open(s, "rb"), s
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise Level1FormatError(s, None, f"cannot open ({exc})", "a readable file") from exc


def _read_header(f, name):
    """Parse the YAML header; return (header dict, number of header lines, data offset)."""
    f.seek(0)
    lines = []
    while True:
        line = f.readline()
        if not line:
            break
        lines.append(line)
        if line.rstrip(b"\r\n").strip() == END_OF_HEADER.encode():
            break
        if len(lines) > 20000:
            break
    if not lines or all(not ln.strip() for ln in lines) and not f.read(1):
        raise Level1FormatError(name, None, "empty file",
                                "a YAML header ending with '# End of YAML header' and data rows")
    if lines[-1].rstrip(b"\r\n").strip() != END_OF_HEADER.encode():
        raise Level1FormatError(name, 1, f"no line '{END_OF_HEADER}' in the first "
                                f"{len(lines)} lines", "a YAML header closed by that line")
    text = b"".join(lines[:-1]).decode("utf-8", errors="replace")
    try:
        doc = yaml.load(text, Loader=_YAML_LOADER)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else 1
        raise Level1FormatError(name, line, f"invalid YAML header ({getattr(exc, 'problem', exc)})",
                                "a valid YAML mapping with top key 'header'") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("header"), dict):
        raise Level1FormatError(name, 1, "YAML header has no top key 'header'",
                                "'header:' with dimensions, global_attributes, variables")
    hdr = doc["header"]
    try:
        int(hdr["dimensions"]["num_records"])
    except (KeyError, TypeError, ValueError) as exc:
        raise Level1FormatError(name, 1, "header lacks an integer dimensions.num_records",
                                "header.dimensions.num_records: <int>") from exc
    return hdr, len(lines), f.tell()


def _header_variables(hdr):
    """Variable names in header order and their attributes."""
    names, attrs = [], {}
    for item in hdr.get("variables") or []:
        if isinstance(item, dict) and len(item) == 1:
            (k, v), = item.items()
            names.append(str(k))
            attrs[str(k)] = v if isinstance(v, dict) else {}
    return names, attrs


def _count_lines_before(f, offset):
    f.seek(0)
    n, left = 0, offset
    while left > 0:
        b = f.read(min(left, 1 << 24))
        if not b:
            break
        n += b.count(b"\n")
        left -= len(b)
    return n


def _bisect_offset(f, lo, size, pred, timefn, name):
    """Smallest-ish line start ``lo`` such that every line starting before it fails ``pred``,
    and the line start ``hi_p`` of the first line known to satisfy it (``size`` if none)."""
    hi, hi_p = size, size
    while hi - lo > _BISECT_STOP_BYTES:
        mid = (lo + hi) // 2
        f.seek(mid)
        f.readline()
        p = f.tell()
        line = f.readline()
        if not line.strip():
            hi, hi_p = mid, min(hi_p, p)
            continue
        try:
            ok = pred(timefn(line))
        except (ValueError, IndexError):
            lno = _count_lines_before(f, p) + 1
            raise Level1FormatError(name, lno, f"cannot read a time from {line[:60]!r}",
                                    "a data row starting with its time tag") from None
        if ok:
            hi, hi_p = mid, min(hi_p, p)
        else:
            lo = p
    return lo, hi_p


def _data_slice(f, name, data_off, start, stop, timefn):
    """The data rows that may lie in [start, stop] (a buffer) and the byte offset of the
    first (None for the whole data block of the file)."""
    f.seek(0, 2)
    size = f.tell()
    if start is None and stop is None:
        if isinstance(f, _io.BufferedReader):
            import pyarrow as pa

            # zero-copy: the C parser reads the memory-mapped file directly
            return pa.memory_map(f.name).read_buffer().slice(data_off), None
        f.seek(data_off)
        return f.read(), None
    lo, end = data_off, size
    if start is not None:
        t0 = float(start) - _WINDOW_MARGIN_S
        lo, _ = _bisect_offset(f, data_off, size, lambda t: t >= t0, timefn, name)
    if stop is not None:
        t1 = float(stop) + _WINDOW_MARGIN_S
        _, end = _bisect_offset(f, lo, size, lambda t: t > t1, timefn, name)
    f.seek(lo)
    return f.read(max(0, end - lo)), lo


def _pyarrow_table(data, names, types, include=None):
    import pyarrow as pa
    import pyarrow.csv as pacsv

    # blocks of 1-4 MB: enough of them for every core, few enough to keep overhead low
    block = int(min(1 << 22, max(1 << 20, len(data) // 16)))
    ro = pacsv.ReadOptions(column_names=names, use_threads=True, block_size=block)
    po = pacsv.ParseOptions(delimiter=" ", quote_char=False, double_quote=False,
                            escape_char=False, newlines_in_values=False,
                            ignore_empty_lines=True)
    co = pacsv.ConvertOptions(column_types=types, null_values=[], strings_can_be_null=False,
                              quoted_strings_can_be_null=False, include_columns=include or [])
    return pacsv.read_csv(pa.BufferReader(data), read_options=ro, parse_options=po,
                          convert_options=co)


def _as_bytes(data):
    return data if isinstance(data, bytes) else data.to_pybytes()


def _first_line_number(f, slice_off, header_lines):
    if slice_off is None:
        return header_lines + 1
    return _count_lines_before(f, slice_off) + 1


def _scan_bad_line(data, first_line, name, checks):
    """Find the first line of ``data`` that breaks ``checks`` and raise an error for it.

    ``checks``: list of (column name, kind) with kind ``int``, ``float`` or a callable
    ``(text) -> problem or None``. Returns silently if every line passes.
    """
    ncol = len(checks)
    for i, raw in enumerate(_as_bytes(data).split(b"\n")):
        line_no = first_line + i
        fields = raw.split()
        if not fields:
            continue
        if len(fields) != ncol:
            raise Level1FormatError(name, line_no, f"{len(fields)} columns",
                                    f"{ncol} columns ({' '.join(c for c, _ in checks)})")
        for (col, kind), tok in zip(checks, fields):
            s = tok.decode("ascii", errors="replace")
            if kind in ("int", "float"):
                try:
                    v = int(s) if kind == "int" else float(s)
                except ValueError:
                    raise Level1FormatError(name, line_no, f"{col} = {s!r} is not a number",
                                            f"{'an integer' if kind == 'int' else 'a number'}"
                                            f" in column {col}") from None
                if kind == "float" and not np.isfinite(v):
                    raise Level1FormatError(name, line_no, f"{col} = {s!r} is not finite",
                                            f"a finite number in column {col}")
            elif callable(kind):
                problem = kind(s)
                if problem:
                    raise Level1FormatError(name, line_no, f"{col} = {s!r}: {problem}",
                                            f"a valid {col}")


def _bitstring_check(width):
    def check(s):
        if len(s) != width or set(s) - {"0", "1"}:
            return f"not {width} characters of 0/1"
        return None
    return check


def _parse_block(f, name, data, slice_off, header_lines, names, types, checks, skip=()):
    """Parse a data block into a dict of arrays (numbers as numpy arrays, strings as pyarrow
    columns). Columns in ``skip`` are tokenised (column counts checked) but not returned."""
    import pyarrow as pa

    if len(data) < 4096 and not _as_bytes(data).strip():
        return {c: np.array([], dtype=object if types[c] == pa.string() else types[c].to_pandas_dtype())
                for c in names}
    try:
        table = _pyarrow_table(data, names, types, [c for c in names if c not in skip])
        bad = None
    except pa.ArrowException as exc:
        table, bad = None, exc
    if table is not None:
        cols = {}
        for c in names:
            if c in skip:
                continue
            col = table.column(c)
            if types[c] == pa.string():
                cols[c] = col
            else:
                cols[c] = col.to_numpy()
                # a finite sum proves every element finite (cheap); else look closer
                if (types[c] == pa.float64() and not np.isfinite(np.sum(cols[c]))
                        and not np.isfinite(cols[c]).all()):
                    bad = "non-finite value"
        if bad is None:
            return cols
    first = _first_line_number(f, slice_off, header_lines)
    _scan_bad_line(data, first, name, checks)
    # every line is fine on its own: irregular whitespace. Parse tolerantly.
    import pandas as pd

    log.warning("%s: the fast parser rejected the data block (%s); using the slower "
                "whitespace-tolerant parser", name, bad)
    df = pd.read_csv(_io.BytesIO(_as_bytes(data)), sep=r"\s+", header=None, names=names,
                     dtype={c: (str if types[c] == pa.string() else types[c].to_pandas_dtype())
                            for c in names}, engine="c")
    return {c: (pa.chunked_array([pa.array(df[c].astype(str).to_numpy())])
                if types[c] == pa.string() else df[c].to_numpy()) for c in names}


def _uniques(col):
    """Distinct values of a pyarrow string column (small sets expected)."""
    import pyarrow.compute as pc

    return [str(v) for v in pc.unique(col).to_pylist()]


def _str_values(col):
    import pyarrow as pa

    if isinstance(col, (pa.ChunkedArray, pa.Array)):
        return np.asarray(col.to_numpy(zero_copy_only=False)).astype(str)
    return np.asarray(col).astype(str)


def _bits_of(col, bits, width, name, column, f, slice_off, header_lines, data):
    """Boolean mask: any of ``bits`` set in a 0/1 string column (validated)."""
    import pyarrow.compute as pc

    if isinstance(col, np.ndarray) and col.size == 0:
        return np.zeros(0, bool)
    uniq = _uniques(col)
    check = _bitstring_check(width)
    if any(check(u) for u in uniq):
        badv = next(u for u in uniq if check(u))
        idx = int(np.flatnonzero(_str_values(col) == badv)[0])
        line = _line_of_row(f, data, slice_off, header_lines, idx)
        raise Level1FormatError(name, line, f"{column} = {badv!r}: not {width} characters of 0/1",
                                f"{width} characters of 0/1 in column {column}")
    flagged = [u for u in uniq if any(u[width - 1 - b] == "1" for b in bits)]
    if not flagged:
        return np.zeros(len(col), dtype=bool)
    import pyarrow as pa

    return np.asarray(pc.is_in(col, value_set=pa.array(flagged)).to_numpy(zero_copy_only=False))


def _decimal_bits(q, bits, width, name, column, f, slice_off, header_lines, data):
    """Boolean mask: any of ``bits`` set in a flag column parsed as a decimal number whose
    digits are the bits (bit 0 = last digit). Digits other than 0/1 are an error."""
    q = np.asarray(q)
    drop = np.zeros(q.size, dtype=bool)
    nz = np.flatnonzero(q)
    if not nz.size:
        return drop
    v = q[nz]
    digits = (v[:, None] // _P10_I[:width]) % 10
    bad = (v < 0) | (v >= _P10_I[width]) | (digits > 1).any(axis=1)
    if bad.any():
        idx = int(nz[np.argmax(bad)])
        line = _line_of_row(f, data, slice_off, header_lines, idx)
        raise Level1FormatError(name, line, f"{column} = {int(q[idx])}: not {width} "
                                "characters of 0/1", f"{width} characters of 0/1 in column "
                                f"{column}")
    drop[nz] = np.any(digits[:, list(bits)] == 1, axis=1)
    return drop


def _line_of_row(f, data, slice_off, header_lines, idx):
    """1-based file line of data row ``idx`` (blank lines skipped, as the parser does)."""
    first = _first_line_number(f, slice_off, header_lines)
    k = -1
    for i, raw in enumerate(_as_bytes(data).split(b"\n")):
        if raw.strip():
            k += 1
            if k == idx:
                return first + i
    return None


def _check_count(name, hdr, n_rows, windowed):
    n_hdr = int(hdr["dimensions"]["num_records"])
    if not windowed and n_hdr != n_rows:
        raise Level1FormatError(name, None, f"header announces num_records = {n_hdr} but the "
                                f"file holds {n_rows} data rows (truncated or padded file)",
                                f"{n_hdr} data rows")


def _sort_dedupe(key, name, values_for_conflict=()):
    """Order and uniqueness of epochs. Returns (index array, counts dict)."""
    counts = {"n_unsorted_repaired": 0, "n_duplicates_dropped": 0, "n_duplicates_conflicting": 0}
    n = key.size
    idx = np.arange(n)
    if n < 2 or np.diff(key).min() > 0:   # the usual case: sorted and unique
        return idx, counts
    if np.any(key[1:] < key[:-1]):
        counts["n_unsorted_repaired"] = int(np.sum(key[1:] < key[:-1]))
        idx = np.argsort(key, kind="stable")
        log.warning("%s: %d rows out of time order; sorted", name, counts["n_unsorted_repaired"])
    k = key[idx]
    if n > 1:
        dup = np.zeros(n, dtype=bool)
        dup[1:] = k[1:] == k[:-1]
        nd = int(dup.sum())
        if nd:
            conflicting = 0
            pos = np.flatnonzero(dup)
            for v in values_for_conflict:
                vv = v[idx]
                conflicting = np.maximum(conflicting, np.any(
                    (vv[pos] != vv[pos - 1]).reshape(pos.size, -1), axis=1).astype(int))
            counts["n_duplicates_dropped"] = nd
            counts["n_duplicates_conflicting"] = int(np.sum(conflicting))
            log.warning("%s: %d duplicate epochs dropped (%d with differing values)", name, nd,
                        counts["n_duplicates_conflicting"])
            idx = idx[~dup]
    return idx, counts


def _gaps(t, max_step_s):
    """Sample times either side of each step longer than ``max_step_s``. Time tags are on a
    micro-second grid, so a step counts when it exceeds the limit by more than 0.5 us (a
    0.2 s step between 10 Hz samples is not a gap, whatever the float rounding)."""
    if t.size < 2:
        return np.zeros(0), np.zeros(0)
    g = np.flatnonzero(np.diff(t) > max_step_s + 0.5e-6)
    return t[g].copy(), t[g + 1].copy()


# ----------------------------------------------------------------------------------------
# ACC1A
# ----------------------------------------------------------------------------------------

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


def _concat_files(read_one, paths, start, stop, max_step_s, count_keys):
    parts = [read_one(p, start=start, stop=stop) for p in paths]
    if not parts:
        raise ValueError("no files given")
    parts = [p for p in parts if p.sizes["time"]] or parts[:1]
    ds = xr.concat(parts, dim="time", data_vars="all", combine_attrs="drop_conflicts") \
        if len(parts) > 1 else parts[0].copy()
    t = ds["time"].values
    key = np.rint(t * 1e6).astype(np.int64)
    idx, counts = _sort_dedupe(key, "+".join(str(p) for p in paths))
    if idx.size != t.size or counts["n_unsorted_repaired"]:
        ds = ds.isel(time=idx)
    attrs = dict(parts[0].attrs)
    for k in count_keys:
        attrs[k] = int(sum(int(p.attrs.get(k, 0)) for p in parts)) + int(counts.get(k, 0))
    attrs["source"] = ";".join(str(p.attrs.get("source", "")) for p in parts)
    gs, ge = _gaps(ds["time"].values, max_step_s)
    attrs["gap_starts"], attrs["gap_stops"] = gs, ge
    ds.attrs = attrs
    return ds


_ACC_COUNTS = ("n_flagged_dropped", "n_duplicates_dropped", "n_duplicates_conflicting",
               "n_frac_normalised", "n_unsorted_repaired", "n_rows_read")
_SCA_COUNTS = ("n_sign_flips", "n_invalid_dropped", "n_duplicates_dropped",
               "n_duplicates_conflicting", "n_unsorted_repaired", "n_rows_read")


def read_acc1a_files(paths, start=None, stop=None) -> xr.Dataset:
    """Several ACC1A files (e.g. consecutive days) as one Dataset; counts are summed and
    duplicates across file boundaries dropped (added to ``n_duplicates_dropped``)."""
    return _concat_files(read_acc1a, list(paths), start, stop, 0.2, _ACC_COUNTS)


# ----------------------------------------------------------------------------------------
# SCA1B and MAG1B (columns located by the header's variable names)
# ----------------------------------------------------------------------------------------

def _float_timefn(line):
    return float(line.split(None, 1)[0])


def _named_table(path, start, stop, required, int_cols=(), str_cols=()):
    import pyarrow as pa

    f, name = _open_source(path)
    with f:
        hdr, nhead, data_off = _read_header(f, name)
        names, vattrs = _header_variables(hdr)
        missing = [c for c in required if c not in names]
        if missing:
            raise Level1FormatError(name, 1, f"header variables lack {missing}",
                                    f"variables {required}")
        types = {}
        for c in names:
            types[c] = (pa.int64() if c in int_cols else pa.string() if c in str_cols
                        else pa.float64())
        checks = [(c, "int" if c in int_cols else _bitstring_check(8) if c == "qualflg"
                   else None if c in str_cols else "float") for c in names]
        windowed = start is not None or stop is not None
        data, slice_off = _data_slice(f, name, data_off, start, stop, _float_timefn)
        cols = _parse_block(f, name, data, slice_off, nhead, names, types, checks)
        nrows = len(cols[names[0]])
        _check_count(name, hdr, nrows, windowed)
        if "qualflg" in cols and nrows:
            _bits_of(cols["qualflg"], (), 8, name, "qualflg", f, slice_off, nhead, data)
    return name, hdr, vattrs, cols, nrows, windowed


def _qualflg_int(col):
    s = _str_values(col)
    if s.size == 0:
        return np.zeros(0, np.uint8)
    return np.array([int(v, 2) for v in s], dtype=np.int64).astype(np.uint8) \
        if s.size < 64 else _bitstrings_to_int(s)


def _bitstrings_to_int(s):
    b = s.astype("S8").view(np.uint8).reshape(-1, 8) - 48
    return (b * (1 << np.arange(7, -1, -1))).sum(axis=1).astype(np.uint8)


def _window_mask(t, start, stop):
    lo = -np.inf if start is None else float(start)
    hi = np.inf if stop is None else float(stop)
    return (t >= lo) & (t <= hi)


def read_sca1b(path, start=None, stop=None) -> xr.Dataset:
    """Read one SCA1B file into ``time``, ``quat(time, q)`` (q = w, x, y, z, scalar first),
    ``sca_id(time)``, ``qual_rss(time)`` [as the header's units, arcsec], ``qualflg(time)``.

    The quaternion rotates SRF vectors into the inertial frame (v_i = R(q) v_SRF, DESIGN.md
    section 3). Each is normalised; rows with a zero or non-finite quaternion are dropped
    (``n_invalid_dropped``). Signs are made continuous (q and -q are the same rotation):
    q_i is flipped when its dot product with q_(i-1) is negative (``n_sign_flips`` counts the
    flips); the first quaternion is taken with w >= 0. ``qualflg`` is kept as an integer
    bitmask and no epoch is dropped because of it (the combined-camera product carries no
    documented "do not use" bit). Sorting, duplicates and gaps (> 2 s, i.e. twice the 1 s
    sampling) as for ACC1A.
    """
    name, hdr, vattrs, cols, nrows, windowed = _named_table(
        path, start, stop, SCA1B_COLUMNS, int_cols=("sca_id",),
        str_cols=("GRACEFO_id", "qualflg"))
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
    choice of the global sign, not counted). Returns (quaternions, number of flips).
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
    """Several SCA1B files as one Dataset; signs made continuous across file boundaries."""
    ds = _concat_files(read_sca1b, list(paths), start, stop, 2.0, _SCA_COUNTS)
    q, n = sign_continuous(ds["quat"].values)
    if n:
        ds["quat"] = (("time", "q"), q, ds["quat"].attrs)
        ds.attrs["n_sign_flips"] = int(ds.attrs.get("n_sign_flips", 0)) + n
    return ds


def read_mag1b(path, start=None, stop=None) -> xr.Dataset:
    """Read one MAG1B file: ``mag(time, axis)`` (MfvX/Y/Z_RAW), ``mag_cal(time, axis)``
    (MF_BCalX/Y/Z), ``mtq_current(time, torquer)`` (torque1A..3B), ``torque_cal(time)``,
    ``qualflg(time)``; units as the file header gives them (attrs ``units``).

    Column names follow the GRACE-FO RL04 MAG1B layout as documented to this project; they
    are located by the header's variable names, not by position.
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
    """Several MAG1B files as one Dataset (counts summed, boundary duplicates dropped)."""
    return _concat_files(read_mag1b, list(paths), start, stop, 2.0, _MAG_COUNTS)
