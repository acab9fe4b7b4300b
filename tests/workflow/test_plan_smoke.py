"""`make plan` on a run's own checkout: the events it planned are the events the run processed,
every archive in the simulated tree, nothing to fetch, nothing written."""

import pandas as pd

from testpaths import REPO_ROOT
from workflow_util import snapshot

from cmoffset.config import load_config
from cmoffset.steps.plan import plan_lines, plan_totals, run_plan


def test_plan_of_the_smoke_run_lists_its_events_and_archives(smoke_run):
    import yaml

    smoke = yaml.safe_load((REPO_ROOT / ".test" / "config-smoke.yaml").read_text())
    cfg = load_config(REPO_ROOT / "config.yaml", {**smoke, "data_root": str(smoke_run / "data"),
                                                  "results": str(smoke_run / "results")})
    before = snapshot(smoke_run / "results", smoke_run / "data")
    plan = run_plan(cfg)
    assert snapshot(smoke_run / "results", smoke_run / "data") == before
    index = pd.read_csv(smoke_run / "results" / "events" / "index.csv")
    assert [e["event_id"] for e in plan["events"]] == list(index["event_id"])
    inputs = pd.read_json(smoke_run / "results" / "events" / index["event_id"][0] / "inputs.json", typ="series")
    assert plan["events"][0]["days"] == list(inputs["days"])             # the days the run's fetch used
    assert {a["state"] for a in plan["archives"]} == {"in the tree"}
    t = plan_totals(plan)
    assert t["to_fetch_bytes"] == 0 and t["n_archives"] == 2 * len(inputs["days"])
    assert "plan: to fetch: 0 B" in plan_lines(plan)
