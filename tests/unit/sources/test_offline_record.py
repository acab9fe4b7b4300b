"""cmoffset.sources.offline: inside a Snakemake run an unreachable host is recorded, not printed,
the run's other steps do not try it again, and the run prints one line (on 127.0.0.1 only)."""

from __future__ import annotations

import datetime as dt
import json
import time

import pytest
from mirror_server import free_port

from cmoffset import sources
from cmoffset.errors import OfflineError
from cmoffset.sources import offline
from cmoffset.timeutil import utc_to_gps

D1 = dt.date(2018, 6, 5)


def net_cfg(tmp_path, base_url):
    return {"source": "isdc", "data_root": str(tmp_path / "data"), "soe": "auto", "events": {"pad_s": 0.0},
            "fetch": {"isdc_url": base_url, "retries": 3, "backoff_s": 0.5, "timeout_s": 2.0, "workers": 2,
                      "progress": False}}


@pytest.fixture
def marker(tmp_path, monkeypatch):
    path = tmp_path / "run.snakemake.log.offline"
    monkeypatch.setenv(offline.OFFLINE_MARKER_ENV, str(path))
    return path


def test_outside_a_run_nothing_is_recorded(tmp_path, monkeypatch):
    monkeypatch.delenv(offline.OFFLINE_MARKER_ENV, raising=False)
    assert offline.offline_marker() is None
    assert not offline.record_offline(OfflineError("x", host="h", url="http://h/a"), "fetch_soe")
    assert offline.recorded_offline() == [] and not offline.found_offline("h")


def test_a_step_in_a_run_records_and_prints_nothing_and_the_next_does_not_try(tmp_path, marker, capsys):
    from cmoffset.steps import cli

    port = free_port()
    cfg = net_cfg(tmp_path, f"http://127.0.0.1:{port}/grace-fo")
    index = tmp_path / "index.csv"
    t0 = utc_to_gps("2018-06-05T03:00:00")
    index.write_text("event_id,satellite,start_gps,stop_gps,brackets\n"
                     f"C_ev,C,{t0},{t0 + 600},\"[[{t0}, {t0 + 600}]]\"\n")
    log = tmp_path / "fetch.log"
    code = cli.main(["fetch-event", "--index", str(index), "--event", "C_ev", "--out", str(tmp_path / "i.json"),
                     "--config-json", json.dumps(cfg), "--log", str(log)])
    assert code == 1 and capsys.readouterr().err == ""          # nothing on the terminal ...
    assert "OfflineError" in log.read_text()                     # ... the details in the step's log
    entries = offline.recorded_offline(marker)
    assert entries and {e["host"] for e in entries} == {f"127.0.0.1:{port}"}
    assert all(e["step"] == "fetch_event" for e in entries) and "refused" in entries[0]["reason"].lower()
    assert offline.found_offline(f"127.0.0.1:{port}")
    # the run's next download of that host fails at once, without a connection or a backoff
    t = time.perf_counter()
    with pytest.raises(OfflineError, match="another step of this run") as info:
        sources.ensure_archive(cfg, "1B", D1)
    assert time.perf_counter() - t < 0.5 and info.value.reason.startswith("found unreachable")


def test_the_runs_line_names_the_host_the_documents_the_events_and_the_way_out():
    entries = [{"host": "isdc-data.gfz.de", "url": "https://isdc-data.gfz.de/grace-fo/DOCUMENTS/TECHNICAL_NOTES/"
                "TN-01_SOE.txt", "step": "fetch_soe", "reason": "cannot resolve (Name or service not known)"},
               {"host": "isdc-data.gfz.de", "url": "https://isdc-data.gfz.de/grace-fo/DOCUMENTS/TECHNICAL_NOTES/"
                "TN-01a_SCE.txt", "step": "fetch_sce", "reason": "found unreachable by another step of this run"}]
    line = offline.offline_line(entries, "/x/run.snakemake.log")
    assert line == ("cmoffset: offline: cannot reach isdc-data.gfz.de for TN-01_SOE.txt and TN-01a_SCE.txt: "
                    "cannot resolve (Name or service not known); " + offline.WAY_OUT
                    + " (details: /x/run.snakemake.log)")
    assert "\n" not in line
    events = [{"host": "h", "url": f"https://h/Level-1A/gracefo_1A_2018-06-0{k}_RL04.ascii.noLRI.tgz",
               "step": "fetch_event", "reason": "cannot connect (refused)"} for k in (4, 6, 7)]
    assert " for the Level-1 archives of 3 events: cannot connect (refused); " in offline.offline_line(events)
