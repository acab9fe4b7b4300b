"""Atomic file writes: write a part file in the target's directory, then rename it over the
target, so that a reader (or a resumed run) never sees a half-written file.

The one home of atomic writing in the package: the part file and its move over the target
(:func:`part_file`, :func:`replacing`, for a writer of its own such as a streamed download),
bytes and text (:func:`write_bytes_atomic`, :func:`write_text_atomic`), CSV tables
(:func:`write_csv_atomic`), JSON (:func:`write_json_atomic`), netCDF
(:func:`write_netcdf_atomic`), matplotlib figures (:func:`write_figure_atomic`) and copies
(:func:`copy_file_atomic`).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np


def part_file(dest) -> Path:
    """A new, empty, uniquely named ``<dest>.<random>.part`` beside ``dest``.

    Its mode follows the umask (as an ordinary new file's would), not mkstemp's 0600.

    Parameters
    ----------
    dest : str or Path
        The target; its directory is created when missing.

    Returns
    -------
    Path
        The part file (empty).
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=dest.parent, prefix=dest.name + ".", suffix=".part")
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(name, 0o666 & ~umask)
    return Path(name)


@contextmanager
def replacing(path):
    """A new part file beside ``path`` (:func:`part_file`), moved over ``path`` when the block ends.

    The block writes the part file (and may check it); when it ends without an exception the part
    file is renamed over ``path`` (``os.replace``, atomic on one file system). The part file is
    removed in any case: on an exception ``path`` is left as it was.

    Parameters
    ----------
    path : str or Path
        The target; its directory is created when missing.

    Yields
    ------
    Path
        The part file (empty) to write.
    """
    path = Path(path)
    part = part_file(path)
    try:
        yield part
        os.replace(part, path)
    finally:
        part.unlink(missing_ok=True)


def write_bytes_atomic(path, chunks) -> Path:
    """Write an iterable of bytes to ``path`` atomically.

    Parameters
    ----------
    path : str or Path
        Target file; its directory is created when missing.
    chunks : iterable of bytes
        The file's content, in order.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    with replacing(path) as part, open(part, "wb") as f:
        for c in chunks:
            f.write(c)
    return path


def write_text_atomic(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` (encoded with ``encoding``) to ``path`` atomically; returns ``path``.

    Parameters
    ----------
    path : str or Path
    text : str
    encoding : str

    Returns
    -------
    Path
        ``path``.
    """
    return write_bytes_atomic(path, [text.encode(encoding)])


def write_csv_atomic(path, df, head: str = "", **to_csv) -> Path:
    """Write a table as CSV (no index unless asked) to ``path`` atomically, after a text ``head``.

    Parameters
    ----------
    path : str or Path
        Target file.
    df : pandas.DataFrame
        The table.
    head : str, optional
        Text written before the table (e.g. comment lines, each ending in a newline).
    **to_csv
        Passed on to ``DataFrame.to_csv`` (e.g. ``float_format``); ``index`` defaults to False.

    Returns
    -------
    Path
        ``path``.
    """
    to_csv.setdefault("index", False)
    return write_text_atomic(path, head + df.to_csv(**to_csv))


def copy_file_atomic(src, dst) -> Path:
    """Copy the content of ``src`` to ``dst`` atomically (``shutil.copyfile`` to a part file).

    Parameters
    ----------
    src : str or Path
        The file copied.
    dst : str or Path
        Target file.

    Returns
    -------
    Path
        ``dst``.
    """
    dst = Path(dst)
    with replacing(dst) as part:
        shutil.copyfile(src, part)
    return dst


def jsonable(obj):
    """numpy scalars/arrays to Python, NaN/inf to None (JSON has no NaN).

    Parameters
    ----------
    obj : object

    Returns
    -------
    object
        Dicts (string keys), lists, numbers, strings, bools and None.
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def write_json_atomic(path, obj, indent: int = 2) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically.

    Parameters
    ----------
    path : str or Path
        Target file.
    obj : object
        Dicts, lists, numbers, strings, numpy scalars and arrays (see :func:`jsonable`);
        NaN and inf are written as ``null`` (JSON has no NaN).
    indent : int
        Indentation of the JSON text.

    Returns
    -------
    Path
        ``path``.
    """
    return write_text_atomic(path, json.dumps(jsonable(obj), indent=indent, allow_nan=False) + "\n")


def netcdf_attrs(attrs: dict) -> dict:
    """Attributes netCDF can hold: numbers, strings and 1-D numeric sequences.

    Dicts and mixed lists become JSON text, booleans 0/1, None the empty string.

    Parameters
    ----------
    attrs : dict

    Returns
    -------
    dict
        A new dict.
    """
    clean = {}
    for k, v in attrs.items():
        if isinstance(v, bool) or isinstance(v, np.bool_):
            clean[k] = int(v)
        elif v is None:
            clean[k] = ""
        elif isinstance(v, dict) or (isinstance(v, (list, tuple))
                                     and not all(isinstance(i, (int, float)) and not isinstance(i, bool)
                                                 for i in v)):
            clean[k] = json.dumps(jsonable(v))
        else:
            clean[k] = v
    return clean


def write_netcdf_atomic(ds, path) -> Path:
    """Write an xarray Dataset as netCDF-4 (h5netcdf engine) to ``path`` atomically.

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset; its global and per-variable attributes are made netCDF-safe
        (:func:`netcdf_attrs`) on a copy, ``ds`` itself is not changed.
    path : str or Path
        Target file.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    clean = ds.copy()
    clean.attrs = netcdf_attrs(clean.attrs)
    for var in clean.variables.values():
        var.attrs = netcdf_attrs(var.attrs)
    with replacing(path) as part:
        clean.to_netcdf(part, engine="h5netcdf")
    return path


def write_figure_atomic(fig, stem, formats=("png", "pdf"), close: bool = True,
                        bbox_inches: str | None = "tight", dpi: float | None = None) -> list[Path]:
    """Save a matplotlib figure as ``<stem>.<ext>`` for each format, each atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : str or Path
        Target path without suffix.
    formats : sequence of str
        File formats (matplotlib's names: ``png``, ``pdf``, ``svg`` ...).
    close : bool
        Close the figure afterwards (frees its memory in long runs).
    bbox_inches : str or None
        matplotlib's ``bbox_inches``: ``"tight"`` crops to what is drawn (a second draw of the
        figure per file); None keeps the figure's size, for a figure with a layout engine.
    dpi : float, optional
        matplotlib's ``dpi`` (default None: ``savefig.dpi``, the figure's own).

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.
    """
    stem = Path(stem)
    out = []
    for ext in formats:
        path = stem.with_name(f"{stem.name}.{ext}")
        with replacing(path) as part:
            fig.savefig(part, format=ext, bbox_inches=bbox_inches, dpi=dpi)
        out.append(path)
    if close:
        import matplotlib.pyplot as plt

        plt.close(fig)
    return out
