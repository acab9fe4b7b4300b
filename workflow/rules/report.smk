# Results in `snakemake --report report.zip`: every figure (PNG; the PDF beside it is the same
# figure) and every table (CSV) the workflow writes is marked with report(), with its rst caption
# under workflow/report/ (what it shows, which equation or figure of the paper, the units).
# Per-event items are filed under "Events" / <event id>, the mission's under "Mission".
# The hand-made results/report.html is written as before; this is the standard Snakemake report.

REPORT_DIR = REPO / "workflow" / "report"

#: caption stem (workflow/report/<stem>.rst) -> (label "item", label "content")
REPORT_ITEMS = {
    "fig2": ("Fig. 2", "linear acceleration spectral density before/after the Butterworth cascade"),
    "fig3": ("Fig. 3", "linear acceleration of a roll sub-manoeuvre, detrended and filtered"),
    "fig4": ("Fig. 4", "ACC angular acceleration of a pitch sub-manoeuvre, detrended and filtered"),
    "fig5": ("Fig. 5", "angular acceleration, ACC1A beside SCA1B"),
    "fig6": ("Fig. 6", "CoM offset over the mission, trims marked"),
    "fig7": ("Fig. 7", "CoM offset: ACC1A, SCA1B and JPL"),
    "table1": ("Table 1", "the manoeuvre scheme, paper beside this run"),
    "table2": ("Table 2", "CoM trim events"),
    "windows": ("windows", "the event's sub-manoeuvre windows"),
    "index": ("event index", "the events from the SCE (TN-01a_SCE.txt campaigns)"),
    "events": ("events", "events, windows and status"),
    "cm_offsets": ("CoM offsets", "offsets per event and method"),
    "comparison": ("comparison", "RMS differences between methods, the paper's beside"),
    "trims": ("trims", "commanded vs estimated jumps across the trims"),
    "trims_sce": ("SCE trims", "the trims the operators' log states, per UTC day and axis, with their checks"),
    "cm_timeseries": ("d(t)", "smoothed CoM offset time series"),
    "trim_advice": ("trim advice", "the MTEA move that nulls d at the last event, beside the past trims"),
}


def report_key(path):
    """The caption stem of a results file: its file stem, or the longest REPORT_ITEMS key the
    stem starts with followed by '_' (e.g. a per-satellite fig6_D.png); None if it has none."""
    stem = Path(str(path)).stem
    if stem in REPORT_ITEMS:
        return stem
    keys = [k for k in REPORT_ITEMS if stem.startswith(f"{k}_")]
    return max(keys, key=len) if keys else None


def reported(paths):
    """``paths`` (one or a list) with their figures (.png) and tables (.csv) marked for the
    report; per-event files (an {eid} wildcard in the path) go under Events / {eid}. A figure or
    table without a caption stays unmarked (tests/package/test_ecosystem.py fails on it)."""
    if isinstance(paths, (str, Path)):
        return _reported_one(str(paths))
    return [_reported_one(str(p)) for p in paths]


def _reported_one(path):
    key = report_key(path)
    if Path(path).suffix not in (".png", ".csv") or key is None:
        return path
    item, content = REPORT_ITEMS[key]
    per_event = "{eid}" in path
    kind = "Figures" if path.endswith(".png") else "Tables"
    return report(path, caption=str(REPORT_DIR / f"{key}.rst"),
                  category="Events" if per_event else "Mission",
                  subcategory="{eid}" if per_event else kind,
                  labels={"item": item, "content": content})
