"""The mission's results from the per-event results (the 04_aggregate notebook's helpers):
where the inputs came from (:func:`recorded_sources`, :func:`single_source`,
:func:`run_provenance`), the simulated truth, the figures of the figure event, and the
report's summary, notes and warnings, per satellite.

The tables themselves are :mod:`cmoffset.mission.aggregate` (and :mod:`cmoffset.mission.calibration`,
:mod:`cmoffset.mission.timeseries`), the figures :mod:`cmoffset.steps.plots`, the page :mod:`cmoffset.steps.report`;
``notebooks/04_aggregate.ipynb`` calls them cell by cell.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pandas as pd

from cmoffset.errors import CmoffsetError
from cmoffset.steps.plots import placeholder_figure
from cmoffset.steps.report import copy_figure

log = logging.getLogger(__name__)

#: the paper's per-event figures, copied from the figure event
EVENT_FIGURES = ("fig2", "fig3", "fig4", "fig5")


def recorded_sources(index: pd.DataFrame, results_dir) -> list[dict]:
    """The distinct sources recorded in the events' inputs.json (where their bytes came from).

    Sources are told apart by their ``tag``; an event without inputs.json (or without a
    recorded source) counts as the source "unrecorded".

    Parameters
    ----------
    index : pandas.DataFrame
        The events index, with an ``event_id`` column.
    results_dir : str or path-like
        The results directory holding ``events/<event_id>/inputs.json``.

    Returns
    -------
    sources : list of dict
        One per distinct source: its recorded fields (``source``, ``location``, ``tag``, ...)
        and ``simulated`` (bool): the source is the simulated mission or a file read carries
        the simulator's header mark.
    """
    seen: dict = {}
    for eid in index["event_id"]:
        p = Path(results_dir) / "events" / eid / "inputs.json"
        doc = json.loads(p.read_text()) if p.exists() else {}
        src = dict(doc.get("source") or {"source": "unrecorded", "location": "", "tag": ""})
        marked = bool(doc.get("simulated_files")) or src.get("source") == "synthetic"
        entry = seen.setdefault(src.get("tag", ""), {**src, "simulated": False})
        entry["simulated"] = entry["simulated"] or marked
    return list(seen.values())


def single_source(sources: list[dict], index_csv) -> bool:
    """Whether the results are simulated, from the sources recorded in the events' inputs.

    Never from the config: what counts is where the bytes came from.

    Parameters
    ----------
    sources : list of dict
        The sources, as returned by `recorded_sources`.
    index_csv : str or path-like
        The events index file, named in the error message.

    Returns
    -------
    simulated : bool
        True if the (single) source is simulated; False for no source at all.

    Raises
    ------
    CmoffsetError
        The events come from more than one source: results of different sources are never
        aggregated together.
    """
    if len(sources) > 1:
        raise CmoffsetError(f"{index_csv}: the events' inputs come from {len(sources)} different sources "
                            f"({', '.join(s['source'] + ' ' + s['location'] for s in sources)}): "
                            "results of different sources are never aggregated together")
    return any(s["simulated"] for s in sources)


def run_provenance(index: pd.DataFrame, results_dir, config_digest: str, inputs: dict) -> dict:
    """provenance.json: the companion of cm_offsets.csv.

    Sources, every Level-1 file read (sha256), the other inputs (SOE, the trims table of
    each satellite, truth), the run's config digest and the code version.

    Parameters
    ----------
    index : pandas.DataFrame
        The events index, with an ``event_id`` column.
    results_dir : str or path-like
        The results directory holding ``events/<event_id>/inputs.json``.
    config_digest : str
        Digest of the run's config (`provenance.digest` of `provenance.run_config`).
    inputs : dict
        Name -> path, or name -> {satellite: path}; paths that are empty or not files are
        left out.

    Returns
    -------
    provenance : dict
        ``sources`` (`recorded_sources`), ``config_digest``, ``code``
        (`provenance.code_version`), ``inputs`` (name -> `provenance.file_identity`, or
        name -> {satellite: identity}) and ``events`` (event id -> its recorded ``source`` and
        ``level1`` identities).
    """
    from cmoffset.steps.provenance import code_version, file_identity

    def ident(v):
        if isinstance(v, dict):
            return {k: file_identity(p) for k, p in v.items() if p and Path(p).is_file()}
        return file_identity(v)

    events = {}
    for eid in index["event_id"]:
        p = Path(results_dir) / "events" / eid / "inputs.json"
        doc = json.loads(p.read_text()) if p.exists() else {}
        events[eid] = {"source": doc.get("source"), "level1": doc.get("identities", {})}
    return {"sources": recorded_sources(index, results_dir), "config_digest": config_digest,
            "code": code_version(),
            "inputs": {k: ident(v) for k, v in inputs.items()
                       if isinstance(v, dict) or (v and Path(v).is_file())},
            "events": events}


def load_truth(truth_json, simulated: bool) -> dict | None:
    """The simulated mission's truth.json, only when the results are simulated.

    Parameters
    ----------
    truth_json : str or path-like or None
        Path of truth.json.
    simulated : bool
        Whether the results are simulated (`single_source`).

    Returns
    -------
    truth : dict or None
        The parsed truth, or None when the results are not simulated or the file does not
        exist.
    """
    if simulated and truth_json and Path(truth_json).is_file():
        return json.loads(Path(truth_json).read_text())
    return None


def figure_event(cfg: dict, index: pd.DataFrame) -> str:
    """The event whose Fig. 2-5 the report shows.

    Config ``figure_event`` (the paper's is 2018-06-06) when it is one of the events, else
    the first event (the aggregate rule's choice of inputs).

    Parameters
    ----------
    cfg : dict
        The configuration (reads ``figure_event``).
    index : pandas.DataFrame
        The events index, with an ``event_id`` column (at least one row).

    Returns
    -------
    event_id : str
        The event id.
    """
    ids = list(index["event_id"])
    return cfg.get("figure_event") if cfg.get("figure_event") in ids else ids[0]


def copy_event_figures(events_dir, event_id: str, figures_dir) -> list[str]:
    """Fig. 2-5 of ``event_id`` into the run's figures.

    A page saying why is drawn in place of a figure the event did not make
    (`plots.placeholder_figure`).

    Parameters
    ----------
    events_dir : str or path-like
        The results directory that holds ``events/<event_id>/figures/`` (not the
        ``events`` directory itself).
    event_id : str
        The figure event (`figure_event`).
    figures_dir : str or path-like
        The run's figures directory.

    Returns
    -------
    copied : list of str
        The stems (of `EVENT_FIGURES`) that were copied, not replaced by a placeholder.
    """
    done = []
    for stem in EVENT_FIGURES:
        if copy_figure(Path(events_dir) / "events" / event_id / "figures" / stem, Path(figures_dir) / stem):
            done.append(stem)
        else:
            placeholder_figure(Path(figures_dir) / stem, f"{stem}: event {event_id} produced no such figure")
    return done


def fig6_methods(cm: pd.DataFrame, truth) -> tuple:
    """The methods Fig. 6 shows: acc (and acc_cal when calibrated), truth on simulated data.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets.csv, with a ``method`` column.
    truth : dict or None
        The simulated truth (`load_truth`); falsy on real data.

    Returns
    -------
    methods : tuple of str
        ("acc_cal",) if any acc_cal row, then "acc", then "truth" if ``truth``.
    """
    methods = ("acc", "truth") if truth else ("acc",)
    if (cm["method"] == "acc_cal").any():
        methods = ("acc_cal",) + methods
    return methods


def degraded_satellites(events: pd.DataFrame) -> dict[str, list[str]]:
    """The events solved with a degraded accelerometer, per satellite.

    Parameters
    ----------
    events : pandas.DataFrame
        events.csv, with ``event_id``, ``satellite`` and ``status`` columns.

    Returns
    -------
    degraded : dict
        Satellite (str) -> list of the event ids with status ``degraded``; satellites
        without such events are left out.
    """
    deg = events[events["status"] == "degraded"]
    return {str(s): list(g["event_id"]) for s, g in deg.groupby(deg["satellite"].astype(str))}


def degradation_warnings(events: pd.DataFrame) -> list[str]:
    """The report's banners: one per satellite with events on a degraded accelerometer.

    Parameters
    ----------
    events : pandas.DataFrame
        events.csv, with ``event_id``, ``satellite``, ``start`` (ISO, GPS) and ``status``
        columns.

    Returns
    -------
    warnings : list of str
        One line per such satellite: how many of its events are degraded and why
        (`aggregate.acc_degradation_warning` at its first degraded event).
    """
    from cmoffset.mission.aggregate import acc_degradation_warning
    from cmoffset.timeutil import iso_to_gps

    out = []
    for sat, ids in degraded_satellites(events).items():
        first = events.loc[events["event_id"] == ids[0], "start"].iloc[0]
        reason = acc_degradation_warning(sat, iso_to_gps(str(first)))
        out.append(f"GRACE-FO {sat}: {len(ids)} of {int((events['satellite'].astype(str) == sat).sum())} events "
                   f"solved with a DEGRADED ACCELEROMETER — {reason}. Its offsets, comparisons and Fig. 6-7 "
                   "panels are shown for completeness only.")
    return out


def missing_events_note(events: pd.DataFrame) -> list[str]:
    """A note on the events without a usable ACC solution (status other than ok / degraded).

    Parameters
    ----------
    events : pandas.DataFrame
        events.csv, with ``event_id``, ``status`` and ``reason`` columns.

    Returns
    -------
    notes : list of str
        Empty when every event is usable; else one line listing the others with their
        status and reason.
    """
    bad = events[~events["status"].isin(["ok", "degraded"])]
    if bad.empty:
        return []
    return [f"{len(bad)} of {len(events)} events have no usable ACC solution: "
            + "; ".join(f"{e} ({s}{': ' + r if r else ''})"
                        for e, s, r in zip(bad["event_id"], bad["status"], bad["reason"]))]


def reference_notes(sce_report, jpl_file, trims_source: str) -> list[str]:
    """The report's notes on where the events, the trims and the JPL values came from, and what failed.

    Parameters
    ----------
    sce_report : str or path-like or dict or None
        The events step's ``sce.json`` (or its contents): unreadable CoM paragraphs of the SCE,
        the checks of its trims against ``trims_files`` and the SOE's MTEA records.
    jpl_file : str or path-like or None
        The jpl_file used; None or '' when none was given.
    trims_source : str
        Where the run's trims came from (:func:`cmoffset.mission.aggregate.run_trims`).

    Returns
    -------
    notes : list of str
        One line each: the events' source, the trims' source and each disagreement found, the
        SCE paragraphs that could not be read (with their lines), the JPL reference (or that it
        is left out).
    """
    doc = sce_report
    if doc is not None and not isinstance(doc, dict):
        p = Path(doc)
        doc = json.loads(p.read_text()) if p.is_file() else None
    notes = []
    if doc is not None:
        notes.append(f"Events: the CoM calibration campaigns of the spacecraft-events log ({doc.get('sce')}, "
                     f"{doc.get('n_campaigns', 0)} campaign paragraphs); GRACE-FO's SOE has no calibration records.")
        cov = doc.get("coverage") or {}
        if cov:
            notes.append("Coverage (each check only within both documents' reach): "
                         + "; ".join(str(v) if not isinstance(v, dict) else "; ".join(map(str, v.values()))
                                     for v in cov.values()) + ".")
        bad = doc.get("unparsed") or []
        if bad:
            notes.append(f"{len(bad)} SCE passage(s) about a CoM calibration or a trim could not be read; no campaign "
                         "was dropped for it (an entry without readable times is searched over its day): "
                         + "; ".join(f"line {u['line']}: {str(u['reason'])[:120]}" for u in bad[:10])
                         + (" ..." if len(bad) > 10 else ""))
        odd = doc.get("warnings") or []
        if odd:
            notes.append(f"{len(odd)} SCE time(s) contradict their paragraph (kept, with the reason): "
                         + "; ".join(f"line {u['line']}: {str(u['reason'])[:140]}" for u in odd[:10])
                         + (" ..." if len(odd) > 10 else ""))
        day = doc.get("events_times_from_day") or []
        if day:
            notes.append(f"{len(day)} event(s) whose times the log does not give were searched over their day(s) "
                         f"(events.csv times_from = day): {', '.join(day)}.")
        for sat, chk in sorted((doc.get("trims") or {}).items()):
            ratio = chk.get("mte_um_per_mm")
            if ratio:
                notes.append(f"GRACE-FO {sat}: MTE ratio {float(ratio['um_per_mm']):.4f} ± {float(ratio['spread']):.4f} "
                             f"µm per mm of trim-mass travel ({ratio.get('source')}, {ratio.get('n_pairs', 0)} pair(s)); "
                             f"the trims are from {', '.join(chk.get('sources') or []) or 'none'}.")
            for key, what in (("against_trims_files", "the trims table"), ("against_soe_mtea", "the SOE's MTEA records"),
                              ("mtea_against_sce_um", "the SCE's stated µm")):
                msgs = chk.get(key)
                if msgs:
                    notes.append(f"GRACE-FO {sat}: the trims disagree with {what}: " + "; ".join(msgs[:10]))
                elif msgs is not None:
                    notes.append(f"GRACE-FO {sat}: the {chk.get('n_trims', 0)} trim day(s) agree with {what} where "
                                 "both reach.")
    notes.append(f"Trims: {trims_source}.")
    if jpl_file:
        notes.append(f"JPL reference: the user's table {jpl_file}.")
    else:
        notes.append("JPL reference: none given (config jpl_file). GRACE-FO's archive publishes no JPL CoM values "
                     "(the SOE's only VCM record is the all-zero default), so the acc-jpl comparison and the JPL "
                     "series of Fig. 7 are left out; the jpl rows of cm_offsets.csv say 'unavailable'.")
    return notes


def summary_lines(cm, comparison, events) -> list[str]:
    """The report's summary, per satellite.

    Events solved, the mean 1σ of the acc solutions (status ok), and the RMS of acc
    against SCA1B (all events), JPL (the subset before the paper's cut) and the truth (all
    events), beside the paper's values (C's) where the table has them.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets.csv (``method``, ``status``, ``satellite``, ``sigma_x_um`` ...,
        µm).
    comparison : pandas.DataFrame
        comparison.csv (``pair``, ``subset``, ``rms_um``, ``paper_rms_um``,
        ``n_events`` and, for several satellites, ``satellite``), three rows (x, y, z) per
        pair and subset.
    events : pandas.DataFrame
        events.csv (``satellite``, ``status``).

    Returns
    -------
    lines : list of str
        The summary lines, satellites in sorted order.
    """
    lines = []
    for sat in sorted(events["satellite"].astype(str).unique()):
        ev = events[events["satellite"].astype(str) == sat]
        n_ok = int(ev["status"].isin(["ok", "degraded"]).sum())
        deg = int((ev["status"] == "degraded").sum())
        lines.append(f"GRACE-FO {sat}: {n_ok} of {len(ev)} events solved from ACC1A alone"
                     + (f" ({deg} with a DEGRADED accelerometer)." if deg else "."))
        acc = cm[(cm["method"] == "acc") & (cm["status"] == "ok") & (cm["satellite"].astype(str) == sat)]
        if len(acc):
            s = acc[["sigma_x_um", "sigma_y_um", "sigma_z_um"]].mean().values
            lines.append(f"GRACE-FO {sat}: mean 1σ (SRF x, y, z): [{s[0]:.1f}, {s[1]:.1f}, {s[2]:.1f}] µm "
                         "(paper, C: better than 10 µm).")
        comp = comparison[comparison["satellite"].astype(str) == sat] if "satellite" in comparison else comparison
        for pair, subset in (("acc-sca1b", "all"), ("acc-jpl", None), ("acc-truth", "all")):
            sub = comp[comp["pair"] == pair]
            sub = sub[sub["subset"] == subset] if subset else sub[sub["subset"].str.startswith("before")]
            if len(sub) == 3 and sub["n_events"].max() > 0:
                r = sub["rms_um"].values
                paper = sub["paper_rms_um"].values
                ref = (f" (paper: [{paper[0]:.1f}, {paper[1]:.1f}, {paper[2]:.1f}])"
                       if np.all(np.isfinite(paper)) else "")
                lines.append(f"GRACE-FO {sat}: RMS {pair} ({sub['subset'].iloc[0]}, {sub['n_events'].max()} events): "
                             f"[{r[0]:.1f}, {r[1]:.1f}, {r[2]:.1f}] µm{ref}.")
    return lines
