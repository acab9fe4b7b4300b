"""The mission's results from the per-event results (the 04_aggregate step): where the inputs
came from (:func:`recorded_sources`, :func:`run_provenance`), every table, figure and the report
(:func:`aggregate_step`), and the report's summary lines."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import write_text_atomic
from .errors import CmoffsetError
from .plots import placeholder_figure
from .report import copy_figure

log = logging.getLogger(__name__)


@dataclass
class Aggregate:
    tables: dict
    summary: list
    figures_dir: Path
    missing: list


def recorded_sources(index: pd.DataFrame, results_dir) -> list[dict]:
    """The distinct sources recorded in the events' inputs.json (where their bytes came from),
    each with ``simulated``: the source is the simulated mission or a file read carries the
    simulator's header mark."""
    seen: dict = {}
    for eid in index["event_id"]:
        p = Path(results_dir) / "events" / eid / "inputs.json"
        doc = json.loads(p.read_text()) if p.exists() else {}
        src = dict(doc.get("source") or {"source": "unrecorded", "location": "", "tag": ""})
        marked = bool(doc.get("simulated_files")) or src.get("source") == "synthetic"
        entry = seen.setdefault(src.get("tag", ""), {**src, "simulated": False})
        entry["simulated"] = entry["simulated"] or marked
    return list(seen.values())


def run_provenance(index: pd.DataFrame, results_dir, config_digest: str, inputs: dict) -> dict:
    """provenance.json: the companion of cm_offsets.csv. Sources, every Level-1 file read (sha256),
    the other inputs (SOE, trims, truth), the run's config digest and the code version."""
    from .provenance import code_version, file_identity

    events = {}
    for eid in index["event_id"]:
        p = Path(results_dir) / "events" / eid / "inputs.json"
        doc = json.loads(p.read_text()) if p.exists() else {}
        events[eid] = {"source": doc.get("source"), "level1": doc.get("identities", {})}
    return {"sources": recorded_sources(index, results_dir), "config_digest": config_digest,
            "code": code_version(),
            "inputs": {k: file_identity(v) for k, v in inputs.items() if v and Path(v).is_file()},
            "events": events}


def aggregate_step(cfg, results_dir, index_csv, soe_path, trims_csv, truth_json="",
                   config_digest: str = "", events_dir=None) -> Aggregate:
    """04_aggregate: every table, figure and the report (DESIGN.md section 6), and
    provenance.json. Whether the results are simulated follows from the sources recorded in the
    events' inputs, never from the config; a run that mixes sources is refused."""
    from . import aggregate as agg
    from . import plots
    from .atomic import write_json_atomic
    from .report import write_report
    from .soe import read_soe

    res = Path(results_dir)                             # where the outputs go
    evres = Path(events_dir) if events_dir else res      # where the per-event results are
    figs = res / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    index = pd.read_csv(index_csv)
    sources = recorded_sources(index, evres)
    if len(sources) > 1:
        raise CmoffsetError(f"{index_csv}: the events' inputs come from {len(sources)} different sources "
                            f"({', '.join(s['source'] + ' ' + s['location'] for s in sources)}): "
                            "results of different sources are never aggregated together")
    simulated = any(s["simulated"] for s in sources)
    soe = read_soe(soe_path) if soe_path and Path(soe_path).is_file() else None
    if soe is None:
        log.warning("no SOE file at %r: the JPL comparison is left out", soe_path)

    cm = agg.cm_offsets_table(index, evres, soe, trims=agg.read_trims(trims_csv),
                              jpl_max_age_d=cfg["events"]["jpl_max_age_d"])
    # ---- issue 11: mission-level calibration (method acc_cal) and the CoM time series ---------
    from . import calibration as mcal
    from . import timeseries as mts

    cm, mission_info = mcal.acc_cal_rows(index, evres, cm, cfg)
    series, series_info = mts.cm_timeseries_table(cm, agg.read_trims(trims_csv), cfg,
                                                  mcal.mission_config(cfg)["timeseries_method"])
    write_text_atomic(res / "cm_timeseries.csv", series.to_csv(index=False))
    # ---- end issue 11 ------------------------------------------------------------------------
    truth = None
    if simulated and truth_json and Path(truth_json).is_file():
        truth = json.loads(Path(truth_json).read_text())
    cm_all = pd.concat([cm, agg.truth_rows(index, truth)], ignore_index=True) if truth else cm
    comparison = agg.comparison_table(cm_all, cfg, with_truth=truth is not None)
    trims = agg.read_trims(trims_csv)
    trims_tab = agg.trims_table(cm, trims)
    # ---- issue 11: the calibrated solution in the comparisons, the trims as a scale check -----
    comparison = pd.concat([comparison, mcal.acc_cal_comparison(cm_all, cfg, with_truth=truth is not None)],
                           ignore_index=True)
    _, trims_check = mcal.trim_scale_check(agg.trims_table(cm, trims, method="acc_cal")
                                           if (cm["method"] == "acc_cal").any() else None)
    # ---- end issue 11 ------------------------------------------------------------------------
    events = agg.events_table(index, evres, cm)
    wins = agg.all_windows(index, evres)
    t1 = agg.table1(cfg, wins, index)
    t2 = trims[["date", "axis", "amount_um", "frame"]].copy()
    t2.columns = ["date", "axis", "trim_um", "frame"]

    for name, df in (("cm_offsets.csv", cm), ("comparison.csv", comparison), ("trims.csv", trims_tab),
                     ("events.csv", events)):
        write_text_atomic(res / name, df.to_csv(index=False))
    for name, df in (("table1.csv", t1), ("table2.csv", t2)):
        write_text_atomic(figs / name, df.to_csv(index=False))

    sat = index["satellite"].iloc[0] if len(index) else "C"
    methods = ("acc", "truth") if truth else ("acc",)
    if (cm["method"] == "acc_cal").any():                     # issue 11
        methods = ("acc_cal",) + methods
    plots.save_figure(plots.fig6_com_time_series(cm_all, trims, simulated=simulated, satellite=sat, methods=methods,
                                                 series=series), figs / "fig6")
    before = str(cfg.get("paper", {}).get("jpl_before", "2021-10-01"))
    plots.save_figure(plots.fig7_three_way_comparison(cm, before, simulated=simulated, satellite=sat), figs / "fig7")

    # Fig. 2-5 are per event; the paper shows its first event (2018-06-06): the configured
    # figure event, else the first (the same choice as the aggregate rule's inputs).
    ids = list(index["event_id"])
    shown = cfg.get("figure_event") if cfg.get("figure_event") in ids else ids[0]
    for stem in ("fig2", "fig3", "fig4", "fig5"):
        if not copy_figure(evres / "events" / shown / "figures" / stem, figs / stem):
            placeholder_figure(figs / stem, f"{stem}: event {shown} produced no such figure")

    missing = list(events.loc[~events["status"].isin(["ok"]), "event_id"])
    summary = _summary_lines(cm, comparison, trims_tab, events, cfg)
    summary += mcal.calibration_summary_lines(mission_info, trims_check)          # issue 11
    notes = []
    if missing:
        notes.append(f"{len(missing)} of {len(events)} events have no usable ACC solution: "
                     + "; ".join(f"{e} ({s}{': ' + r if r else ''})"
                                 for e, s, r in zip(events["event_id"], events["status"], events["reason"])
                                 if e in missing))
    prov = run_provenance(index, evres, config_digest,
                          {"soe": soe_path, "trims": trims_csv, "truth": truth_json if simulated else ""})
    write_json_atomic(res / "provenance.json", prov)
    tables = {"comparison": comparison, "trims": trims_tab, "table2": t2, "table1": t1,
              "cm_offsets": cm, "events": events}
    write_report(res / "report.html", figures_dir=figs, tables=tables, simulated=simulated, notes=notes,
                 summary=summary, provenance=prov, title=f"GRACE-FO {sat} centre-of-mass offset from accelerometer data")
    return Aggregate(tables, summary, figs, missing)


def _summary_lines(cm, comparison, trims_tab, events, cfg) -> list[str]:
    lines = [f"{(events['status'] == 'ok').sum()} of {len(events)} events solved from ACC1A alone."]
    acc = cm[(cm["method"] == "acc") & (cm["status"] == "ok")]
    if len(acc):
        s = acc[["sigma_x_um", "sigma_y_um", "sigma_z_um"]].mean().values
        lines.append(f"Mean 1σ (SRF x, y, z): [{s[0]:.1f}, {s[1]:.1f}, {s[2]:.1f}] µm (paper: better than 10 µm).")
    for pair, subset in (("acc-sca1b", "all"), ("acc-jpl", None), ("acc-truth", "all")):
        sub = comparison[comparison["pair"] == pair]
        if subset:
            sub = sub[sub["subset"] == subset]
        else:
            sub = sub[sub["subset"].str.startswith("before")]
        if len(sub) == 3 and sub["n_events"].max() > 0:
            r = sub["rms_um"].values
            paper = sub["paper_rms_um"].values
            ref = f" (paper: [{paper[0]:.1f}, {paper[1]:.1f}, {paper[2]:.1f}])" if np.all(np.isfinite(paper)) else ""
            lines.append(f"RMS {pair} ({sub['subset'].iloc[0]}, {sub['n_events'].max()} events): "
                         f"[{r[0]:.1f}, {r[1]:.1f}, {r[2]:.1f}] µm{ref}.")
    return lines
