"""One event of the events index (``results/events/index.csv``), as the per-event steps read it.

The csv module, not pandas: the fetch step needs one row, and pandas' import is 0.4 s of it.
"""

from __future__ import annotations

import csv
import json

from cmoffset.errors import CmoffsetError


def event_row(index_csv, event_id: str) -> dict:
    """One event of the events index (results/events/index.csv).

    Parameters
    ----------
    index_csv : str or Path
        The events index.
    event_id : str
        The event id.

    Returns
    -------
    dict
        The row (its first match) as strings, ``start_gps`` and ``stop_gps`` as floats,
        ``brackets`` parsed (list of [start, stop] GPS s).

    Raises
    ------
    cmoffset.errors.CmoffsetError
        No such event in the index.
    """
    with open(index_csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    row = next((r for r in rows if r["event_id"] == event_id), None)
    if row is None:
        raise CmoffsetError(f"{index_csv}: no event '{event_id}' (have: {', '.join(r['event_id'] for r in rows)})")
    row = dict(row)
    for key in ("start_gps", "stop_gps"):
        row[key] = float(row[key])
    row["brackets"] = json.loads(row["brackets"])
    return row


def logged_manoeuvres(index_csv, event_id: str) -> list[dict]:
    """The sub-manoeuvres the operators' log names for an event (the index's ``manoeuvres``).

    Parameters
    ----------
    index_csv : str or Path
        The events index.
    event_id : str
        The event id.

    Returns
    -------
    list of dict
        ``kind``, ``start_gps`` (None where the log gives no time), ``line``
        (:func:`cmoffset.io.sce.sce_events`); empty where the index has none (a hand-made index).

    Raises
    ------
    cmoffset.errors.CmoffsetError
        No such event in the index, or its ``manoeuvres`` are not JSON.
    """
    row = event_row(index_csv, event_id)
    try:
        return json.loads(row["manoeuvres"]) if row.get("manoeuvres") else []
    except ValueError as exc:
        raise CmoffsetError(f"{index_csv}: event {event_id!r}: manoeuvres are not JSON ({exc})") from exc
