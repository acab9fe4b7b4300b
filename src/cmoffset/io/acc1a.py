"""ACC1A reader: 10 Hz accelerometer data in the accelerometer frame AF (docs/formats.md).

The layout, as the real GRACE-FO RL04 files give it (``ACC1A_2023-06-01_C_04.txt``):

* six lead columns ``rcvtime_intg rcvtime_frac time_ref GRACEFO_id qualflg prod_flag``, then
  one column per field that ``prod_flag`` announces, in bit order (bit 0 is the rightmost
  character). The header's ``variables`` list names every *possible* field (the real list ends
  ``... v48msu icu_blk_nr Tenhz_count Mhz_count statusflag``: header order is not bit order);
  flight files set bits 0-5 (accelerations) and 26 (``icu_blk_nr``): 13 columns.
* fields separated by runs of blanks (``738849600  7739  R  C  00000000   0000...111111
  -1.06e-05 ...``); the run lengths are the same on every row, which the parser uses
  (:func:`cmoffset.io.header._separator_layout`).
* time is RECEIVER time (``time_ref: R``): GPS time = receiver time + CLK1B ``eps_time``
  (:func:`cmoffset.io.clk1b.receiver_to_gps`), tens of ms on GRACE-FO.

``qualflg`` (real header): bit 0 SCET instead of receiver time, bit 1 no timing pulse sync,
bits 2-3 not defined, bit 4 large range mode (LRM), bit 5 IPU nav/timing packet received,
bit 6 no OBC-to-receiver time mapping, bit 7 no ICU block number. Epochs with bit 0, 1 or 6
set are dropped (:data:`ACC1A_DROP_BITS`): their time tag is not a synchronised receiver time,
so neither the 10 Hz grid nor the CLK1B conversion holds for them. Bits 2-3 are undefined and
so not acted on; bit 5 and 7 say nothing against the sample; bit 4 is kept per sample
(``large_range_mode``): the accelerations are valid but of the coarser range.
"""

from __future__ import annotations

import logging
import re
from typing import NamedTuple

import numpy as np
import xarray as xr

from cmoffset.errors import Level1FormatError
from cmoffset.io.header import (
    AXES,
    _bitstring_check,
    _check_count,
    _concat_files,
    _data_slice,
    _decimal_bits,
    _gaps,
    _header_variables,
    _line_of_row,
    _open_source,
    _parse_block,
    _read_header,
    _sort_dedupe,
    _str_values,
    _uniques,
)

log = logging.getLogger("cmoffset.io")

#: ACC1A prod_flag bit -> field name (bit 0 is the rightmost character). Names as the real
#: header's ``variables`` spell them (matched case-insensitively). Bit 25 is "Not defined" in
#: the GRACE-FO header's prod_flag meanings, yet the header lists a ``statusflag`` variable
#: that no other bit claims; the GRACE Level-1 handbook gives bit 25 to the ACC status word,
#: so bit 25 reads as ``statusflag`` (the flight files do not set it).
ACC1A_FIELDS = [
    "lin_accl_x", "lin_accl_y", "lin_accl_z", "ang_accl_x", "ang_accl_y", "ang_accl_z",
    "bias_vol", "vd", "x1_out", "x2_out", "x3_out", "y1_out", "y2_out", "z1_out",
    "tesu", "taicu", "tisu", "v15picu", "v15micu", "vr5picu", "tcicu",
    "v15psu", "v15msu", "v48psu", "v48msu", "statusflag", "icu_blk_nr", "Tenhz_count",
    "Mhz_count",
]
#: lin acc xyz, ang acc xyz and icu_blk_nr: the flight ACC1A content (13 columns).
DEFAULT_PROD_FLAG = "00000100000000000000000000111111"
ACC1A_LEAD = ["rcvtime_intg", "rcvtime_frac", "time_ref", "GRACEFO_id", "qualflg", "prod_flag"]
#: the real header's ``variables`` (every possible column; header order, not bit order)
ACC1A_HEADER_VARIABLES = ACC1A_LEAD + ACC1A_FIELDS[:25] + ["icu_blk_nr", "Tenhz_count", "Mhz_count",
                                                           "statusflag"]
#: ACC1A epochs with one of these qualflg bits set are dropped (0: spacecraft elapsed time,
#: not receiver time; 1: no timing pulse sync; 6: no OBC-to-receiver time mapping).
ACC1A_DROP_BITS = (0, 1, 6)
#: qualflg bit 4: the accelerometer in large range mode (kept, flagged per sample)
ACC1A_LRM_BIT = 4
ACC1A_SAMPLING_HZ = 10.0
_GAP_S = 2.0 / ACC1A_SAMPLING_HZ

_BIT_MEANING = re.compile(r"^\s*bits?\s+(\d+)(?:\s*-\s*(\d+))?\s*=\s*(.*?)\s*$", re.I)


def _norm(text) -> str:
    return re.sub(r"[^0-9a-z]", "", str(text).lower())


def _prod_flag_meanings(vattrs) -> dict:
    """bit -> meaning text from the header's ``prod_flag`` ``flag_meanings`` (may be empty)."""
    out = {}
    for item in (vattrs.get("prod_flag") or {}).get("flag_meanings") or []:
        m = _BIT_MEANING.match(str(item))
        if m:
            lo = int(m.group(1))
            hi = int(m.group(2)) if m.group(2) else lo
            for b in range(lo, hi + 1):
                out[b] = m.group(3)
        continue
    return out


def prod_flag_fields(prod_flag: str, hdr: dict, path="ACC1A", line=None) -> list[str]:
    """The ACC1A value columns that ``prod_flag`` announces, as the header's ``variables`` name them.

    Each set bit ``b`` (bit 0 rightmost) maps to :data:`ACC1A_FIELDS` ``[b]``; that field must
    be among the header's variables (case-insensitive; the header's spelling is returned), and
    where the header's ``prod_flag`` ``flag_meanings`` define bit ``b``, the meaning must name
    that field (its name or the start of its ``long_name``, e.g. ``ICU block number`` for
    ``icu_blk_nr``).

    Parameters
    ----------
    prod_flag : str
        32 characters of 0/1.
    hdr : dict
        The parsed YAML header (its ``header`` mapping).
    path : str or Path
        The file, for errors.
    line : int, optional
        The file line of the row whose ``prod_flag`` this is, for errors.

    Returns
    -------
    list of str
        Field names in column (bit) order.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        A malformed ``prod_flag``, a bit beyond the defined fields, no accelerations (bits
        0-5), a field the header lacks, or a header meaning that contradicts the field.
    """
    if len(prod_flag) != 32 or set(prod_flag) - {"0", "1"}:
        raise Level1FormatError(path, line, f"prod_flag = {prod_flag!r}", "32 characters of 0/1")
    bits = [i for i in range(32) if prod_flag[31 - i] == "1"]
    beyond = [b for b in bits if b >= len(ACC1A_FIELDS)]
    if beyond:
        raise Level1FormatError(path, line, f"prod_flag {prod_flag} sets undefined bits {beyond}",
                                f"bits 0-{len(ACC1A_FIELDS) - 1} only")
    if bits[:6] != [0, 1, 2, 3, 4, 5]:
        raise Level1FormatError(path, line, f"prod_flag {prod_flag} lacks linear or angular "
                                "acceleration", "bits 0-5 set")
    names, vattrs = _header_variables(hdr)
    by_norm = {n.lower(): n for n in names}
    meanings = _prod_flag_meanings(vattrs)
    out = []
    for b in bits:
        field = ACC1A_FIELDS[b]
        hname = by_norm.get(field.lower())
        if hname is None:
            raise Level1FormatError(path, line, f"prod_flag bit {b} announces {field!r} but the "
                                    "header's variables lack it",
                                    f"a variable {field!r} in the header for every prod_flag bit set")
        meaning = meanings.get(b)
        if meaning is not None and _norm(meaning) != "notdefined":
            long_name = _norm((vattrs.get(hname) or {}).get("long_name", ""))
            if _norm(meaning) not in (_norm(field), _norm(hname)) and not (
                    _norm(meaning) and long_name.startswith(_norm(meaning))):
                raise Level1FormatError(path, line, f"prod_flag bit {b} means {meaning!r} in the "
                                        f"header, not {hname!r}",
                                        f"bit {b} = {field} (GRACE-FO ACC1A prod_flag)")
        out.append(hname)
    return out


def _acc_timefn(line):
    a, b, _ = line.split(None, 2)
    return int(a) + int(b) * 1e-6


class _Layout(NamedTuple):
    """What the first data row says about every row: the value columns and the constants."""

    prod_flag: str
    fields: list
    time_ref: str
    satellite: str


def _first_row_layout(f, name, hdr, nhead, data_off) -> _Layout | None:
    """The layout from the first non-blank data row (None for a file without rows).

    Its ``prod_flag`` announces the value columns (:func:`prod_flag_fields`), its ``qualflg``
    must be 8 characters of 0/1; ``time_ref`` and ``GRACEFO_id`` are constant in a file and
    taken from it.
    """
    f.seek(data_off)
    first = f.readline()
    while first and not first.strip():
        first = f.readline()
    if not first:
        return None
    toks = first.split()
    if len(toks) < 6:
        raise Level1FormatError(name, nhead + 1, f"{len(toks)} columns",
                                "at least 6 columns (" + " ".join(ACC1A_LEAD) + ")")
    prod_flag = toks[5].decode("ascii", errors="replace")
    fields = prod_flag_fields(prod_flag, hdr, name, nhead + 1)
    qual0 = toks[4].decode("ascii", errors="replace")
    if _bitstring_check(8)(qual0):
        raise Level1FormatError(name, nhead + 1, f"qualflg = {qual0!r}",
                                "8 characters of 0/1")
    return _Layout(prod_flag, fields, toks[2].decode("ascii", errors="replace"),
                   toks[3].decode("ascii", errors="replace"))


def _row_schema(layout: _Layout):
    """Column names, Arrow types, per-column checks and skipped columns of the data rows."""
    import pyarrow as pa

    prod_flag, fields = layout.prod_flag, layout.fields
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
    return names, types, checks, skip


def _check_prod_flag_constant(cols, prod_flag, f, name, data, slice_off, nhead) -> None:
    """Every row carries the first row's ``prod_flag`` (the error names the first that does not)."""
    pf = _uniques(cols["prod_flag"])
    if len(pf) > 1:
        badv = next(u for u in pf if u != prod_flag)
        idx = int(np.flatnonzero(_str_values(cols["prod_flag"]) == badv)[0])
        raise Level1FormatError(name, _line_of_row(f, data, slice_off, nhead, idx),
                                f"prod_flag = {badv!r} differs from the first row's",
                                f"{prod_flag} on every row")


def _qualflg_masks(cols, f, name, data, slice_off, nhead):
    """(drop, lrm) per row: a qualflg bit of :data:`ACC1A_DROP_BITS` set, bit 4 (LRM) set."""
    drop = _decimal_bits(cols["qualflg"], ACC1A_DROP_BITS, 8, name, "qualflg", f,
                         slice_off, nhead, data)
    lrm = _decimal_bits(cols["qualflg"], (ACC1A_LRM_BIT,), 8, name, "qualflg", f,
                        slice_off, nhead, data)
    return drop, lrm


def _normalised_receiver_time(intg, frac, name):
    """(intg, frac, n): ``rcvtime_frac`` outside [0, 1e6) carried into the seconds, n of them."""
    n_frac = 0
    if frac.size and (frac.min() < 0 or frac.max() >= 1_000_000):
        n_frac = int(np.sum((frac >= 1_000_000) | (frac < 0)))
    if n_frac:
        intg = intg + frac // 1_000_000
        frac = frac % 1_000_000
        log.warning("%s: %d time tags with rcvtime_frac outside [0, 1e6) normalised", name,
                    n_frac)
    return intg, frac, n_frac


def _rows_kept(key, drop, start, stop, name):
    """(sel, n_flag): the rows that pass qualflg and the window, and how many qualflg dropped.

    ``sel`` is None when every row is kept (the fast path: the parsed columns are used as
    they are, no copy), else the kept row indices in file order (the slow path).
    """
    n_flag = int(drop.sum())
    if n_flag:
        log.info("%s: %d epochs dropped for qualflg bits %s", name, n_flag, ACC1A_DROP_BITS)
    sel = None if not n_flag else np.flatnonzero(~drop)
    if start is not None or stop is not None:
        lo = -np.inf if start is None else round(float(start) * 1e6)
        hi = np.inf if stop is None else round(float(stop) * 1e6)
        inw = (key >= lo) & (key <= hi)
        if sel is None and not inw.all():
            sel = np.flatnonzero(inw)
        elif sel is not None:
            sel = sel[inw[sel]]
    return sel, n_flag


def _pick(v, index):
    """``v`` itself on the fast path (``index`` None), else ``v[index]``."""
    return v if index is None else v[index]


def _sorted_unique_rows(key, sel, cols, fields, name):
    """(sel, counts): ``sel`` extended to sort the epochs and drop duplicates (:func:`_sort_dedupe`).

    Still None (the fast path) when the kept rows are sorted and unique already.
    """
    order, counts = _sort_dedupe(_pick(key, sel), name,
                                 tuple(_pick(cols[c], sel) for c in fields[:6]))
    if order.size != (key.size if sel is None else sel.size) or counts["n_unsorted_repaired"]:
        sel = order if sel is None else sel[order]
    return sel, counts


def _acc_values(intg, frac, cols, fields, sel):
    """(t, lin, ang, extra) of the selected rows: receiver time, the accelerations, other fields."""
    # the same double as (key // 10**6) + (key % 10**6) * 1e-6, without integer division
    t = _pick(intg, sel).astype(np.float64) + _pick(frac, sel) * 1e-6
    lin = np.empty((t.size, 3))
    ang = np.empty((t.size, 3))
    for i, a in enumerate(AXES):
        lin[:, i] = _pick(cols[f"lin_accl_{a}"], sel)
        ang[:, i] = _pick(cols[f"ang_accl_{a}"], sel)
    extra = {c: _pick(cols[c], sel) for c in fields[6:]}
    return t, lin, ang, extra


def _empty_acc(name, hdr, time_ref, sat):
    return _acc_dataset(name, hdr, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), {},
                        np.zeros(0, bool), {}, time_ref, sat)


def _read_receiver_time(path, start=None, stop=None) -> xr.Dataset:
    """One ACC1A file in its own time scale (receiver time); ``start``/``stop`` in it too.

    The steps: the header and the layout (:func:`_first_row_layout`), the rows (all, or the
    window by bisection) parsed and checked, one ``prod_flag``, the qualflg masks, the
    receiver time normalised, the rows kept (qualflg, window), sorted and unique.
    """
    windowed = start is not None or stop is not None
    f, name = _open_source(path)
    with f:
        hdr, nhead, data_off = _read_header(f, name, "ACC1A")
        layout = _first_row_layout(f, name, hdr, nhead, data_off)
        if layout is None:
            _check_count(name, hdr, 0, windowed)
            return _empty_acc(name, hdr, "R", "")
        names, types, checks, skip = _row_schema(layout)
        data, slice_off = _data_slice(f, name, data_off, start, stop, _acc_timefn)
        cols = _parse_block(f, name, data, slice_off, nhead, names, types, checks, skip=skip)
        nrows = len(cols["rcvtime_intg"])
        _check_count(name, hdr, nrows, windowed)
        if nrows == 0:
            return _empty_acc(name, hdr, layout.time_ref, layout.satellite)
        _check_prod_flag_constant(cols, layout.prod_flag, f, name, data, slice_off, nhead)
        drop, lrm = _qualflg_masks(cols, f, name, data, slice_off, nhead)
    intg, frac, n_frac = _normalised_receiver_time(cols["rcvtime_intg"], cols["rcvtime_frac"], name)
    key = intg * 1_000_000 + frac
    sel, n_flag = _rows_kept(key, drop, start, stop, name)
    sel, counts = _sorted_unique_rows(key, sel, cols, layout.fields, name)
    t, lin, ang, extra = _acc_values(intg, frac, cols, layout.fields, sel)
    counts.update(n_flagged_dropped=n_flag, n_frac_normalised=n_frac, n_rows_read=nrows)
    return _acc_dataset(name, hdr, t, lin, ang, extra, _pick(lrm, sel), counts, layout.time_ref,
                        layout.satellite)


def _acc_dataset(name, hdr, t, lin, ang, extra, lrm, counts, time_ref, sat):
    gs, ge = _gaps(t, _GAP_S)
    ds = xr.Dataset(
        {"lin_acc": (("time", "axis"), lin, {"units": "m/s2", "long_name": "linear acceleration"}),
         "ang_acc": (("time", "axis"), ang, {"units": "rad/s2",
                                             "long_name": "angular acceleration"}),
         "large_range_mode": ("time", np.asarray(lrm, bool),
                              {"long_name": "ACC in large range mode (qualflg bit 4)"})},
        coords={"time": ("time", t, {"units": "s past 2000-01-01 12:00:00",
                                     "long_name": "receiver time (time_ref R)"}),
                "axis": ("axis", AXES)})
    for k, v in extra.items():
        ds[k] = ("time", v)
    ga = hdr.get("global_attributes") or {}
    ds.attrs.update({
        "frame": "AF", "product": "ACC1A", "satellite": sat or str(ga.get("platform", ""))[-1:],
        "time_ref": time_ref or "R", "source": str(name), "sampling_hz": ACC1A_SAMPLING_HZ,
        "n_flagged_dropped": 0, "n_duplicates_dropped": 0, "n_duplicates_conflicting": 0,
        "n_frac_normalised": 0, "n_unsorted_repaired": 0, "n_rows_read": 0,
        "n_large_range_mode": int(np.count_nonzero(lrm)),
        "gap_starts": gs, "gap_stops": ge, "gap_threshold_s": _GAP_S,
    })
    ds.attrs.update(counts)
    return ds


_ACC_COUNTS = ("n_flagged_dropped", "n_duplicates_dropped", "n_duplicates_conflicting",
               "n_frac_normalised", "n_unsorted_repaired", "n_rows_read", "n_large_range_mode")

_NO_CLOCK = "none (CLK1B absent)"


def _receiver_window(start, stop, clk):
    """The receiver-time window that holds GPS [start, stop] (0.5 s wider each side: the
    exact cut is made in GPS time after the conversion)."""
    from cmoffset.io.clk1b import gps_to_receiver

    lo = None if start is None else float(gps_to_receiver(np.array([float(start)]), clk)[0]) - 0.5
    hi = None if stop is None else float(gps_to_receiver(np.array([float(stop)]), clk)[0]) + 0.5
    return lo, hi


def _to_gps(ds, clk, start, stop):
    """ACC1A in receiver time -> GPS time by CLK1B, cut exactly to GPS [start, stop]."""
    from cmoffset.io.clk1b import receiver_to_gps

    if ds.attrs.get("time_ref", "R") != "R":
        raise Level1FormatError(ds.attrs.get("source", "ACC1A"), None,
                                f"time_ref {ds.attrs.get('time_ref')!r}: CLK1B converts receiver time",
                                "time_ref R")
    t_rcv = ds["time"].values
    t_gps = receiver_to_gps(t_rcv, clk) if t_rcv.size else t_rcv.copy()
    eps = t_gps - t_rcv
    out = ds.assign_coords(time=("time", t_gps, {"units": "s past 2000-01-01 12:00:00 (GPS)",
                                                 "long_name": "GPS time (receiver time + CLK1B eps_time)"}))
    if start is not None or stop is not None:
        lo = -np.inf if start is None else float(start)
        hi = np.inf if stop is None else float(stop)
        keep = (t_gps >= lo) & (t_gps <= hi)
        if not keep.all():
            out = out.isel(time=np.flatnonzero(keep))
            eps = eps[keep]
    gs, ge = _gaps(out["time"].values, _GAP_S)
    out.attrs.update({"time_ref": "G", "time_conversion": "CLK1B eps_time",
                      "eps_time_mean_s": float(eps.mean()) if eps.size else float("nan"),
                      "eps_time_min_s": float(eps.min()) if eps.size else float("nan"),
                      "eps_time_max_s": float(eps.max()) if eps.size else float("nan"),
                      "clk1b_source": str(clk.attrs.get("source", "")),
                      "n_large_range_mode": int(out["large_range_mode"].values.sum()),
                      "gap_starts": gs, "gap_stops": ge})
    return out


def _warn_receiver_time(what):
    log.warning("%s: no CLK1B given: ACC1A times stay in receiver time (time_ref R), tens of ms "
                "off GPS time", what)


def _clock(clk1b):
    from cmoffset.io.clk1b import read_clk1b_files

    if clk1b is None or isinstance(clk1b, xr.Dataset):
        return clk1b
    paths = [clk1b] if isinstance(clk1b, (str, bytes)) or hasattr(clk1b, "__fspath__") else list(clk1b)
    return read_clk1b_files(paths) if paths else None


def read_acc1a(path, start=None, stop=None, clk1b=None) -> xr.Dataset:
    """Read one ACC1A file (plain path or ``"archive.tgz::member"``) into a Dataset.

    Returns coords ``time`` (sorted, unique, s past J2000) and ``axis``; ``lin_acc(time,
    axis)`` [m/s2], ``ang_acc(time, axis)`` [rad/s2] in AF, ``large_range_mode(time)``
    (qualflg bit 4), plus every further field that ``prod_flag`` announces (e.g.
    ``icu_blk_nr``), named as the header's ``variables`` name them (:func:`prod_flag_fields`).
    Every row must carry the same ``prod_flag``; ``qualflg`` must be 8 characters of 0/1;
    ``time_ref`` and ``GRACEFO_id`` are taken from the first row (constant within a file).

    Time: ``rcvtime_intg + rcvtime_frac * 1e-6`` is receiver time. With ``clk1b`` it is
    converted to GPS time (:func:`cmoffset.io.clk1b.receiver_to_gps`; attrs ``time_ref: G``,
    ``time_conversion: CLK1B eps_time``, ``eps_time_mean_s``/``_min_s``/``_max_s``,
    ``clk1b_source``) and ``start``/``stop`` are GPS. Without it times stay receiver time
    (``time_ref: R``, ``time_conversion: none (CLK1B absent)``, a warning is logged) and
    ``start``/``stop`` are receiver time.

    Repairs (counted in ``attrs``, logged): epochs with qualflg bit 0, 1 or 6 dropped
    (``n_flagged_dropped``, :data:`ACC1A_DROP_BITS`); ``rcvtime_frac >= 1e6`` carried into the
    seconds (``n_frac_normalised``); unsorted rows sorted (``n_unsorted_repaired``); duplicate
    epochs dropped (``n_duplicates_dropped``); gaps > 0.2 s listed in
    ``gap_starts``/``gap_stops``; ``n_large_range_mode`` samples in LRM. ``start``/``stop``
    select ``start <= time <= stop`` by bisection; then ``num_records`` is not checked.

    Parameters
    ----------
    path : str or Path
        A plain file or ``"<archive.tgz>::<member>"``.
    start, stop : float, optional
        Seconds past J2000 (GPS with ``clk1b``, else receiver time): only ``start <= time
        <= stop`` is read (by bisection).
    clk1b : xarray.Dataset, str, Path or list of them, optional
        CLK1B (:func:`cmoffset.io.clk1b.read_clk1b_files`) or its files.

    Returns
    -------
    xarray.Dataset
        ``lin_acc``, ``ang_acc`` (time, axis) in AF [m/s², rad/s²]; repairs counted in ``attrs``.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        The file breaks the format: the error names the file, the line and what was expected.
    cmoffset.io.clk1b.ClockCoverageError
        CLK1B does not cover the epochs (beyond its extrapolation limit).
    cmoffset.errors.MissingDataError
        The archive has no such member.
    FileNotFoundError
        No such file.
    """
    clk = _clock(clk1b)
    if clk is None:
        _warn_receiver_time(path)
        ds = _read_receiver_time(path, start, stop)
        ds.attrs["time_conversion"] = _NO_CLOCK
        return ds
    return _to_gps(_read_receiver_time(path, *_receiver_window(start, stop, clk)), clk, start, stop)


def read_acc1a_files(paths, start=None, stop=None, clk1b=None) -> xr.Dataset:
    """Several ACC1A files (e.g. consecutive days) as one Dataset; counts are summed and
    duplicates across file boundaries dropped (added to ``n_duplicates_dropped``).

    Parameters
    ----------
    paths : iterable of str or Path
        Files as :func:`read_acc1a` takes them.
    start, stop : float, optional
        Seconds past J2000: GPS with ``clk1b``, else receiver time.
    clk1b : xarray.Dataset, str, Path or list of them, optional
        CLK1B of the same days (a Dataset or its files): times converted to GPS. Without it
        one warning is logged and times stay receiver time.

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
    cmoffset.io.clk1b.ClockCoverageError
        As :func:`read_acc1a`.
    """
    paths = list(paths)
    clk = _clock(clk1b)
    if clk is None:
        _warn_receiver_time("+".join(str(p) for p in paths))
        ds = _concat_files(_read_receiver_time, paths, start, stop, _GAP_S, _ACC_COUNTS)
        ds.attrs["time_conversion"] = _NO_CLOCK
        return ds
    lo, hi = _receiver_window(start, stop, clk)
    ds = _concat_files(_read_receiver_time, paths, lo, hi, _GAP_S, _ACC_COUNTS)
    return _to_gps(ds, clk, start, stop)
