"""results/report.html: every figure and table on one page, our numbers beside the paper's."""

from __future__ import annotations

import base64
import datetime as dt
import html
from pathlib import Path

import pandas as pd

from cmoffset.version import __version__
from cmoffset.atomic import copy_file_atomic, write_figure_atomic, write_text_atomic

CAPTIONS = {
    "fig2": "Spectral density of the linear accelerations before and after the Butterworth cascade "
            "(first high-latitude roll of the figure event; paper Fig. 2).",
    "fig3": "Linear accelerations of the first high-latitude roll, detrended and filtered (paper Fig. 3).",
    "fig4": "ACC angular accelerations of the first low-latitude pitch, detrended and filtered (paper Fig. 4).",
    "fig5": "Angular accelerations from the ACC and from SCA1B quaternions (eq. 6), same filter (paper Fig. 5).",
    "fig6": "CoM offset per event from ACC data alone, 1σ (residual-correlation aware), with the commanded "
            "trim steps taken out (d − Σ trims so far) so that the µm scatter shows; each satellite's trims "
            "dashed with their amounts; one column per satellite (paper Fig. 6).",
    "fig7": "ACC1A, SCA1B and JPL CoM offsets over the whole span, trim steps taken out; the events after "
            "the paper's JPL comparison (paper.jpl_before, 2021-10) on a grey background; one column per "
            "satellite (paper Fig. 7).",
}

CSS = """
body{font-family:system-ui,sans-serif;max-width:1050px;margin:2em auto;color:#222;line-height:1.4}
h1{font-size:1.5em} h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:1.8em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0} td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}
th{background:#f2f2f2} td:first-child,th:first-child{text-align:left}
.banner{background:#b00020;color:#fff;font-weight:bold;padding:.6em 1em;font-size:1.1em;margin-bottom:1em}
.degraded{background:#e65100;color:#fff;font-weight:bold;padding:.6em 1em;font-size:1.05em;margin-bottom:1em}
.warn{background:#fff3cd;border:1px solid #e0c36c;padding:.5em 1em}
figure{margin:1em 0} figure img{max-width:100%} figcaption{font-size:.85em;color:#444}
"""


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{path.stem}" src="data:image/png;base64,{data}">'


def _table(df: pd.DataFrame, floatfmt: str = "{:.2f}") -> str:
    if df is None or len(df) == 0:
        return "<p><em>(empty)</em></p>"
    return df.to_html(index=False, na_rep="–", float_format=lambda v: floatfmt.format(v), border=0, escape=True)


def _provenance_html(prov: dict) -> str:
    """Where the numbers come from: sources, code, config digest, Level-1 files read."""
    code = prov.get("code", {})
    rows = [("code", f"{code.get('package', 'cmoffset')} {code.get('version', '')} "
                     f"{code.get('git_describe', '')} (code digest {code.get('code_digest', '')[:16]})"),
            ("config digest", prov.get("config_digest", ""))]
    for s in prov.get("sources", []):
        rows.append(("source", f"{s.get('source')}: {s.get('location')} (cache tag {s.get('tag')})"))
    for k, ident in prov.get("inputs", {}).items():
        per = ident if "sha256" not in ident else {"": ident}     # trims: one table per satellite
        for sat, i in per.items():
            rows.append((f"{k} {sat}".strip(), f"{i['name']} ({i['size']} B, sha256 {i['sha256']})"))
    files = [(eid, ident) for eid, ev in prov.get("events", {}).items()
             for v in (ev.get("level1") or {}).values() for ident in v if ident]
    rows.append(("Level-1 files", f"{len(files)} files read (below; also in provenance.json)"))
    body = "".join(f"<tr><td>{html.escape(k)}</td><td style='text-align:left'>{html.escape(str(v))}</td></tr>"
                   for k, v in rows)
    listing = "".join(f"<tr><td>{html.escape(eid)}</td><td style='text-align:left'>{html.escape(i['name'])}</td>"
                      f"<td>{i['size']}</td><td style='text-align:left'><code>{i['sha256']}</code></td></tr>"
                      for eid, i in files)
    return (f"<h2>Provenance</h2><table>{body}</table><details><summary>Level-1 files read "
            f"(sha256)</summary><table><tr><th>event</th><th>file</th><th>bytes</th><th>sha256</th></tr>"
            f"{listing}</table></details>")


#: the figures a scientist looks for first (the mission's d(t)), then the method's (the figure event)
LEAD_FIGURES = ("fig6", "fig7")
METHOD_FIGURES = ("fig2", "fig3", "fig4", "fig5")
#: the methods of the side-by-side table, in order, and their heads
SIDE_BY_SIDE_METHODS = {"acc": "ACC", "acc_cal": "ACC calibrated", "sca1b": "SCA1B", "jpl": "JPL"}


def offsets_side_by_side(cm: pd.DataFrame, methods=tuple(SIDE_BY_SIDE_METHODS)) -> pd.DataFrame:
    """The per-event offsets as one row per event, the methods side by side: ``d ± σ`` per SRF axis.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets.csv rows (``event_id, satellite, method, epoch, x_um .. z_um, sigma_x_um ..
        sigma_z_um, status``; µm, SRF).
    methods : sequence of str, optional
        The methods shown, in order (those without any row are left out).

    Returns
    -------
    pandas.DataFrame
        ``event``, ``epoch (GPS)``, then per method and axis a column ``<method> x`` .. holding
        ``d ± σ`` (µm, one decimal; ``d`` alone without a σ, ``–`` without a value, the status
        where it is not ok), in the events' order of ``cm``.
    """
    if cm is None or not len(cm):
        return pd.DataFrame()
    present = [m for m in methods if (cm["method"] == m).any()]
    rows = []
    for eid, g in cm.groupby("event_id", sort=False):
        row = {"event": eid, "epoch (GPS)": str(g["epoch"].iloc[0])}
        for m in present:
            r = g[g["method"] == m]
            for a in "xyz":
                row[f"{SIDE_BY_SIDE_METHODS.get(m, m)} {a}"] = _d_pm_sigma(r.iloc[0], a) if len(r) else "–"
        rows.append(row)
    return pd.DataFrame(rows)


def _d_pm_sigma(r, axis: str) -> str:
    d, s = r.get(f"{axis}_um"), r.get(f"sigma_{axis}_um")
    if d is None or pd.isna(d):
        status = str(r.get("status") or "")
        return status.split(":")[0] if status and status != "ok" else "–"
    return f"{d:.1f} ± {s:.1f}" if s is not None and not pd.isna(s) else f"{d:.1f}"


def figures_html(figures_dir, stems) -> str:
    """The figures ``stems`` of ``figures_dir``, embedded with their captions (a missing one said so).

    Parameters
    ----------
    figures_dir : str or Path
        Directory of ``<stem>.png``.
    stems : sequence of str
        E.g. ``("fig6", "fig7")``.

    Returns
    -------
    str
        HTML: one ``<figure>`` per stem (PNG as base64, caption from :data:`CAPTIONS`).
    """
    parts = []
    for stem in stems:
        png = Path(figures_dir) / f"{stem}.png"
        cap = CAPTIONS.get(stem, "")
        if png.exists():
            parts.append(f"<figure id='{stem}'>{_img(png)}<figcaption><b>{stem}</b>: {html.escape(cap)} "
                         f"(PDF: figures/{stem}.pdf)</figcaption></figure>")
        else:
            parts.append(f"<p class='warn'>{stem} missing</p>")
    return "\n".join(parts)


def _windows_missing_html(table: pd.DataFrame) -> str:
    """Per event, the manoeuvres the log or MAG1B name that its solution lacks, and why."""
    head = "<h2>Manoeuvres without a window in the solution</h2>"
    if table is None or len(table) == 0:
        return head + "<p>none: every manoeuvre the SCE log or MAG1B names is in its event's solution</p>"
    items = []
    for eid, rows in table.groupby("event_id", sort=False):
        lis = "".join(f"<li>{html.escape(str(r['time']))} {html.escape(str(r['kind']))} "
                      f"({html.escape(str(r['source']))}): {html.escape(str(r['cause']))}</li>" for _, r in rows.iterrows())
        items.append(f"<p><b>{html.escape(str(eid))}</b> ({len(rows)})</p><ul>{lis}</ul>")
    return head + "".join(items)


def write_report(path, *, figures_dir, tables: dict[str, pd.DataFrame], simulated: bool,
                 notes: list[str] = (), summary: list[str] = (), title="cmoffset report",
                 provenance: dict | None = None, warnings: list[str] = (),
                 windows_missing: pd.DataFrame | None = None) -> Path:
    """Write the one-page HTML report atomically; figures are embedded (self-contained).

    The page leads with what a scientist looks for: a SIMULATED DATA banner when ``simulated``,
    the title, the ``warnings`` banners, a line on the code version and the method, the summary,
    Fig. 6-7 (the mission's d(t)), the offsets per event with the methods side by side
    (:func:`offsets_side_by_side`), Fig. 2-5 (the method on the figure event); then the tables
    (comparison, trims, trim_advice, table2, table1, events, cm_offsets folded, those given), the
    notes (checks and sources) and the provenance. Figures are PNG embedded as base64 with their
    `CAPTIONS` (a missing one is said to be missing).

    Parameters
    ----------
    path : str or Path
        The HTML file to write (``results/report.html``).
    figures_dir : str or Path
        Directory of the figures ``fig2.png`` ... ``fig7.png``.
    tables : dict of pandas.DataFrame
        Table name -> table; the names shown are comparison, trims, trim_advice, table2,
        table1, cm_offsets and events (others are ignored).
    simulated : bool
        The results come from simulated data (the banner).
    notes : list of str, optional
        Notes (the checks and where the inputs came from), shown after the tables; default none.
    summary : list of str, optional
        The summary bullet points; default none.
    title : str, optional
        Page title; default "cmoffset report".
    provenance : dict, optional
        provenance.json (`mission_results.run_provenance`); default None: no provenance
        section.
    warnings : list of str, optional
        Banners under the title (e.g. a satellite's degraded accelerometer); default none.
    windows_missing : pandas.DataFrame, optional
        The manoeuvres the log or MAG1B name that the solutions lack
        (:func:`cmoffset.mission.aggregate.windows_missing_table`: event_id, time, kind, source,
        cause), listed per event after the tables; default None: no such list.

    Returns
    -------
    path : Path
        The file written.
    """
    path = Path(path)
    figures_dir = Path(figures_dir)
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
             f"<style>{CSS}</style></head><body>"]
    if simulated:
        parts.append("<div class='banner'>SIMULATED DATA — every number on this page comes from the "
                     "embedded simulated mission (the recorded source of the inputs, or the simulator's "
                     "mark in their headers), not from GRACE-FO measurements.</div>")
    parts.append(f"<h1>{html.escape(title)}</h1>")
    for w in warnings:
        parts.append(f"<div class='degraded'>{html.escape(w)}</div>")
    parts.append(f"<p>cmoffset {__version__}, made {dt.datetime.now(dt.timezone.utc):%Y-%m-%d %H:%M} UTC. "
                 "Method: Liu et al. (2024), CoM offset from ACC1A data alone (Butterworth cascade, "
                 "eq. 5 design matrix, weighted least squares eq. 7-10).</p>")
    # what a scientist looks for first: the summary, the mission's d(t), the offsets per event
    if summary:
        parts.append("<h2>Summary</h2><ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in summary) + "</ul>")
    parts.append("<h2>The CoM offset over the mission (Fig. 6-7)</h2>" + figures_html(figures_dir, LEAD_FIGURES))
    if "cm_offsets" in tables:
        parts.append("<h2>CoM offsets per event (SRF, µm, d ± 1σ)</h2>"
                     + _table(offsets_side_by_side(tables["cm_offsets"])))
    parts.append("<h2>The method on the figure event (Fig. 2-5)</h2>" + figures_html(figures_dir, METHOD_FIGURES))
    order = ["comparison", "trims", "trim_advice", "table2", "table1", "events", "cm_offsets"]
    heads = {"comparison": "RMS differences (ours beside the paper's)", "trims": "Trims: commanded vs estimated jump",
             "trim_advice": "Trim advice: the MTEA move that nulls d at the last event (trim_advice.csv)",
             "table2": "Table 2: CoM trim events", "table1": "Table 1: manoeuvre scheme",
             "cm_offsets": "Every offset, one row per event and method (cm_offsets.csv)", "events": "Events"}
    for key in order:
        if key in tables:
            body = _table(tables[key])
            if key == "cm_offsets":
                body = f"<details><summary>{len(tables[key])} rows</summary>{body}</details>"
            parts.append(f"<h2>{heads[key]}</h2>{body}")
    if notes:
        parts.append("<h2>Checks and sources</h2>")
    for n in notes:
        parts.append(f"<p class='warn'>{html.escape(n)}</p>")
    if windows_missing is not None:
        parts.append(_windows_missing_html(windows_missing))
    if provenance:
        parts.append(_provenance_html(provenance))
    parts.append("</body></html>")
    return write_text_atomic(path, "\n".join(parts))


def copy_figure(src_stem: Path, dst_stem: Path) -> bool:
    """Copy an event's figure: PNG, and PDF when it was made (else the PNG is put in a PDF).

    Each file is written atomically (:func:`cmoffset.atomic.copy_file_atomic`,
    :func:`cmoffset.atomic.write_figure_atomic`).

    Parameters
    ----------
    src_stem : Path
        Source path without suffix (``.../figures/fig3``).
    dst_stem : Path
        Target path without suffix; its directory must exist.

    Returns
    -------
    copied : bool
        False (nothing written) when the source PNG does not exist, else True.
    """
    png = src_stem.with_suffix(".png")
    if not png.exists():
        return False
    for ext in ("png", "pdf"):
        src = src_stem.with_suffix(f".{ext}")
        dst = dst_stem.with_suffix(f".{ext}")
        if src.exists():
            copy_file_atomic(src, dst)
        else:
            import matplotlib.pyplot as plt

            img = plt.imread(png)
            fig = plt.figure(figsize=(img.shape[1] / 200, img.shape[0] / 200))
            fig.figimage(img, resize=False)
            write_figure_atomic(fig, dst.with_suffix(""), (ext,), bbox_inches=None, dpi=200)
    return True
