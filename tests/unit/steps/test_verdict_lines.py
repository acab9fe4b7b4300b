"""The run's verdict from a results folder (cmoffset.steps.verdict), without a run."""

import json

import pandas as pd

from cmoffset.steps.verdict import MAX_FAILED_LINES, first_reason, run_verdict


def _results(tmp_path, events, events_csv=True):
    """A results folder: the index, each event's inputs.json (and estimate.json), events.csv."""
    res = tmp_path / "results"
    (res / "events").mkdir(parents=True)
    pd.DataFrame({"event_id": [e for e, *_ in events], "satellite": [e[0] for e, *_ in events]}).to_csv(
        res / "events" / "index.csv", index=False)
    rows = []
    for eid, missing, status, reason in events:
        d = res / "events" / eid
        d.mkdir()
        (d / "inputs.json").write_text(json.dumps({"status": "no_data" if missing else "ok", "missing_days": missing}))
        (d / "estimate.json").write_text(json.dumps({"status": status, "reason": reason}))
        rows.append({"event_id": eid, "satellite": eid[0], "status": status, "reason": reason})
    if events_csv:
        pd.DataFrame(rows, columns=["event_id", "satellite", "status", "reason"]).to_csv(res / "events.csv", index=False)
    return res


def test_counts_failed_events_with_their_first_reason_and_the_missing_days(tmp_path):
    res = _results(tmp_path, [
        ("C_2018-06-06", [], "ok", ""),
        ("C_2018-08-01", [], "failed", "ACC1A_2018-08-01_C_04.txt:412: lin_accl_x = 'x' is not a number; "
                                        "second reason"),
        ("C_2018-09-02", ["2018-09-02", "2018-09-03"], "no_data", "missing days: 2018-09-02, 2018-09-03"),
        ("D_2018-09-05", [], "degraded", "accelerometer degraded")])
    (res / "report.html").write_text("<html></html>")
    v = run_verdict(res, "2018-05-22", "2023-10-31", log_file="run.log")
    assert (v.n_events, v.n_with_data, v.n_solved, len(v.failed)) == (4, 3, 2, 2)
    assert v.missing_days == ["2018-09-02", "2018-09-03"] and not v.why_failed
    assert v.lines[0] == ("cmoffset: 4 CoM calibration events in the log (2018-05-22 .. 2023-10-31): "
                          "3 with data, 2 solved, 2 failed")
    assert ("cmoffset:   failed C_2018-08-01: failed (ACC1A_2018-08-01_C_04.txt:412: lin_accl_x = 'x' is not "
            "a number)") in v.lines
    assert "cmoffset:   failed C_2018-09-02: no_data (missing days: 2018-09-02, 2018-09-03)" in v.lines
    assert "cmoffset: missing days (2): 2018-09-02, 2018-09-03" in v.lines
    assert f"cmoffset: report: {(res / 'report.html').resolve()}" in v.lines
    assert v.lines[-1] == "cmoffset: Snakemake's log: run.log"


def test_every_event_with_data_failed_is_a_failed_run_that_names_the_first(tmp_path):
    res = _results(tmp_path, [("C_2018-06-06", [], "no_windows", "no sub-manoeuvre found"),
                              ("C_2018-08-01", ["2018-08-01"], "no_data", "missing days: 2018-08-01")])
    v = run_verdict(res)
    assert v.n_solved == 0 and v.why_failed == ("every event with data failed (1 of 2; first: C_2018-06-06: "
                                                "no_windows: no sub-manoeuvre found)")
    assert v.lines[-1] == f"cmoffset: NO EVENT SOLVED: {v.why_failed}; exit status 1"
    assert "cmoffset: no report yet" in v.lines[-2]
    # a run that did not reach the aggregate (final=False) reports, and does not fail
    assert not run_verdict(res, final=False).why_failed


def test_without_events_csv_the_events_own_files_tell(tmp_path):
    res = _results(tmp_path, [("C_2018-06-06", [], "ok", ""), ("C_2018-08-01", [], "failed", "bad row")],
                   events_csv=False)
    (res / "events" / "C_2018-08-01" / "estimate.json").unlink()
    v = run_verdict(res)
    assert (v.n_events, v.n_with_data, v.n_solved) == (2, 2, 1)
    assert v.failed == [("C_2018-08-01", "not solved", "the run stopped before its estimate")]


def test_no_index_and_no_events(tmp_path):
    v = run_verdict(tmp_path / "results")
    assert v.n_events == -1 and v.why_failed == "the log's events were never read"
    res = _results(tmp_path, [])
    v = run_verdict(res, "2018-05-22", "2018-05-30")
    assert v.n_events == 0 and v.why_failed == "the log gives no CoM calibration event (2018-05-22 .. 2018-05-30)"


def test_many_failures_are_counted_beyond_the_listed_ones(tmp_path):
    n = MAX_FAILED_LINES + 3
    res = _results(tmp_path, [(f"C_2019-01-{k + 1:02d}", [f"2019-01-{k + 1:02d}"], "no_data", "missing days")
                              for k in range(n)])
    v = run_verdict(res)
    assert sum(line.startswith("cmoffset:   failed ") for line in v.lines) == MAX_FAILED_LINES
    assert any(line.startswith("cmoffset:   ... and 3 more failed") for line in v.lines)


def test_first_reason():
    assert first_reason("a; b") == "a" and first_reason(None) == "" and first_reason(float("nan")) == ""
    assert len(first_reason("x" * 500)) == 160
