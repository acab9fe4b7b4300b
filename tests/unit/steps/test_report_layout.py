"""The report leads with what a scientist looks for (summary, Fig. 6-7, the offsets per event side by
side, Fig. 2-5, then the tables, checks and provenance), and the figures' helpers."""

from __future__ import annotations

import re
import shutil
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from cmoffset.steps import plots, report  # noqa: E402


def _cm():
    rows = []
    for eid, ep in (("C_2018-06-06", "2018-06-06T12:46:18"), ("C_2019-01-10", "2019-01-10T03:00:00")):
        for m, d in (("acc", 99.68), ("acc_cal", 100.21), ("sca1b", 100.51), ("jpl", 99.92)):
            failed = eid == "C_2019-01-10" and m == "acc"
            rows.append({"event_id": eid, "satellite": "C", "method": m, "epoch": ep, "frame": "SRF",
                         "x_um": np.nan if failed else d, "y_um": -98.19, "z_um": 44.94,
                         "sigma_x_um": np.nan if (failed or m == "jpl") else 1.93,
                         "sigma_y_um": np.nan if m == "jpl" else 0.97, "sigma_z_um": np.nan if m == "jpl" else 1.44,
                         "n_windows": 7, "status": "failed: bad row" if failed else "ok"})
    return pd.DataFrame(rows)


def test_offsets_side_by_side_is_one_row_per_event_with_d_pm_sigma():
    tab = report.offsets_side_by_side(_cm())
    assert list(tab["event"]) == ["C_2018-06-06", "C_2019-01-10"]
    assert list(tab.columns)[:5] == ["event", "epoch (GPS)", "ACC x", "ACC y", "ACC z"]
    assert len(tab.columns) == 2 + 4 * 3
    row = tab.iloc[0]
    assert row["ACC x"] == "99.7 ± 1.9" and row["ACC calibrated x"] == "100.2 ± 1.9" and row["JPL x"] == "99.9"
    assert tab.iloc[1]["ACC x"] == "failed"


def _figures(folder):
    folder.mkdir()
    for stem in ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7"):
        fig, ax = plt.subplots(figsize=(1, 1))
        ax.set_title(stem)
        fig.savefig(folder / f"{stem}.png")
        plt.close(fig)
    return folder


def _report(tmp_path):
    cm = _cm()
    tables = {"comparison": pd.DataFrame({"pair": ["acc-sca1b"], "rms_um": [1.0]}), "cm_offsets": cm,
              "events": pd.DataFrame({"event_id": ["C_2018-06-06"], "status": ["ok"]}),
              "trim_advice": pd.DataFrame({"satellite": ["C"], "kind": ["advice"], "move_mm": [1.5]})}
    return report.write_report(tmp_path / "report.html", figures_dir=_figures(tmp_path / "figures"), tables=tables,
                               simulated=True, notes=["a check"], summary=["2 of 2 events solved"],
                               provenance={"code": {}, "config_digest": "abc"})


def test_report_leads_with_the_summary_and_the_missions_figures(tmp_path):
    text = _report(tmp_path).read_text()
    pos = {k: text.index(v) for k, v in {
        "summary": "<h2>Summary", "fig6": "<figure id='fig6'", "fig7": "<figure id='fig7'",
        "side": "d ± 1σ", "fig2": "<figure id='fig2'", "fig5": "<figure id='fig5'",
        "comparison": "RMS differences", "advice": "Trim advice", "checks": "Checks and sources",
        "provenance": "<h2>Provenance"}.items()}
    assert list(sorted(pos, key=pos.get)) == ["summary", "fig6", "fig7", "side", "fig2", "fig5", "comparison",
                                               "advice", "checks", "provenance"]
    assert pos["fig7"] < text.index("<table")                      # the figures above the first table
    assert re.search(r"<details><summary>8 rows</summary>", text)  # the 100-row table folded


def _browser():
    return next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)


@pytest.mark.skipif(_browser() is None, reason="no headless Chromium installed (Debian: apt-get install chromium)")
def test_report_in_a_real_browser_shows_the_figures_above_the_first_table(tmp_path):
    page = _report(tmp_path)
    dom = subprocess.run([_browser(), "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom", page.as_uri()],
                         capture_output=True, text=True, timeout=120).stdout
    assert "<figure id=\"fig6\"" in dom and dom.index("<figure id=\"fig6\"") < dom.index("<table")
    shot = tmp_path / "shot.png"
    subprocess.run([_browser(), "--headless", "--no-sandbox", "--disable-gpu", f"--screenshot={shot}",
                    "--window-size=1100,1400", page.as_uri()], capture_output=True, timeout=120)
    assert shot.stat().st_size > 10_000


def test_trim_steps_are_the_commanded_trims_so_far():
    trims = pd.DataFrame({"date": ["2018-07-18", "2018-07-24", "2020-02-06"], "axis": ["y", "z", "x"],
                          "amount_um": [103.0, -30.0, -113.0]})
    # epochs on the GPS scale: 00:00:00 GPS of 2018-07-18 is 18 s before its UTC day starts
    ep = pd.to_datetime(["2018-07-18T00:00:00", "2018-07-18T00:00:19", "2019-01-01T00:00:00", "2021-01-01T00:00:00"])
    assert list(plots.trim_steps_um(ep, trims, "y")) == [0.0, 103.0, 103.0, 103.0]
    assert list(plots.trim_steps_um(ep, trims, "x")) == [0.0, 0.0, 0.0, -113.0]
    assert list(plots.trim_steps_um(ep, None, "x")) == [0.0] * 4


def test_fig2_keeps_the_passband_in_view():
    f = np.linspace(0, 5, 501)[1:]
    before = np.full(f.size, 1e-8)
    after = before * np.exp(-np.log(f * 12) ** 2 / 0.3) + 1e-18      # the stop band down to 1e-18
    lo, hi = plots.passband_limits(f, before, after, 1 / 12)
    band = (f >= 1 / 36) & (f <= 0.25)
    assert lo == pytest.approx(after[band].min() * 10 ** -1.5) and lo > 1e-15 and hi == pytest.approx(3e-8)


def test_fig2_title_window_is_in_utc():
    from cmoffset.timeutil import utc_to_gps

    t0 = utc_to_gps("2018-06-06T11:44:05")
    assert plots.utc_window("roll", t0, t0 + 180) == "roll 2018-06-06 11:44:05–11:47:05 UTC"
