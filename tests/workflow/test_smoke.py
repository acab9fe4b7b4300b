"""One simulated CoM calibration event end to end through Snakemake and papermill (make smoke).

Checks the results contract (docs/outputs.md) and that the ACC-only estimate lies within 3σ
of the simulated truth on every SRF axis (3σ: the two-sided 99.7 % bound of a Gaussian
error with the reported, residual-correlation-aware σ).
"""

import json

import pandas as pd

def test_results_contract(smoke_run):
    res = smoke_run / "results"
    for name in ("events.csv", "cm_offsets.csv", "comparison.csv", "trims.csv", "report.html", "cm_timeseries.csv"):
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
                        ("trims.csv", "UTC"), ("figures/table2.csv", "UTC")):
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


def test_the_run_forks_its_kernels_from_one_server(smoke_run):
    """A local run starts one kernel server (onstart) and stops it; the event's and the aggregate's
    chains, their kernels and the fetch step are forked from it (cmoffset.workflow.kernels,
    cmoffset.workflow.warm), each counted in its log."""
    import re

    res = smoke_run / "results"
    chains = sorted((res / "logs" / "event").glob("*.log")) + [res / "logs" / "aggregate.chain.log"]
    fetches = sorted((res / "logs" / "fetch").glob("*.log"))
    for log in chains:
        assert "forked by the kernel server" in log.read_text(), log.name
    server_logs = list((smoke_run / ".snakemake" / "log").glob("*.kernels"))
    assert len(server_logs) == 1
    text = server_logs[0].read_text()
    ended = {what: len(re.findall(rf"{what} \d+ for \d+ ended: ", text))
             for what in ("kernel", "cmoffset.workflow.chain", "cmoffset.workflow.cli")}
    assert ended == {"kernel": len(chains), "cmoffset.workflow.chain": len(chains),
                     "cmoffset.workflow.cli": len(fetches)}
    assert "ready:" in text and f"stopped; {sum(ended.values())} processes forked" in text
