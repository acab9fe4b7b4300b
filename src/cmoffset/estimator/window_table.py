"""windows.csv: the sub-manoeuvre windows of an event as a table, its columns, writer and reader.

Apart from the detector (:mod:`cmoffset.estimator.windows`) so that what reads the table (the
notebooks, the aggregate) does not depend on how the windows were found.
"""

from __future__ import annotations

import pandas as pd

#: windows.csv: ``kind`` the manoeuvre (by the torquer, the log or the response: ``kind_from``),
#: ``response_axis`` the rotation the ACC shows most (roll | pitch | yaw), ``axis`` its AF axis,
#: ``start``, ``stop`` (GPS s), ``score`` (lock-in SNR), ``kind_from`` (mag1b | sce | acc),
#: ``found_by`` (the record that placed it: acc, the blind scan of the ACC; sce, the ACC searched at the
#: log's time; mag1b, a torquer burst, its half-cycles from the currents and its phase from the ACC)
COLUMNS = ["kind", "response_axis", "axis", "start", "stop", "score", "kind_from", "found_by"]
#: the columns of a windows.csv written before ``response_axis``, ``kind_from`` and ``found_by``
LEGACY_COLUMNS = ["kind", "axis", "start", "stop", "score"]


#: the first line of windows.csv: the time scale of its time columns
CSV_NOTE = ("# start, stop: GPS time, seconds past 2000-01-01 12:00:00 GPS (J2000; not UTC); "
            "kind roll|pitch|yaw the manoeuvre (from kind_from: mag1b torquer, sce log or acc response), "
            "response_axis the rotation the ACC shows most, axis its AF axis, score: detection strength, "
            "found_by: the record that placed it (acc blind scan|sce log time|mag1b torquer burst)")


def write_windows_csv(path, windows: pd.DataFrame):
    """windows.csv, atomically: the note :data:`CSV_NOTE` (its time scale), then :data:`COLUMNS`.

    Parameters
    ----------
    path : str or Path
    windows : pandas.DataFrame
        The sub-manoeuvres (:func:`detect_windows`); a table without the newer columns is
        completed as :func:`read_windows_csv` completes an older file.

    Returns
    -------
    Path
    """
    from cmoffset.atomic import write_csv_atomic

    return write_csv_atomic(path, with_window_columns(windows), head=CSV_NOTE + "\n")


def with_window_columns(windows) -> pd.DataFrame:
    """The windows with every column of :data:`COLUMNS`, in that order.

    A table from before ``response_axis``, ``kind_from`` and ``found_by`` (:data:`LEGACY_COLUMNS`)
    had its kind from the response and its edges from the ACC: ``response_axis`` is its
    ``kind``, ``kind_from`` and ``found_by`` are ``acc``.

    Parameters
    ----------
    windows : pandas.DataFrame or None
        Windows (at least ``start``, ``stop``).

    Returns
    -------
    pandas.DataFrame
        A new table, columns :data:`COLUMNS` (and any others after them).
    """
    df = pd.DataFrame(columns=COLUMNS) if windows is None else pd.DataFrame(windows).copy()
    if "kind" not in df:
        df["kind"] = ""
    if "response_axis" not in df:
        df["response_axis"] = df["kind"]
    for col, fill in (("kind_from", "acc"), ("found_by", "acc"), ("axis", ""), ("score", float("nan"))):
        if col not in df:
            df[col] = fill
    return df[COLUMNS + [c for c in df.columns if c not in COLUMNS]]


def read_windows_csv(path) -> pd.DataFrame:
    """windows.csv as a DataFrame (its ``#`` note line skipped; a file without it reads the same).

    An older file without ``response_axis``, ``kind_from`` and ``found_by`` reads with them
    filled (:func:`with_window_columns`).

    Parameters
    ----------
    path : str or Path
        The file (:func:`write_windows_csv`).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS` (start, stop in GPS s).
    """
    return with_window_columns(pd.read_csv(path, comment="#"))
