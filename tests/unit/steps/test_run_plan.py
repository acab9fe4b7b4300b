"""`make plan` (python -m cmoffset.steps.cli plan): the events, their days and archives, what is at
hand and the bytes to fetch, with no Level-1 download and nothing written to results/."""

from __future__ import annotations

import datetime as dt
import json
import shutil

from mirror_server import MirrorServer, build_mirror
from testpaths import REPO_ROOT
from workflow_util import snapshot

from cmoffset.config import load_config
from cmoffset.steps import cli
from cmoffset.steps.plan import plan_lines, plan_totals, run_plan


def _cfg(tmp_path, **over):
    return load_config(REPO_ROOT / "config.yaml", {"data_root": str(tmp_path / "data"),
                                                   "results": str(tmp_path / "results"), **over})


def test_plan_over_a_mirror_without_data_names_the_days_without_an_archive(real_dir, tmp_path, capsys):
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    shutil.copy(real_dir / "TN-01a_SCE_2018-05_2019-06.txt", mirror / "TN-01a_SCE.txt")
    before = snapshot(mirror)
    code = cli.main(["plan", "--config", str(REPO_ROOT / "config.yaml"), "--set", "source=local",
                     "--set", f"local_root={mirror}", "--set", f"data_root={tmp_path / 'data'}",
                     "--set", f"results={tmp_path / 'results'}", "--set", "max_events=3", "--json"])
    assert code == 0
    plan = json.loads(capsys.readouterr().out)
    ids = [e["event_id"] for e in plan["events"]]
    assert ids == ["C_2018-06-04", "C_2018-06-06", "C_2018-06-21"]          # the run's first three
    assert {a["state"] for a in plan["archives"]} == {"missing from the tree"}
    assert plan["totals"]["to_fetch_bytes"] == 0 and plan["totals"]["n_archives"] == 6
    lines = plan_lines(plan)
    assert lines[-1] == ("plan: 3 days without an archive (their events will have no data): "
                         "2018-06-04, 2018-06-06, 2018-06-21")
    assert snapshot(mirror) == before and not (tmp_path / "results").exists() and not (tmp_path / "data").exists()


def test_plan_over_the_network_sizes_from_the_listing(tmp_path):
    """isdc (here a mirror on 127.0.0.1): the log fetched (that one text file), the archives' sizes
    asked (HEAD), none downloaded; the mirror's event, 2018-06-04, needs one day."""
    root = tmp_path / "www"
    archives = build_mirror(root, [dt.date(2018, 6, 4)])
    with MirrorServer(root) as srv:
        cfg = _cfg(tmp_path, source="isdc", fetch={"isdc_url": srv.base_url, "progress": False})
        plan = run_plan(cfg)
        gets = dict(srv.requests)
        # asked again, the log is the cached copy: no request but the sizes
        assert run_plan(cfg)["log_from"] == "the document cache" and dict(srv.requests) == gets
    assert plan["log_from"].startswith("fetched now into the document cache")
    assert set(gets) == {"DOCUMENTS/TECHNICAL_NOTES/TN-01a_SCE.txt"}               # the log, nothing else
    assert [e["event_id"] for e in plan["events"]] == ["C_2018-06-04"]
    t = plan_totals(plan)
    assert t["to_fetch_listing"] == 2 and t["to_fetch_estimate"] == 0
    assert t["to_fetch_bytes"] == sum(p.stat().st_size for p in archives.values())
    lines = plan_lines(plan)
    assert any(line.startswith("plan: to fetch: ") and "2 sizes from the source's listing)" in line for line in lines)
    assert not any("ESTIMATED" in line for line in lines)
    assert not (tmp_path / "results").exists()


def test_plan_of_a_simulated_mission_not_written_yet(tmp_path):
    plan = run_plan(_cfg(tmp_path, source="synthetic"))
    assert plan["events"] == [] and "written by the run itself" in plan["note"]
    assert plan_lines(plan)[-1].startswith("plan: the simulated mission is written by the run itself")


def test_make_plan_passes_the_config_overrides_to_the_cli():
    import subprocess

    out = subprocess.run(["make", "-n", "-C", str(REPO_ROOT), "plan", "CONFIG=source=local local_root=/data/m"],
                         capture_output=True, text=True, check=True).stdout
    line = next(ln for ln in out.splitlines() if "cmoffset.steps.cli plan" in ln)
    assert line.endswith("-m cmoffset.steps.cli plan --config config.yaml --set source=local "
                         "--set local_root=/data/m")


def test_plan_of_a_span_without_events_says_so(real_dir, tmp_path):
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    shutil.copy(real_dir / "TN-01a_SCE_2018-05_2019-06.txt", mirror / "TN-01a_SCE.txt")
    plan = run_plan(_cfg(tmp_path, source="local", local_root=str(mirror), start="2021-01-01", end="2021-02-01"))
    assert plan["events"] == [] and plan["note"] == "the log gives no CoM calibration event of C in [start, end]"
