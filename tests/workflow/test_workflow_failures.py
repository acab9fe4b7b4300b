"""A per-event failure is recorded as data: the event's outputs carry status "failed" and the
reason, the aggregate (an ordinary rule, no onerror path) marks the event and still runs, and
once the cause is mended a rerun completes the event.

The failure: an ACC1A that was damaged where it came from (a row with a field that is not a
number), its identity recorded as fetched, so the check of the bytes passes and the reader
refuses the row. The mend: the event fetched again (``--forcerun`` its inputs.json)."""

import json
from pathlib import Path

import pandas as pd

from cmoffset.identity import file_identity
from workflow_util import REPO, snakemake


def test_failed_event_is_recorded_as_data_and_the_aggregate_still_runs(tmp_path):
    two = tmp_path / "two.yaml"
    two.write_text("source: synthetic\nmax_events: 2\nsimulation:\n  n_events: 2\n")
    res = tmp_path / "results"
    cfgs = (REPO / ".test" / "config-smoke.yaml", two)

    snakemake(tmp_path, "results/events/index.csv", configfiles=cfgs)
    first, second = pd.read_csv(res / "events" / "index.csv")["event_id"]
    snakemake(tmp_path, *(f"results/events/{e}/inputs.json" for e in (first, second)), configfiles=cfgs)
    damage_acc1a(res / "events" / second / "inputs.json", tmp_path / "damaged")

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

    # the cause mended (that event fetched again): the rerun redoes that event and the
    # aggregate, nothing of the other event
    untouched = {p: p.stat().st_mtime_ns for p in (res / "events" / first).glob("*") if p.is_file()}
    snakemake(tmp_path, "--forcerun", f"results/events/{second}/inputs.json", configfiles=cfgs)
    events = pd.read_csv(res / "events.csv").set_index("event_id")
    assert (events["status"] == "ok").all()
    assert {p: p.stat().st_mtime_ns for p in untouched} == untouched     # the other event: not rerun


def damage_acc1a(inputs_json: Path, folder: Path) -> None:
    """Point the event's inputs.json at a copy of its first ACC1A with one data row damaged (its
    first acceleration replaced by text), its identity recorded as the fetch would have."""
    doc = json.loads(inputs_json.read_text())
    src = Path(doc["files"]["ACC1A"][0])
    lines = src.read_text().splitlines(keepends=True)
    body = next(i for i, line in enumerate(lines) if line.startswith("# End of YAML header")) + 1
    row = body + (len(lines) - body) // 2
    fields = lines[row].split()
    fields[6] = "not-a-number"
    lines[row] = " ".join(fields) + "\n"
    folder.mkdir(parents=True, exist_ok=True)
    dst = folder / src.name
    dst.write_text("".join(lines))
    doc["files"]["ACC1A"][0] = str(dst)
    doc["identities"]["ACC1A"][0] = {**doc["identities"]["ACC1A"][0], **file_identity(dst)}
    inputs_json.write_text(json.dumps(doc))
