"""A per-event failure is recorded as data: the event's outputs carry status "failed" and the
reason, the aggregate (an ordinary rule, no onerror path) marks the event and still runs, and
once the cause is mended a rerun completes the event.

(Snakemake does not rerun consumers of an intermediate file that is merely deleted while their
outputs are up to date, so the mend here is the windows step rerun for that event.)"""

import json

import pandas as pd
from workflow_util import REPO, snakemake


def test_failed_event_is_recorded_as_data_and_the_aggregate_still_runs(tmp_path):
    two = tmp_path / "two.yaml"
    two.write_text("source: synthetic\nmax_events: 2\nsimulation:\n  n_events: 2\n")
    res = tmp_path / "results"
    cfgs = (REPO / ".test" / "config-smoke.yaml", two)

    snakemake(tmp_path, "results/events/index.csv", configfiles=cfgs)
    first, second = pd.read_csv(res / "events" / "index.csv")["event_id"]
    snakemake(tmp_path, *(f"results/events/{e}/windows.csv" for e in (first, second)), configfiles=cfgs)
    broken = res / "events" / second / "windows.csv"
    broken.write_text("kind,axis,start,stop,score\nroll,z,not-a-time,1.0,1.0\n")

    snakemake(tmp_path, configfiles=cfgs)      # succeeds: the failure is data, not a crash
    est = json.loads((res / "events" / second / "estimate.json").read_text())
    assert est["status"] == "failed" and est["reason"]
    assert json.loads((res / "events" / first / "estimate.json").read_text())["status"] == "ok"
    events = pd.read_csv(res / "events.csv").set_index("event_id")
    assert events.loc[first, "status"] == "ok" and events.loc[second, "status"] == "failed"
    assert events.loc[second, "reason"] == est["reason"]
    cm = pd.read_csv(res / "cm_offsets.csv")
    acc = cm[cm["method"] == "acc"].set_index("event_id")
    assert acc.loc[second, "status"] == "failed" and pd.isna(acc.loc[second, "x_um"])
    assert f"{second} (failed" in (res / "report.html").read_text()
    assert not list(res.rglob("*.partial.*"))

    # the cause mended (the windows of that event made again): the rerun redoes that event and
    # the aggregate, nothing of the other event
    untouched = {p: p.stat().st_mtime_ns for p in (res / "events" / first).glob("*") if p.is_file()}
    snakemake(tmp_path, "--forcerun", f"results/events/{second}/windows.csv", configfiles=cfgs)
    events = pd.read_csv(res / "events.csv").set_index("event_id")
    assert (events["status"] == "ok").all()
    assert {p: p.stat().st_mtime_ns for p in untouched} == untouched     # the other event: not rerun
