"""One simulated CoM calibration event end to end through Snakemake and papermill (make smoke).

Checks the results contract (docs/outputs.md) and that the ACC-only estimate lies within 3σ
of the simulated truth on every SRF axis (3σ: the two-sided 99.7 % bound of a Gaussian
error with the reported, residual-correlation-aware σ).
"""

import json

import numpy as np
import pandas as pd
import pytest


def test_results_contract(smoke_run):
    res = smoke_run / "results"
    for name in ("events.csv", "cm_offsets.csv", "comparison.csv", "trims.csv", "report.html", "cm_timeseries.csv",
                 "vcm_records.txt", "trim_advice.csv"):
        assert (res / name).stat().st_size > 0, name
    for fig in ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7"):
        for ext in ("png", "pdf"):
            assert (res / "figures" / f"{fig}.{ext}").stat().st_size > 1000, f"{fig}.{ext}"
    cm = pd.read_csv(res / "cm_offsets.csv")
    assert list(cm.columns) == ["event_id", "satellite", "method", "epoch", "frame", "x_um", "y_um", "z_um",
                                "sigma_x_um", "sigma_y_um", "sigma_z_um", "n_windows", "status", "time_scale"]
    # every table with time columns names their scale (epochs GPS, trim dates UTC days)
    assert set(cm["time_scale"]) == {"GPS"}
    for name, scale in (("events.csv", "GPS"), ("cm_timeseries.csv", "GPS"), ("events/index.csv", "GPS"),
                        ("trims.csv", "UTC"), ("figures/table2.csv", "UTC"), ("trim_advice.csv", "UTC")):
        tab = pd.read_csv(res / name)
        assert list(tab.columns)[-1] == "time_scale" and set(tab["time_scale"]) <= {scale}, name
    assert "time_scale" not in pd.read_csv(res / "comparison.csv").columns
    assert set(cm["method"]) == {"acc", "acc_cal", "sca1b", "jpl"}
    eid = cm["event_id"].iloc[0]
    edir = res / "events" / eid
    for name in ("windows.csv", "windows.json", "filtered.nc", "estimate.json", "01_filter.ipynb",
                 "02_spectra.ipynb", "03_estimate.ipynb"):
        assert (edir / name).exists(), name
    assert "SIMULATED DATA" in (res / "report.html").read_text()


def test_results_say_where_they_come_from(smoke_run):
    """estimate.json, provenance.json and the report record the source, the sha256 of every
    Level-1 file read, the config digest and the code version."""
    import hashlib

    res = smoke_run / "results"
    eid = pd.read_csv(res / "events.csv")["event_id"].iloc[0]
    est = json.loads((res / "events" / eid / "estimate.json").read_text())
    inputs = json.loads((res / "events" / eid / "inputs.json").read_text())
    p = est["provenance"]
    assert p["source"]["source"] == "synthetic" and p["source"]["location"] == str(smoke_run / "data" / "synthetic")
    assert len(p["config_digest"]) == 64 and len(p["code"]["code_digest"]) == 64
    for product in ("ACC1A", "SCA1B"):
        for path, ident in zip(inputs["files"][product], p["level1"][product]):
            assert hashlib.sha256(open(path, "rb").read()).hexdigest() == ident["sha256"]
    run = json.loads((res / "provenance.json").read_text())
    assert [s["source"] for s in run["sources"]] == ["synthetic"] and run["sources"][0]["simulated"]
    assert run["events"][eid]["level1"] == p["level1"]
    assert set(run["inputs"]) == {"soe", "sce_trims", "sce_report", "jpl_file", "trims", "truth"}
    html = (res / "report.html").read_text()
    assert run["config_digest"] in html and p["level1"]["ACC1A"][0]["sha256"] in html
    assert p["source"]["location"] in html


def test_estimate_within_three_sigma_of_truth(smoke_run):
    res = smoke_run / "results"
    truth = json.loads((smoke_run / "data" / "synthetic" / "truth.json").read_text())
    cm = pd.read_csv(res / "cm_offsets.csv")
    acc = cm[cm["method"] == "acc"].iloc[0]
    assert acc["status"] == "ok"
    t = {e["event_id"]: e for e in truth["events"]}[acc["event_id"]]
    for i, ax in enumerate("xyz"):
        err = acc[f"{ax}_um"] - t["d_srf_m"][i] * 1e6
        assert abs(err) < 3 * acc[f"sigma_{ax}_um"], (ax, err, acc[f"sigma_{ax}_um"])


def test_vcm_records_equal_cm_offsets_to_the_printed_digits(smoke_run):
    """vcm_records.txt, read by the project's SOE reader and by a plain split(), holds the acc and
    acc_cal offsets of cm_offsets.csv: the epoch's GPS second, metres to their 9 decimals."""
    from cmoffset.io.soe import read_soe
    from cmoffset.timeutil import iso_to_gps

    res = smoke_run / "results"
    cm = pd.read_csv(res / "cm_offsets.csv")
    want = cm[cm["method"].isin(["acc", "acc_cal"])].reset_index(drop=True)
    assert len(want) == 2 and want[["x_um", "y_um", "z_um"]].notna().all().all()
    soe = read_soe(res / "vcm_records.txt")
    lines = (res / "vcm_records.txt").read_text().splitlines()
    assert not soe.unparsed and len(soe.records) == len(lines) == len(want)
    for line, rec, (_, row) in zip(lines, soe.records.itertuples(), want.iterrows()):
        f = line.split()
        assert f[:4] == [f[0], "GRACEC", "VCM", "3"] and float(f[0]) == rec.time == iso_to_gps(row["epoch"])
        for k, a in enumerate("xyz"):
            assert float(f[4 + k]) == rec.values[k]
            assert abs(rec.values[k] * 1e6 - row[f"{a}_um"]) <= 0.5e-3 * (1 + 1e-9), (a, rec.values[k], row[f"{a}_um"])
        assert f"CoM offset {row['method']} event {row['event_id']}" in rec.comment


def test_trim_advice_nulls_the_simulated_truth_within_its_sigma(smoke_run):
    """At the (only) event, with the trims that follow it added, the advised MTEA move leaves of the
    simulated truth less than 3σ (σ of the move, in µm) on every SRF axis."""
    from cmoffset.timeutil import iso_to_gps

    res = smoke_run / "results"
    truth = json.loads((smoke_run / "data" / "synthetic" / "truth.json").read_text())
    adv = pd.read_csv(res / "trim_advice.csv")
    rows = adv[adv["kind"] == "advice"].set_index("axis")
    assert list(rows.index) == ["X", "Y", "Z"] and set(rows["method"]) == {"acc_cal"}
    eid = rows["events"].iloc[0]
    ev = {e["event_id"]: e for e in truth["events"]}[eid]
    t_ev = iso_to_gps(pd.read_csv(res / "cm_offsets.csv").set_index("event_id").loc[eid, "epoch"].iloc[0])
    d = np.array(ev["d_srf_m"]) * 1e6
    for tr in truth["trims_by_satellite"]["C"]:
        if tr["t_gps"] > t_ev:
            d["XYZ".index(tr["axis"])] += tr["amount_um"]
    # kappa from the run's trims (the simulated SOE's MTEA moves in whole MTE steps, their µm at the
    # ratio the simulated log's stated trims give): the simulator's ratio (the real log's,
    # cmoffset.io.soe.MTE_UM_PER_MM) to within the step rounding -- each of a day's two moves is
    # rounded to a whole step and the second is one step longer, 2 steps (0.005 mm) at most, over
    # the smallest trim day's travel (30 um / 8.29 = 3.6 mm)
    from cmoffset.io.soe import MTE_UM_PER_MM

    kappa = rows["um_per_mm"].iloc[0]
    assert rows["n_ratio_pairs"].iloc[0] == 4 and "trims table" in rows["ratio_from"].iloc[0]
    assert abs(kappa - MTE_UM_PER_MM) <= MTE_UM_PER_MM * 2 * 0.0025 / 3.6
    for i, a in enumerate("XYZ"):
        r = rows.loc[a]
        left = d[i] + r["commanded_um"]
        assert abs(left) < 3 * r["sigma_mm"] * kappa, (a, left, r["sigma_mm"] * kappa)
    past = adv[adv["kind"] == "past trim"]
    assert len(past) == len(pd.read_csv(res / "trims.csv"))
    # the past trims' moves: the run's trims table's mm, which are the SOE's MTEA moves of the day
    # (events.trims_from: mtea, source column)
    run = pd.read_csv(res / "events" / "trims_sce.csv")
    assert set(run["source"]) == {"mtea"}
    mm = {(d, a.upper()): m for d, a, m in zip(run["date"], run["axis"], run["mm"])}
    assert past["note"].str.contains("the trims table's mm").all()
    for _, r in past.iterrows():
        assert r["move_mm"] == pytest.approx(mm[(r["date"], str(r["axis"]).upper())], abs=1e-9)
