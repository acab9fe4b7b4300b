"""``make plan``: what a run would do, before it does it, without downloading any Level-1 data.

The events are a Snakemake checkpoint (they come from the operators' log), so ``snakemake -n`` lists
``events 1, aggregate 1`` and nothing of the events, their days or the bytes to fetch. The plan
runs the events step itself, on the log the run would read, into a scratch folder
(:func:`plan_events`: the same events as the run), then per event the UTC days it needs (its
campaigns ± ``events.pad_s``) and the daily Level-1A and Level-1B archives of those days, what of
them is at hand and the bytes to fetch (:mod:`cmoffset.sources.plan`). It writes nothing in
``results/`` or the caches; for a network source whose log is not at hand it fetches that one text
file (TN-01a_SCE.txt, into the document cache the run reuses) and says so.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pandas as pd

from cmoffset.errors import CmoffsetError


def plan_log_path(cfg: dict) -> tuple[Path | None, str]:
    """The operators' log the run would read, and where it comes from.

    As the workflow's ``sce_path`` (``workflow/rules/common.smk``): the configured file, the
    source tree's copy (``local``, ``synthetic``), the run's copy in ``results/inputs/``, else
    the document cache; for a network source with none of these the log is fetched (that text
    file only).

    Parameters
    ----------
    cfg : dict
        The validated configuration.

    Returns
    -------
    Path or None
        The log; None for a simulated mission not written yet.
    str
        Where it came from, in words.

    Raises
    ------
    cmoffset.errors.CmoffsetError
        No log at the configured place, or it cannot be fetched (offline: an OfflineError).
    """
    from cmoffset import sources

    spec = str(cfg.get("sce", "auto")).strip()
    src = cfg["source"]
    if spec != "auto" and "://" not in spec:
        path = Path(spec)
        if not path.is_file():
            raise CmoffsetError(f"sce: {spec}: no such file")
        return path, "the configured file"
    if spec == "auto" and src in ("local", "synthetic"):
        path = sources.source_root(cfg) / "TN-01a_SCE.txt"
        if path.is_file():
            return path, f"the {src} tree's copy"
        if src == "synthetic":
            return None, "the simulated mission is not written yet"
        raise CmoffsetError(f"{path}: no TN-01a_SCE.txt in the local tree (local_root)")
    run_copy = Path(cfg["results"]) / "inputs" / "TN-01a_SCE.txt"
    if run_copy.is_file():
        return run_copy, "the run's copy"
    urls = [spec] if "://" in spec else sources.document_urls(cfg, "sce")
    cached = any(sources.soe_cache_path(cfg, u).is_file() for u in urls)
    from cmoffset.sources.plan import human_bytes

    path = sources.fetch_document(cfg, "sce")
    return Path(path), ("the document cache" if cached else
                        f"fetched now into the document cache ({human_bytes(Path(path).stat().st_size)}; "
                        "no Level-1 data is downloaded)")


def plan_events(cfg: dict, log_path) -> pd.DataFrame:
    """The events the run's events step gives from ``log_path`` (between ``start`` and ``end``).

    Runs that step (``python -m cmoffset.steps.cli events``, with the config its rule gives
    it, in a process of its own) into a scratch folder that is removed afterwards.

    Parameters
    ----------
    cfg : dict
        The validated configuration.
    log_path : str or Path
        TN-01a_SCE.txt.

    Returns
    -------
    pandas.DataFrame
        The events index (``event_id, satellite, start, stop, start_gps, stop_gps`` ...); empty
        when the log gives none in [start, end].

    Raises
    ------
    cmoffset.errors.CmoffsetError
        The events step failed for another reason than finding no event (its log's last line).
    """
    import subprocess
    import sys

    from cmoffset.steps import provenance as prov

    with tempfile.TemporaryDirectory(prefix="cmoffset-plan-") as tmp:
        t = Path(tmp)
        # the step's own command line, as its rule runs it
        proc = subprocess.run(
            [sys.executable, "-m", "cmoffset.steps.cli", "events", "--sce", str(log_path),
             "--out", str(t / "index.csv"), "--trims-out", str(t / "trims.csv"), "--report", str(t / "sce.json"),
             "--config-json", prov.canonical_json(prov.step_config(cfg, "events")), "--log", str(t / "events.log")],
            capture_output=True, text=True)
        if proc.returncode != 0:
            text = (t / "events.log").read_text() if (t / "events.log").is_file() else ""
            if "no CoM calibration campaign" in text:
                return pd.DataFrame(columns=["event_id", "satellite", "start", "stop", "start_gps", "stop_gps"])
            last = [ln for ln in text.splitlines() if "ERROR" in ln][-1:] or [proc.stderr.strip()[-300:]]
            raise CmoffsetError(f"the events step failed on {log_path}: {last[0]}")
        return pd.read_csv(t / "index.csv")


def run_plan(cfg: dict) -> dict:
    """The plan: the events between start and end, per event its days and archives, what is at hand, the bytes.

    Parameters
    ----------
    cfg : dict
        The validated configuration.

    Returns
    -------
    dict
        ``source`` (:func:`cmoffset.sources.source_identity`), ``start``, ``end``, ``log``,
        ``log_from``, ``events`` (list: ``event_id, satellite, start, stop, days, archives``, each
        archive a :func:`cmoffset.sources.plan.archive_states` row), ``archives`` (the distinct
        archives, each once), ``sizes_note``, ``note`` (why there are no events, if so).

    Raises
    ------
    cmoffset.errors.CmoffsetError
        As :func:`plan_log_path` and :func:`plan_events`.
    """
    from cmoffset import sources
    from cmoffset.sources import plan as splan
    from cmoffset.timeutil import days_spanned

    plan = {"source": sources.source_identity(cfg), "start": cfg["start"], "end": cfg["end"], "log": "", "log_from": "", "events": [],
            "archives": [], "sizes_note": "", "note": ""}
    log_path, log_from = plan_log_path(cfg)
    plan["log"], plan["log_from"] = (str(log_path) if log_path else ""), log_from
    if log_path is None:
        plan["note"] = ("the simulated mission is written by the run itself (rule simulate_mission, "
                        f"{cfg['simulation']['n_events']} events a satellite); nothing is fetched")
        return plan
    index = plan_events(cfg, log_path)
    if index.empty:
        plan["note"] = f"the log gives no CoM calibration event of {', '.join(cfg['satellites'])} in [start, end]"
        return plan
    pad = float(cfg["events"]["pad_s"])
    rows = {}
    for _, ev in index.iterrows():
        days = days_spanned(float(ev["start_gps"]) - pad, float(ev["stop_gps"]) + pad)
        for r in splan.archive_states(cfg, ev["satellite"], days):
            rows.setdefault((ev["satellite"], r["day"], r["level"]), r)
        plan["events"].append({"event_id": ev["event_id"], "satellite": ev["satellite"], "start": ev["start"],
                               "stop": ev["stop"], "days": [d.isoformat() for d in days]})
    unique = list(rows.values())
    plan["sizes_note"] = splan.sizes_to_fetch(cfg, unique)
    for ev in plan["events"]:
        ev["archives"] = [rows[(ev["satellite"], d, lv)] for d in ev["days"] for lv in ("1A", "1B")]
    # an archive serves both satellites: the totals count each file once
    seen, archives = set(), []
    for r in unique:
        if r["archive"] not in seen:
            seen.add(r["archive"])
            archives.append(r)
    plan["archives"] = archives
    return plan


def plan_totals(plan: dict) -> dict:
    """Counts and bytes of the plan's distinct archives, per state and per source of the size.

    Parameters
    ----------
    plan : dict
        :func:`run_plan`.

    Returns
    -------
    dict
        ``n_archives``, ``n_days``, ``by_state`` ({state: [count, bytes]}), ``to_fetch_bytes``,
        ``to_fetch_listing`` and ``to_fetch_estimate`` (counts by where the size came from).
    """
    arch = plan["archives"]
    by_state: dict = {}
    for r in arch:
        c = by_state.setdefault(r["state"], [0, 0])
        c[0] += 1
        c[1] += int(r["bytes"] or 0)
    fetch = [r for r in arch if r["state"] == "to fetch"]
    return {"n_archives": len(arch), "n_days": len({r["day"] for r in arch}), "by_state": by_state,
            "to_fetch_bytes": sum(int(r["bytes"] or 0) for r in fetch),
            "to_fetch_listing": sum(r["size_from"] == "listing" for r in fetch),
            "to_fetch_estimate": sum(r["size_from"] == "estimate" for r in fetch)}


def plan_lines(plan: dict) -> list[str]:
    """The plan as printed by ``make plan``.

    Parameters
    ----------
    plan : dict
        :func:`run_plan`.

    Returns
    -------
    list of str
        A head (source, span, log), one block per event (its days, then per archive its state and
        size with where the size came from) and the totals.
    """
    from cmoffset.sources.plan import human_bytes

    src = plan["source"]
    out = [f"plan: source {src['source']} ({src['location']}), {plan['start']} .. {plan['end']}",
           f"plan: log {plan['log'] or '-'} ({plan['log_from']})"]
    if plan["note"]:
        return out + [f"plan: {plan['note']}"]
    out.append(f"plan: {len(plan['events'])} event{'s' if len(plan['events']) != 1 else ''} in the log:")
    for ev in plan["events"]:
        fetch = sum(int(a["bytes"] or 0) for a in ev["archives"] if a["state"] == "to fetch")
        estimated = any(a["size_from"] == "estimate" for a in ev["archives"] if a["state"] == "to fetch")
        days = ev["days"]
        out.append(f"  {ev['event_id']}  {ev['start']} .. {ev['stop']} (GPS)  {len(days)} day{'s' if len(days) != 1 else ''}"
                   f" {days[0]}{' .. ' + days[-1] if len(days) > 1 else ''}; to fetch {human_bytes(fetch)}"
                   + (" (estimate)" if estimated else ""))
        for a in ev["archives"]:
            size = human_bytes(a["bytes"]) if a["bytes"] else ""
            where = f" ({a['size_from']})" if a["size_from"] and a["size_from"] != "file" else ""
            out.append(f"      {a['archive'].rsplit('/', 1)[-1]:48s} {a['state']:22s} {size}{where}".rstrip())
    t = plan_totals(plan)
    parts = [f"{c} {s} ({human_bytes(b)})" if b else f"{c} {s}" for s, (c, b) in t["by_state"].items()]
    out.append(f"plan: {t['n_archives']} archive{'s' if t['n_archives'] != 1 else ''} on {t['n_days']} "
               f"day{'s' if t['n_days'] != 1 else ''}: " + ", ".join(parts))
    est = t["to_fetch_estimate"]
    fetch_line = f"plan: to fetch: {human_bytes(t['to_fetch_bytes'])}"
    if t["to_fetch_listing"] or est:
        fetch_line += (f" ({t['to_fetch_listing']} sizes from the source's listing"
                       + (f", {est} ESTIMATED" if est else "") + ")")
    out.append(fetch_line)
    if plan["sizes_note"]:
        out.append(f"plan: {plan['sizes_note']}")
    missing = [a for a in plan["archives"] if a["state"] in ("missing from the tree", "not at the source")]
    if missing:
        days = sorted({a["day"] for a in missing})
        out.append(f"plan: {len(days)} day{'s' if len(days) != 1 else ''} without an archive (their events will "
                   f"have no data): {', '.join(days[:20])}{' ...' if len(days) > 20 else ''}")
    return out


def plan_json(plan: dict) -> str:
    """The plan as JSON (``make plan`` with ``--json``).

    Parameters
    ----------
    plan : dict
        :func:`run_plan`.

    Returns
    -------
    str
    """
    return json.dumps({**plan, "totals": plan_totals(plan)}, indent=1, default=str)
