"""Command line used by the Snakemake rules (`python -m cmoffset.steps.cli <step> ...`).

Each step gets from its rule exactly the config it reads (``--config-json``, the subset of
:data:`cmoffset.steps.provenance.STEP_CONFIG` that the rule also tracks in ``params:``; its
operational keys in ``--ops-json``), does one thing, and writes its output atomically. By
hand, ``--config config.yaml`` reads and validates a whole config file instead. The log goes
to ``--log`` (the rule's log file); an error is also printed, as one line, to the terminal
(an unreachable host inside a Snakemake run is recorded instead, and the run prints one line
for all its steps at its end: :mod:`cmoffset.sources.offline`).
The logic lives in the library modules; this file is plumbing.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from cmoffset.atomic import write_csv_atomic, write_json_atomic, write_text_atomic
from cmoffset.config import load_validated_config, with_defaults
from cmoffset.errors import CmoffsetError, OfflineError
from cmoffset.timeutil import gps_to_iso, with_time_scale
from cmoffset.steps.event_index import event_row

log = logging.getLogger("cmoffset")




def cmd_events(args, cfg) -> None:
    """SCE -> the CoM calibration events of the configured satellites in [start, end], and the trims.

    GRACE-FO's CoM calibrations are written only in the operators' log TN-01a_SCE.txt (its SOE has
    no CMCAL records): the campaigns are read from its prose (:mod:`cmoffset.io.sce`), every
    paragraph that names one in exactly one event. Writes

    - ``--out``: the events index (event_id, satellite, start, stop, the campaigns' spans as
      ``brackets``, ``times_from`` (``text``: the log's times; ``day``: the day(s) of an entry whose
      times could not be read), the SCE's manoeuvres and line numbers, ``test``);
    - ``--trims-out``: the trims of every configured satellite, one row per UTC day and axis
      (:func:`cmoffset.io.coverage.commanded_trims`: the SOE's MTEA moves with ``events.trims_from: mtea``,
      the default, or the log's stated µm with ``sce``; a trim only one of them states is kept);
    - ``--report``: what the SCE gave and what it did not: paragraphs that could not be read and
      times that contradict their paragraph (with their lines), the MTE ratio (µm per mm), the checks
      of the trims against ``trims_files`` (paper Table 2), against the SOE's MTEA moves and against
      the log's stated µm -- each only where both documents reach (:mod:`cmoffset.io.coverage`) --,
      the ACC large-range-mode spans the log states.

    Parameters
    ----------
    args : argparse.Namespace
        The step's options (paths: ``sce``, ``soe`` (optional), ``trims`` (JSON {satellite: path},
        optional), ``out``, ``trims_out``, ``report``).
    cfg : dict
        The step's config (``--config-json``, or ``--config`` validated).

    Raises
    ------
    cmoffset.errors.CmoffsetError
        Bad input or config, or no event at all (``main`` logs it and returns 1).
    """
    import pandas as pd

    from cmoffset.io import coverage as cov
    from cmoffset.io import sce as sce_mod
    from cmoffset.io.sce_trims import stated_trims
    from cmoffset.mission.aggregate import read_trims

    sce = sce_mod.read_sce(args.sce)
    ev_cfg = with_defaults(cfg, "events")
    events = sce_mod.sce_events(sce, cfg["satellites"], cfg["start"], cfg["end"],
                                merge_gap_h=ev_cfg["merge_gap_h"])
    if not ev_cfg["include_tests"] and len(events):
        events = events[~events["test"].astype(bool)].reset_index(drop=True)
    out = pd.DataFrame({
        "event_id": events["event_id"],
        "satellite": events["satellite"],
        "start": [gps_to_iso(t) for t in events["start"]],
        "stop": [gps_to_iso(t) for t in events["stop"]],
        "start_gps": events["start"].astype(float),
        "stop_gps": events["stop"].astype(float),
        "n_brackets": events["n_brackets"],
        "brackets": [json.dumps([[float(a), float(b)] for a, b in br]) for br in events["brackets"]],
        "test": events["test"].astype(bool),
        "times_from": events["times_from"].astype(str),
        "n_manoeuvres": [len(m) for m in events["manoeuvres"]],
        "n_unknown_times": events["n_unknown_times"],
        "manoeuvres": [json.dumps(m) for m in events["manoeuvres"]],
        "sce_lines": [json.dumps([int(x) for x in ln]) for ln in events["sce_lines"]],
    })
    if cfg.get("max_events"):
        out = out.iloc[: cfg["max_events"]]
    if out.empty:
        raise CmoffsetError(f"{args.sce}: no CoM calibration campaign of {list(cfg['satellites'])} between "
                            f"{cfg['start']} and {cfg['end']} ({len(sce.campaigns)} campaigns in the file, "
                            f"which covers {cov.sce_coverage(sce).describe()})")
    report = {"sce": str(args.sce), "n_campaigns": int(len(sce.campaigns)),
              "coverage": {"sce": cov.sce_coverage(sce).describe()},
              "unparsed": [{"line": int(n), "text": str(t), "reason": str(r)} for n, t, r in sce.unparsed],
              "warnings": [{"line": int(n), "text": str(t), "reason": str(r)} for n, t, r in sce.warnings],
              "events_times_from_day": [str(e) for e, f in zip(out["event_id"], out["times_from"]) if f == "day"],
              "trims": {}, "acc_large_range_mode": []}
    soe = None
    if args.soe:
        from cmoffset.io.soe import read_soe

        soe = read_soe(args.soe)
        report["coverage"]["soe"] = cov.soe_coverage(soe).describe()
    tables = json.loads(args.trims) if args.trims else {}
    prefer = ev_cfg["trims_from"] if ev_cfg["trims_from"] in ("mtea", "sce") else "mtea"
    sce_cov = cov.sce_coverage(sce)
    trims_rows = []
    for sat in cfg["satellites"]:
        table = cov.commanded_trims(sce, soe, sat, prefer=prefer)
        ratio = table.attrs.get("mte_ratio")
        table = table.assign(lines=[json.dumps(x) for x in table["lines"]])
        table.insert(0, "satellite", sat)
        trims_rows.append(table)
        checks = {"n_trims": int(len(table)), "from": prefer, "sources": sorted(set(table["source"]))}
        if ratio is not None:
            checks["mte_um_per_mm"] = ratio
        stated = pd.DataFrame(sce.trims[sce.trims["satellite"] == sat])
        log_table = stated_trims(sce, sat)
        if sat in tables:
            t2 = read_trims(tables[sat])
            t2_cov = cov.table_coverage(tables[sat], t2, name=f"Table 2 ({Path(tables[sat]).name})")
            run_cov = sce_cov.hull(cov.soe_coverage(soe), "the SCE and the SOE") if soe is not None else sce_cov
            checks["against_trims_files"] = cov.compare_trims(table, t2, run_cov, t2_cov)
            checks["trims_file"] = str(tables[sat])
            report["coverage"].setdefault("trims_files", {})[sat] = t2_cov.describe()
        if soe is not None:
            checks["against_soe_mtea"] = cov.check_trims_against_soe(stated, soe, sce_cov)
            mtea = table[table["source"] == "mtea"]
            checks["mtea_against_sce_um"] = cov.compare_trims(mtea, log_table, cov.soe_coverage(soe), sce_cov,
                                                              tol_um=1.0)
        for k in ("against_trims_files", "against_soe_mtea", "mtea_against_sce_um"):
            for msg in checks.get(k, []):
                log.warning("GRACE-FO %s trims, %s: %s", sat, k.replace("_", " "), msg)
        report["trims"][sat] = checks
    modes = getattr(sce, "acc_modes", None)
    if modes is not None and len(modes):
        report["acc_large_range_mode"] = json.loads(modes.to_json(orient="records"))
    if sce.unparsed or sce.warnings:
        log.warning("%s: %d passage(s) about a CoM calibration or a trim could not be read, %d contradict "
                    "their paragraph (lines %s); none was dropped: see %s", args.sce, len(sce.unparsed),
                    len(sce.warnings), ", ".join(str(n) for n, _, _ in (sce.unparsed + sce.warnings)[:10]),
                    args.report)
    n_day = int((out["times_from"] == "day").sum())
    if n_day:
        log.warning("%d event(s) whose times the log does not give are searched over their day(s): %s", n_day,
                    ", ".join(report["events_times_from_day"]))
    write_csv_atomic(args.out, with_time_scale(out, "index.csv"))
    write_csv_atomic(args.trims_out, pd.concat(trims_rows, ignore_index=True))
    write_json_atomic(args.report, report)
    log.info("%d events -> %s (SCE: %d campaigns, %d passages not read, %d contradictions)", len(out), args.out,
             len(sce.campaigns), len(sce.unparsed), len(sce.warnings))


def cmd_simulate(args, cfg) -> None:
    """The simulated mission (source: synthetic): archive tree, SOE and truth.json under --out.

    Parameters
    ----------
    args : argparse.Namespace
        The step's options (paths).
    cfg : dict
        The step's config (``--config-json``, or ``--config`` validated).

    Raises
    ------
    cmoffset.errors.CmoffsetError
        Bad input or config (``main`` logs it and returns 1).
    """
    from cmoffset.simulate.mission import generate_mission

    truth = generate_mission(cfg, Path(args.out), workers=args.workers)
    log.info("%d simulated events, %.1f MB, %.1f s -> %s", truth["n_events"], truth["bytes_total"] / 1e6,
             truth["generation_s"], args.out)


def cmd_fetch_document(args, cfg) -> None:
    """A mission document, TN-01_SOE.txt or TN-01a_SCE.txt (``args.doc``: soe | sce), downloaded,
    cached or the source tree's own, copied to ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        The step's options (``doc``, ``out``).
    cfg : dict
        The step's config (``--config-json``, or ``--config`` validated).

    Raises
    ------
    cmoffset.errors.CmoffsetError
        Bad input or config (``main`` logs it and returns 1).
    """
    from cmoffset import sources

    path = sources.fetch_document(cfg, args.doc)
    if Path(path).resolve() != Path(args.out).resolve():
        write_text_atomic(args.out, Path(path).read_text(encoding="utf-8", errors="replace"))


def cmd_fetch_event(args, cfg) -> None:
    """Fetch and extract the Level-1 members of every day an event (with padding) touches.

    The event has no data (``status: no_data``) when a day its own span touches is missing, or it
    has no ACC1A at all; a day that only the padding (``events.pad_s``) reaches is a margin for the
    filters: when it is missing the event goes on without it (``missing_pad_days``, reported). A span
    that ends at midnight (an event searched over its day, ``times_from: day``) does not touch the
    next day.

    Parameters
    ----------
    args : argparse.Namespace
        The step's options (paths).
    cfg : dict
        The step's config (``--config-json``, or ``--config`` validated).

    Raises
    ------
    cmoffset.errors.CmoffsetError
        Bad input or config (``main`` logs it and returns 1).
    """
    from cmoffset import sources
    from cmoffset.io import marked_simulated
    from cmoffset.timeutil import days_spanned

    ev = event_row(args.index, args.event)
    pad = cfg["events"]["pad_s"]
    days = days_spanned(ev["start_gps"] - pad, ev["stop_gps"] + pad)
    found = sources.extract_event_inputs(cfg, ev["satellite"], days, sources.level1_dir(cfg, ev["satellite"]))
    files = {k: [str(Path(p).resolve()) for p in v] for k, v in found.items() if k != "missing_days"}
    result = {
        "event_id": args.event,
        "satellite": ev["satellite"],
        "start_gps": ev["start_gps"],
        "stop_gps": ev["stop_gps"],
        "brackets": ev["brackets"],
        "days": [d.isoformat() for d in days],
        # where the bytes came from, and what they are: every later step checks the files it
        # reads against these identities (cmoffset.level1.verified_files)
        "source": sources.source_identity(cfg),
        "files": files,
        "identities": {k: [sources.recorded_identity(p) for p in v] for k, v in files.items()},
        # the simulator marks every file it writes: simulated bytes are known as such even when
        # they arrive through another source (a "local" mirror of a simulated tree, say)
        "simulated_files": sorted(Path(p).name for v in files.values() for p in v if marked_simulated(p)),
        "missing_days": [],
        "missing_pad_days": [],
    }
    core = set(days_spanned(ev["start_gps"], max(ev["start_gps"], ev["stop_gps"] - 1.0)))
    for d in found.get("missing_days", []):  # dates (cmoffset.sources.extract_event_inputs)
        result["missing_days" if d in core else "missing_pad_days"].append(str(d))
    result["status"] = "ok" if not result["missing_days"] and result["files"].get("ACC1A") else "no_data"
    write_json_atomic(args.out, result)
    if result["status"] != "ok":
        log.warning("%s lacks data: missing days %s", args.event, result["missing_days"] or "(no ACC1A)")
    elif result["missing_pad_days"]:
        log.warning("%s: the day(s) %s that only the %g s padding reaches are missing; the event goes on "
                    "without them", args.event, ", ".join(result["missing_pad_days"]), pad)


def cmd_verdict(args, cfg) -> int:
    """Print the verdict of the run whose results are in ``--results`` (:mod:`cmoffset.steps.verdict`).

    The lines the Snakefile prints at the end of a run: events found, with data, solved, failed
    with the first reason of each, the missing days, where the report is.

    Parameters
    ----------
    args : argparse.Namespace
        ``results`` (default: the config's ``results``), ``set`` (``KEY=VALUE`` overrides).
    cfg : dict
        The configuration (``start``, ``end``, ``source``, ``local_root``, ``results``).

    Returns
    -------
    int
        1 when no event was solved (the last line says why), else 0.
    """
    from cmoffset.steps.verdict import run_verdict

    cfg = config_with_overrides(cfg, args.set)
    source = cfg["source"] + (f" {cfg.get('local_root')}" if cfg["source"] == "local" else "")
    verdict = run_verdict(args.results or cfg["results"], cfg.get("start"), cfg.get("end"), source=source)
    print("\n".join(verdict.lines))
    return 1 if verdict.why_failed else 0


def config_with_overrides(cfg: dict, items) -> dict:
    """``cfg`` with ``KEY=VALUE`` overrides of top-level keys (values read as YAML, as
    ``snakemake --config`` reads them), validated again.

    Parameters
    ----------
    cfg : dict
        The validated configuration.
    items : list of str
        ``KEY=VALUE`` strings (none: ``cfg`` itself).

    Returns
    -------
    dict

    Raises
    ------
    cmoffset.errors.ConfigError
        An item without ``=``, or a value the schema refuses.
    """
    if not items:
        return cfg
    import yaml

    from cmoffset.config import validate_config
    from cmoffset.errors import ConfigError

    raw = dict(cfg)
    for item in items:
        key, sep, value = str(item).partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        raw[key.strip()] = yaml.safe_load(value)
    return validate_config(raw)


def cmd_plan(args, cfg) -> int:
    """Print what a run would do, without downloading Level-1 data (:mod:`cmoffset.steps.plan`).

    The events the log gives between ``start`` and ``end``, per event the UTC days and daily
    archives it needs, what of them is already at hand, and the bytes to fetch (the source's
    listing where it answers, else an estimate labelled as one).

    Parameters
    ----------
    args : argparse.Namespace
        ``set`` (``KEY=VALUE`` overrides of top-level config keys, as ``snakemake --config``),
        ``json`` (print the plan as JSON instead).
    cfg : dict
        The configuration (``--config``).

    Returns
    -------
    int
        0.

    Raises
    ------
    cmoffset.errors.CmoffsetError
        A bad override, no log, or the events step failed (``main`` prints it as one line).
    """
    from cmoffset.steps.plan import plan_json, plan_lines, run_plan

    plan = run_plan(config_with_overrides(cfg, args.set))
    print(plan_json(plan) if args.json else "\n".join(plan_lines(plan)))
    return 0


def main(argv=None) -> int:
    """Run one step: ``python -m cmoffset.steps.cli <step> [options]``.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 1 after a :class:`cmoffset.errors.CmoffsetError` (logged, and printed
        as one line on stderr), or the status the step returns.
    """
    parser = argparse.ArgumentParser(prog="cmoffset", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true")
    sub = parser.add_subparsers(dest="step", required=True)

    p = sub.add_parser("simulate", help="write the simulated mission (source: synthetic)")
    p.add_argument("--out", required=True, help="root of the simulated archive tree")
    p.add_argument("--workers", type=int, default=None, help="processes (default simulation.workers)")
    p.set_defaults(func=cmd_simulate, step="simulate_mission")

    p = sub.add_parser("events", help="SCE -> events index and trims")
    p.add_argument("--sce", required=True, help="TN-01a_SCE.txt")
    p.add_argument("--soe", default=None, help="TN-01_SOE.txt (its MTEA records check the trims)")
    p.add_argument("--trims", default=None, help="JSON {satellite: trims table}: the cross-check of the SCE's trims")
    p.add_argument("--out", required=True)
    p.add_argument("--trims-out", required=True, help="the trims from the SCE (CSV)")
    p.add_argument("--report", required=True, help="sce.json: what the SCE gave, checks")
    p.set_defaults(func=cmd_events, step="events")

    p = sub.add_parser("fetch-soe", help="download / locate TN-01_SOE.txt")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_fetch_document, doc="soe", step="fetch_soe")

    p = sub.add_parser("fetch-sce", help="download / locate TN-01a_SCE.txt")
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_fetch_document, doc="sce", step="fetch_sce")

    p = sub.add_parser("fetch-event", help="Level-1 inputs of one event")
    p.add_argument("--index", required=True)
    p.add_argument("--event", required=True)
    p.add_argument("--out", required=True)
    p.set_defaults(func=cmd_fetch_event, step="fetch_event")

    p = sub.add_parser("plan", help="what a run would do: events, days, archives, what is cached, bytes to fetch")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a top-level config key (as snakemake --config), repeatable")
    p.add_argument("--json", action="store_true", help="print the plan as JSON")
    p.set_defaults(func=cmd_plan, step="plan")

    p = sub.add_parser("verdict", help="what became of the run's events (as printed at the end of a run)")
    p.add_argument("--results", default=None, help="the run's results folder (default: the config's results)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a top-level config key (as snakemake --config), repeatable")
    p.set_defaults(func=cmd_verdict, step="verdict")

    for p in sub.choices.values():
        p.add_argument("--config", default="config.yaml", help="config file (default: config.yaml)")
        p.add_argument("--config-json", default=None,
                       help="the step's config as JSON (what its rule tracks); overrides --config")
        p.add_argument("--ops-json", default="", help="operational keys as JSON (untracked)")
        p.add_argument("--log", default=None, help="log file (default: stderr)")

    args = parser.parse_args(argv)
    fmt = "%(asctime)s %(levelname)s %(name)s: %(message)s"
    level = logging.DEBUG if args.verbose else logging.INFO
    if args.log:
        Path(args.log).parent.mkdir(parents=True, exist_ok=True)
        logging.basicConfig(level=level, format=fmt, filename=args.log, filemode="w", force=True)
    else:
        logging.basicConfig(level=level, format=fmt)
    try:
        if args.config_json is not None:
            from cmoffset.steps.provenance import scoped_config

            cfg = scoped_config(args.step, args.config_json, args.ops_json)
        else:
            cfg = load_validated_config(args.config)
        status = args.func(args, cfg)
    except CmoffsetError as exc:
        log.error("%s: %s", type(exc).__name__, exc)
        from cmoffset.sources.offline import record_offline

        if isinstance(exc, OfflineError) and record_offline(exc, args.step):
            return 1    # inside a Snakemake run: its onerror prints the run's one offline line
        # one line on the terminal (the rule's log has the details)
        print(f"cmoffset {args.step}: error: {exc}", file=sys.stderr)
        return 1
    return int(status or 0)     # a step may return its exit status (verdict, plan)


if __name__ == "__main__":
    sys.exit(main())
