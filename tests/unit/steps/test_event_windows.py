"""01_filter's windows step (`cmoffset.steps.pipeline.event_windows`) where the data or the index
fall short: what windows.json then records, without reading any ACC1A."""

import csv
import json

from cmoffset.steps.pipeline import EventContext, EventStatus, event_windows

MANOEUVRES = [{"kind": "roll", "start_gps": 1000.0, "stop_gps": None, "line": 13},
              {"kind": "pitch", "start_gps": None, "stop_gps": None, "line": 14}]


def _index(path, event_id="C_2018-06-06"):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, ["event_id", "start_gps", "stop_gps", "brackets", "manoeuvres"])
        w.writeheader()
        w.writerow({"event_id": event_id, "start_gps": 900.0, "stop_gps": 5000.0, "brackets": "[[900.0, 5000.0]]",
                    "manoeuvres": json.dumps(MANOEUVRES)})
    return path


def _ctx(status="ok"):
    inputs = {"status": status, "missing_days": ["2018-06-06"] if status != "ok" else [], "files": {},
              "start_gps": 900.0, "stop_gps": 5000.0, "brackets": [[900.0, 5000.0]]}
    return EventContext({"events": {"pad_s": 0.0}}, "C_2018-06-06", inputs, None, ".")


def test_without_data_every_logged_manoeuvre_is_missing_for_a_data_gap(tmp_path):
    ctx = _ctx("no_data")
    windows, status = event_windows(ctx, None, _index(tmp_path / "index.csv"), EventStatus("no_data", "missing days"))
    assert windows.empty and status["status"] == "no_data" and status["reason"] == "missing days: 2018-06-06"
    assert [(m["kind"], m["sce_line"], m["cause"]) for m in status["manoeuvres"]] == [
        ("roll", 13, "data gap"), ("pitch", 14, "data gap")]
    assert status["n_windows"] == 0


def test_an_event_the_index_lacks_fails_naming_the_index(tmp_path):
    index = _index(tmp_path / "index.csv", event_id="C_2019-01-01")
    windows, status = event_windows(_ctx(), None, index, EventStatus())
    assert windows.empty and status["status"] == "failed"
    assert str(index) in status["reason"] and "C_2018-06-06" in status["reason"]


def test_a_failed_read_is_the_windows_status(tmp_path):
    read = EventStatus("failed", "Level1FormatError: ACC1A_2018-06-06_C_04.txt line 12: expected a number")
    windows, status = event_windows(_ctx(), None, _index(tmp_path / "index.csv"), read)
    assert windows.empty and (status["status"], status["reason"]) == (read.status, read.reason)
