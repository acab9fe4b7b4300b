"""The run's verdict on the terminal: what became of the events the log gave.

At the end of every Snakemake run (the Snakefile's ``onsuccess``/``onerror``, ``workflow/rules/
common.smk``) and on demand (``python -m cmoffset.steps.cli verdict``): the CoM calibration
events the operators' log gives between ``start`` and ``end`` (``results/events/index.csv``),
how many had their data (``events/<id>/inputs.json``), how many were solved (``events.csv``,
else each event's ``estimate.json``), every failed event with the first reason it gives, the
days that were missing, and where the report is. A run that reached the aggregate and solved no
event fails (exit status 1), with one line that says why.

Every line starts with ``cmoffset:``; nothing here writes a file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

#: event statuses that count as solved (a degraded accelerometer's events are solved, and flagged)
SOLVED = ("ok", "degraded")
#: at most this many failed events are listed one a line; the others are counted
MAX_FAILED_LINES = 10
#: at most this many missing days are listed
MAX_DAYS_LISTED = 20


@dataclass
class Verdict:
    """What became of a run's events (:func:`run_verdict`).

    Parameters
    ----------
    n_events : int
        Events the log gave (``events/index.csv``); -1 without an index.
    n_with_data : int
        Events whose inputs were all found (``inputs.json`` status ``ok``).
    n_solved : int
        Events with status ok or degraded.
    failed : list of tuple
        ``(event_id, status, first reason)`` of every other event.
    missing_days : list of str
        The UTC days some event needed and the source did not have (ISO, sorted).
    report : str
        The report's path, or "" when there is none.
    lines : list of str
        The verdict as printed.
    why_failed : str
        Why the run fails ("" when it does not): no event solved.
    """

    n_events: int
    n_with_data: int
    n_solved: int
    failed: list = field(default_factory=list)
    missing_days: list = field(default_factory=list)
    report: str = ""
    lines: list = field(default_factory=list)
    why_failed: str = ""


def _json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def first_reason(reason) -> str:
    """The first reason of an event's ``reason`` (up to its first ``; ``), at most 160 characters.

    Parameters
    ----------
    reason : str or None
        The reason as events.csv or estimate.json records it.

    Returns
    -------
    str
        The first clause, or "" for none.
    """
    text = "" if reason is None or (isinstance(reason, float) and reason != reason) else str(reason).strip()
    text = text.split("; ")[0].splitlines()[0] if text else ""
    return text if len(text) <= 160 else text[:157] + "..."


def event_outcomes(results_dir) -> pd.DataFrame | None:
    """Per event of ``events/index.csv``: whether it had data, its status and reason, its missing days.

    The status and reason are those of ``events.csv`` (the aggregate's) where it lists the
    event, else of the event's ``estimate.json``, else of its ``inputs.json`` (``no_data`` with
    the missing days), else ``not run``.

    Parameters
    ----------
    results_dir : str or Path
        The run's results (config ``results``).

    Returns
    -------
    pandas.DataFrame or None
        Columns ``event_id, satellite, with_data, status, reason, missing_days`` (list of ISO
        days); None without ``events/index.csv``.
    """
    res = Path(results_dir)
    index_csv = res / "events" / "index.csv"
    if not index_csv.is_file():
        return None
    index = pd.read_csv(index_csv)
    events_csv = res / "events.csv"
    agg = {}
    if events_csv.is_file():
        try:
            tab = pd.read_csv(events_csv)
        except pd.errors.EmptyDataError:
            tab = pd.DataFrame(columns=["event_id", "status", "reason"])
        agg = {str(e): (str(s), r) for e, s, r in zip(tab["event_id"], tab["status"], tab["reason"])}
    rows = []
    for eid, sat in zip(index["event_id"].astype(str), index["satellite"].astype(str)):
        edir = res / "events" / eid
        inputs = _json(edir / "inputs.json")
        est = _json(edir / "estimate.json")
        missing = list((inputs or {}).get("missing_days") or [])
        with_data = bool(inputs) and inputs.get("status") == "ok"
        if eid in agg:
            status, reason = agg[eid]
        elif est is not None:
            status, reason = str(est.get("status") or "missing"), est.get("reason")
        elif inputs is not None and with_data:
            status, reason = "not solved", "the run stopped before its estimate"
        elif inputs is not None:
            status, reason = "no_data", "missing days: " + ", ".join(missing)
        else:
            status, reason = "not run", "the run stopped before this event was fetched"
        rows.append({"event_id": eid, "satellite": sat, "with_data": with_data, "status": status,
                     "reason": first_reason(reason), "missing_days": missing})
    return pd.DataFrame(rows, columns=["event_id", "satellite", "with_data", "status", "reason", "missing_days"])


def run_verdict(results_dir, start=None, end=None, final: bool = True, log_file=None, source: str = "") -> Verdict:
    """The run's verdict: events found, with data, solved, failed (first reason of each), missing days, report.

    Parameters
    ----------
    results_dir : str or Path
        The run's results (config ``results``).
    start, end : str, optional
        The config's ``start`` and ``end`` (shown beside the count of events).
    final : bool, optional
        Whether the run reached the aggregate (its results are the run's verdict): then no event
        solved makes :attr:`Verdict.why_failed`. Default True.
    log_file : str or Path, optional
        Snakemake's log of the run, named in a line of its own.
    source : str, optional
        Where the data come from (e.g. ``local /data/mirror``), named when no event has its data.

    Returns
    -------
    Verdict
        The counts and the lines to print.
    """
    res = Path(results_dir)
    out = event_outcomes(res)
    span = f" ({start} .. {end})" if start or end else ""
    if out is None:
        v = Verdict(n_events=-1, n_with_data=0, n_solved=0)
        v.lines = [f"cmoffset: no events index ({res / 'events' / 'index.csv'}): the run stopped before "
                   "the log's events were read"]
        if final:
            v.why_failed = "the log's events were never read"
        return _finished(v, log_file)
    solved = out["status"].isin(SOLVED)
    failed = out[~solved]
    days = sorted({d for ds in out["missing_days"] for d in ds})
    report = res / "report.html"
    v = Verdict(n_events=len(out), n_with_data=int(out["with_data"].sum()), n_solved=int(solved.sum()),
                failed=[(e, s, r) for e, s, r in zip(failed["event_id"], failed["status"], failed["reason"])],
                missing_days=days, report=str(report.resolve()) if report.is_file() else "")
    lines = [f"cmoffset: {v.n_events} CoM calibration event{'s' if v.n_events != 1 else ''} in the log{span}: "
             f"{v.n_with_data} with data, {v.n_solved} solved, {len(v.failed)} failed"]
    for e, s, r in v.failed[:MAX_FAILED_LINES]:
        lines.append(f"cmoffset:   failed {e}: {s}" + (f" ({r})" if r else ""))
    if len(v.failed) > MAX_FAILED_LINES:
        lines.append(f"cmoffset:   ... and {len(v.failed) - MAX_FAILED_LINES} more failed ({res / 'events.csv'})")
    if days:
        shown = ", ".join(days[:MAX_DAYS_LISTED]) + (" ..." if len(days) > MAX_DAYS_LISTED else "")
        lines.append(f"cmoffset: missing days ({len(days)}): {shown}")
    lines.append(f"cmoffset: report: {v.report}" if v.report else
                 f"cmoffset: no report yet ({report} is written by the aggregate)")
    if final and v.n_solved == 0:
        if v.n_events == 0:
            v.why_failed = f"the log gives no CoM calibration event{span}"
        elif v.n_with_data == 0:
            at = f"at the source ({source})" if source else "at the source"
            v.why_failed = (f"none of the {v.n_events} events has its data "
                            + (f"({len(days)} day{'s' if len(days) != 1 else ''} missing {at})" if days else at))
        else:
            first = v.failed[0] if v.failed else ("", "", "")
            v.why_failed = (f"every event with data failed ({v.n_with_data} of {v.n_events}; first: "
                            f"{first[0]}: {first[1]}{': ' + first[2] if first[2] else ''})")
    v.lines = lines
    return _finished(v, log_file)


def _finished(v: Verdict, log_file) -> Verdict:
    """The log's line, then (last) why the run fails."""
    if log_file:
        v.lines.append(f"cmoffset: Snakemake's log: {log_file}")
    if v.why_failed:
        v.lines.append(f"cmoffset: NO EVENT SOLVED: {v.why_failed}; exit status 1")
    return v
