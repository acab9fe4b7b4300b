"""What every GRACE-FO RL04 ASCII Level-1 reader shares (docs/formats.md): names of files and
archives, sources (plain file or ``archive.tgz::member``), the YAML header, windowed reads by
bisection, block parsing, sorting, duplicates and gaps.

Products: ACC1A (10 Hz accelerometer, AF), SCA1B (1 Hz star camera quaternions, SRF ->
inertial), MAG1B (2 Hz magnetometer and torquer currents, optional) and the daily tgz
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
  dropped (ACC1A qualflg bits 0, 1 and 6, as the flight header defines them), ``rcvtime_frac >= 1e6`` carried into the integer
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

The writers (used by the simulated mission and by tests) are in :mod:`cmoffset.simulate.level1`.

Needs ``pyarrow`` at run time (the fast C parser).
"""


from __future__ import annotations

import datetime as _dt
import io as _io
import logging
import re
import tarfile
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from cmoffset.atomic import write_bytes_atomic
from cmoffset.errors import Level1FormatError, MissingDataError

log = logging.getLogger("cmoffset.io")

END_OF_HEADER = "# End of YAML header"
AXES = ["x", "y", "z"]
QUAT = ["w", "x", "y", "z"]
TORQUERS = ["1A", "2A", "1B", "2B", "3A", "3B"]

_WINDOW_MARGIN_S = 2.0
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available
_BISECT_STOP_BYTES = 1 << 16
_P10_I = 10 ** np.arange(19, dtype=np.int64)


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
    """Member name of a daily product, e.g. ``ACC1A_2018-06-06_C_04.txt`` (RL04).

    Parameters
    ----------
    product : str
        ``ACC1A``, ``SCA1B`` or ``MAG1B``.
    day : datetime.date, datetime.datetime or str
        The day (ISO string: its first 10 characters).
    satellite : str
        ``C`` or ``D``.

    Returns
    -------
    str
    """
    return f"{product}_{_as_date(day):%Y-%m-%d}_{satellite}_04.txt"


def archive_relpath(level: str, day) -> str:
    """Path of a daily archive below the archive root (ISDC tree, docs/formats.md).

    Parameters
    ----------
    level : str
        ``"1A"`` (holds ACC1A) or ``"1B"`` (holds SCA1B, MAG1B).
    day : datetime.date, datetime.datetime or str

    Returns
    -------
    str
        ``Level-<level>/JPL/INSTRUMENT/RL04/YYYY/gracefo_<level>_YYYY-MM-DD_RL04.ascii.noLRI.tgz``.

    Raises
    ------
    ValueError
        Another level.
    """
    level = str(level).upper().replace("LEVEL-", "")
    if level not in ("1A", "1B"):
        raise ValueError(f"level must be '1A' or '1B', got {level!r}")
    d = _as_date(day)
    return (f"Level-{level}/JPL/INSTRUMENT/RL04/{d:%Y}/"
            f"gracefo_{level}_{d:%Y-%m-%d}_RL04.ascii.noLRI.tgz")


# ----------------------------------------------------------------------------------------
# archives
# ----------------------------------------------------------------------------------------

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
    members = [x for x in members if is_data_member(x.name)]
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


def is_data_member(name) -> bool:
    """Whether an archive member is a Level-1 data file: not a macOS AppleDouble entry
    (``._*``, metadata written by a re-pack on a Mac) and not a ``.rpt`` processing report
    (the real daily archives hold one beside every ``.txt``).

    Parameters
    ----------
    name : str
        The member name (any leading directories are ignored).

    Returns
    -------
    bool
    """
    base = Path(str(name)).name
    return bool(base) and not base.startswith("._") and not base.lower().endswith(".rpt")


def extract_members(tgz_path, names, dest_dir) -> dict:
    """Extract the named members of a daily archive into ``dest_dir`` (atomically each).

    Nothing half-written is left behind. AppleDouble ``._*`` entries are never matched and
    ``.rpt`` reports never extracted (:func:`is_data_member`).

    Parameters
    ----------
    tgz_path : str or Path
    names : iterable of str
        Member names (a member is also found by its base name when that is unique).
    dest_dir : str or Path

    Returns
    -------
    dict
        ``{name: Path}`` of the extracted files.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        A corrupt archive or member.
    cmoffset.errors.MissingDataError
        A member is absent, or a name is not a data member (``.rpt``, ``._*``).
    """
    dest_dir = Path(dest_dir)
    out = {}
    names = list(names)
    refused = [n for n in names if not is_data_member(n)]
    if refused:
        raise MissingDataError(f"{tgz_path}: {refused} are not Level-1 data members (a '.rpt' is "
                               "a processing report, a '._*' entry macOS AppleDouble metadata)")
    with _open_tar(tgz_path) as tar:
        members = {n: _find_member(tar, tgz_path, n) for n in names}
        for n, m in members.items():
            try:
                data = tar.extractfile(m).read()
            except (tarfile.TarError, OSError, EOFError) as exc:
                raise Level1FormatError(tgz_path, None, f"corrupt member {n!r} ({exc})",
                                        "a complete gzip-compressed tar archive") from exc
            out[n] = write_bytes_atomic(dest_dir / Path(m.name).name, [data])
    return out



SIMULATED_MARK = "simulated_by"
SIMULATED_TEXT = "cmoffset simulated mission (not GRACE-FO measurements)"


def marked_simulated(path, max_bytes: int = 1 << 16) -> bool:
    """True when a Level-1 file's YAML header carries the simulator's mark (:data:`SIMULATED_MARK`).

    Reads the header only (up to ``# End of YAML header`` or ``max_bytes``).

    Parameters
    ----------
    path : str or Path
        A plain file.
    max_bytes : int

    Returns
    -------
    bool
    """
    with open(path, "rb") as fh:
        head = fh.read(max_bytes)
    end = head.find(END_OF_HEADER.encode())
    head = head if end < 0 else head[:end]
    return f"\n    {SIMULATED_MARK}:".encode() in head



# ----------------------------------------------------------------------------------------
# which product a file is: its header's title, its name
# ----------------------------------------------------------------------------------------

#: words of a GRACE-FO header ``title`` -> the instrument part of the product name, first
#: match wins (the real RL04 titles: "GRACE-FO Level-1A Accelerometer Data", "... Level-1B
#: Transformed Accelerometer Data" (ACT1B), "... Star Camera Data", "... Magnetometer and
#: Torque Rod Data", "... Thruster Data", "... Clock Offset Data" (CLK1B), "... Clock Data"
#: (TIM1B, the OBC -> receiver time mapping))
TITLE_INSTRUMENTS = (
    ("transformed accelerometer", "ACT"),
    ("accelerometer", "ACC"),
    ("star camera", "SCA"),
    ("magnetometer", "MAG"),
    ("thruster", "THR"),
    ("clock offset", "CLK"),
    ("obc to receiver", "TIM"),
    ("clock", "TIM"),
)
_PRODUCT_NAME = re.compile(r"^([A-Z]{3}1[AB])_\d{4}-\d{2}-\d{2}_[A-Z]_\d{2}\.")
_TITLE_LEVEL = re.compile(r"level[- ]?(1[ab])\b", re.IGNORECASE)


def header_product(hdr) -> str | None:
    """The product a Level-1 header says it holds, from its ``global_attributes.title`` (and
    ``processing_level`` where the title gives no level), e.g. ``THR1B``.

    Parameters
    ----------
    hdr : dict
        The header mapping (the YAML's ``header``).

    Returns
    -------
    str or None
        ``<instrument><level>`` (:data:`TITLE_INSTRUMENTS`), or None when the header has no
        title, or one that names no instrument of that table.
    """
    ga = (hdr or {}).get("global_attributes") if isinstance(hdr, dict) else None
    title = str((ga or {}).get("title") or "") if isinstance(ga, dict) else ""
    low = title.lower()
    instrument = next((code for words, code in TITLE_INSTRUMENTS if words in low), None)
    if instrument is None:
        return None
    m = _TITLE_LEVEL.search(title)
    level = m.group(1).upper() if m else str((ga or {}).get("processing_level") or "").upper()
    return f"{instrument}{level}" if level in ("1A", "1B") else None


def filename_product(path) -> str | None:
    """The product a Level-1 file's name gives, e.g. ``THR1B`` for
    ``THR1B_2023-06-01_C_04.txt`` (the member's name for ``archive.tgz::member``).

    Parameters
    ----------
    path : str or Path
        A file, or ``"<archive.tgz>::<member>"``.

    Returns
    -------
    str or None
        The product, or None for a name not in the mission's
        ``<PRODUCT>_<YYYY-MM-DD>_<satellite>_<release>.`` pattern.
    """
    base = Path(str(path).split("::")[-1]).name
    m = _PRODUCT_NAME.match(base)
    return m.group(1) if m else None


def check_product(name, hdr, expected: str) -> None:
    """Refuse a Level-1 file that is another product than the reader reads.

    The header's title decides where it names a product (:func:`header_product`); else the
    file name (:func:`filename_product`); a file that names none is read as it is. Called by
    every reader on the header alone, before any column is parsed.

    Parameters
    ----------
    name : str or Path
        The file as the messages name it (``archive.tgz::member`` for a member).
    hdr : dict
        Its header mapping.
    expected : str
        The product the reader reads, e.g. ``ACC1A``.

    Returns
    -------
    None

    Raises
    ------
    cmoffset.errors.Level1FormatError
        ``<file>: this is a THR1B file, ACC1A expected (...)`` (``an`` before a vowel), saying whether the header's
        title or the file name told.
    """
    found, told = header_product(hdr), None
    if found is not None:
        title = str(((hdr.get("global_attributes") or {}).get("title")) or "")
        told = f"the header's title is {title!r}"
        by_name = filename_product(name)
        if by_name is not None and by_name != found:
            log.warning("%s: the file name says %s, its header's title %r says %s; read as %s",
                        name, by_name, title, found, found)
    else:
        found = filename_product(name)
        told = "by its file name; the header names no product"
    if found is not None and found != expected:
        article = "an" if found[:1] in "AEIOU" else "a"
        raise Level1FormatError(name, None, f"this is {article} {found} file, {expected} expected "
                                f"({told})")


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


def _read_header(f, name, product=None):
    """Parse the YAML header; return (header dict, number of header lines, data offset).

    With ``product`` (e.g. ``ACC1A``) the header's title and the file name are checked
    against it first (:func:`check_product`), before ``num_records`` and any column."""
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
    if product is not None:
        check_product(name, hdr, product)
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


def _separator_layout(data, names):
    """Column names for a single-blank CSV parse of rows whose fields are separated by runs
    of blanks of the same length on every row (the flight layout: ``738849600  7739  R  C
    00000000   0000...111111  -1.06e-05 ...``): each extra blank of a run is an empty
    column, named ``_sep<i>``, which the parser skips. Derived from the first data row;
    ``None`` when that row is not of that kind (leading blanks, tabs, a different count)."""
    raw = _as_bytes(data[:4096] if len(data) > 4096 else data)
    for line in raw.split(b"\n"):
        line = line.rstrip(b"\r")
        if line.strip():
            break
    else:
        return None
    if b"\t" in line or line[:1] == b" ":
        return None
    parts = line.split(b" ")
    out, k = [], 0
    for i, tok in enumerate(parts):
        if tok:
            if k >= len(names):
                return None
            out.append(names[k])
            k += 1
        else:
            out.append(f"_sep{i}")
    return out if k == len(names) else None


def _collapse_blanks(data):
    """The block with every run of blanks/tabs made one blank and blanks at line ends removed
    (a C-speed regex pass; the rows' content is unchanged)."""
    import re

    b = re.sub(rb"[ \t]+", b" ", _as_bytes(data))
    return re.sub(rb" ?(\r?\n) ?", b"\n", b).lstrip(b" ")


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
    include = [c for c in names if c not in skip]
    layout = _separator_layout(data, names)
    table, bad = None, None
    # 1. single-blank CSV parse; runs of blanks of constant length per column become skipped
    #    empty columns (the flight layout); 2. else the blanks collapsed first; 3. else a
    #    line-exact error, or the whitespace-tolerant parser
    for attempt in ("layout", "collapsed"):
        try:
            if attempt == "layout":
                if layout is None:
                    continue
                ltypes = dict(types, **{c: pa.string() for c in layout if c not in types})
                table = _pyarrow_table(data, layout, ltypes, include)
            else:
                table = _pyarrow_table(_collapse_blanks(data), names, types, include)
                log.info("%s: field separators differ between rows; runs of blanks collapsed", name)
            bad = None
            break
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



def _concat_files(read_one, paths, start, stop, max_step_s, count_keys, dim="time"):
    parts = [read_one(p, start=start, stop=stop) for p in paths]
    if not parts:
        raise ValueError("no files given")
    parts = [p for p in parts if p.sizes[dim]] or parts[:1]
    ds = xr.concat(parts, dim=dim, data_vars="all", combine_attrs="drop_conflicts") \
        if len(parts) > 1 else parts[0].copy()
    t = ds[dim].values
    key = np.rint(t * 1e6).astype(np.int64)
    idx, counts = _sort_dedupe(key, "+".join(str(p) for p in paths))
    if idx.size != t.size or counts["n_unsorted_repaired"]:
        ds = ds.isel({dim: idx})
    attrs = dict(parts[0].attrs)
    for k in count_keys:
        attrs[k] = int(sum(int(p.attrs.get(k, 0)) for p in parts)) + int(counts.get(k, 0))
    attrs["source"] = ";".join(str(p.attrs.get("source", "")) for p in parts)
    gs, ge = _gaps(ds[dim].values, max_step_s)
    attrs["gap_starts"], attrs["gap_stops"] = gs, ge
    ds.attrs = attrs
    return ds



def _float_timefn(line):
    return float(line.split(None, 1)[0])


def _named_table(path, start, stop, required, int_cols=(), str_cols=(), product=None):
    import pyarrow as pa

    f, name = _open_source(path)
    with f:
        hdr, nhead, data_off = _read_header(f, name, product)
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




def read_level1_table(path, product=None):
    """Any RL04 ASCII Level-1 file as a table, its columns named by the header's ``variables``.

    Columns whose header ``units`` are ``char`` and flag columns (``qualflg`` and others
    carrying ``flag_masks``) are kept as text, the others read as numbers. ``num_records`` is
    checked against the rows (a truncated file is refused); a product with ``num_records: 0``
    and no rows gives an empty table.

    Parameters
    ----------
    path : str or Path
        A plain file or ``"<archive.tgz>::<member>"``.
    product : str, optional
        The product the file must be (e.g. ``ACT1B``; :func:`check_product`); default any.

    Returns
    -------
    dict
        The header (its ``header`` mapping).
    pandas.DataFrame
        One column per header variable, one row per data row.

    Raises
    ------
    cmoffset.errors.Level1FormatError
        The file breaks the format (another product than ``product``, no header variables,
        truncated, a bad row: named by line).
    FileNotFoundError
        No such file.
    """
    import pandas as pd
    import pyarrow as pa

    f, name = _open_source(path)
    with f:
        hdr, nhead, data_off = _read_header(f, name, product)
        names, vattrs = _header_variables(hdr)
        if not names:
            raise Level1FormatError(name, 1, "header has no variables", "header.variables: [...]")
        text = [c for c in names if str((vattrs.get(c) or {}).get("units", "")) == "char"
                or "flag_masks" in (vattrs.get(c) or {}) or c == "qualflg"]
        types = {c: pa.string() if c in text else pa.float64() for c in names}
        checks = [(c, None if c in text else "float") for c in names]
        data, slice_off = _data_slice(f, name, data_off, None, None, _float_timefn)
        cols = _parse_block(f, name, data, slice_off, nhead, names, types, checks)
        nrows = len(cols[names[0]])
        _check_count(name, hdr, nrows, False)
    return hdr, pd.DataFrame({c: (_str_values(v) if c in text else np.asarray(v, float))
                              for c, v in cols.items()})
