"""Say what is missing: each manoeuvre the log or MAG1B names that the solution lacks, with its cause."""

import json

import pandas as pd

from cmoffset.estimator.crosscheck import windows_missing
from cmoffset.estimator.windows import detect_windows

from test_known_epochs import BR, STRONG, WEAK_AMP, WEAK_START
from test_windows import CFG, burst_dataset

T = 6.0e8


def _named(source, kind, start, window_start, cause=None, line=None, **kw):
    return {"source": source, "kind": kind, "start_gps": start, "stop_gps": None, "sce_line": line,
            "sce_start_gps": start if source == "sce" else None, "window": None if window_start is None else 0,
            "window_start": window_start, "cause": cause, **kw}


def test_each_named_manoeuvre_is_in_the_solution_or_missing_with_its_cause():
    named = [_named("mag1b", "roll", T, T + 0.04),                                     # used
             _named("sce", "pitch", T + 3000.0, T + 3010.0, line=7),                   # dropped
             _named("sce", "yaw", T + 6000.0, None, "not found in the ACC", 8, snr=3.1, threshold=4.9),
             _named("sce", "yaw", None, None, "not found in the ACC", 9),               # ??:?? in the log
             _named("mag1b", "pitch", T + 9000.0, None, "data gap")]
    acc = {"windows_used": [{"start": T + 0.04, "kind": "roll"}],
           "windows_dropped": [{"start": T + 3010.0, "kind": "pitch", "reason": "a real pulse train"}]}
    out = windows_missing(named, acc)
    assert [(m["time_gps"], m["source"], m["cause"]) for m in out] == [
        (T + 3000.0, "sce", "dropped: a real pulse train"), (T + 6000.0, "sce", "not found in the ACC"),
        (None, "sce", "not found in the ACC"), (T + 9000.0, "mag1b", "data gap")]
    assert out[0]["window_start"] == T + 3010.0 and out[1]["snr"] == 3.1 and out[2]["sce_line"] == 9
    # an event without a solution misses every named manoeuvre, for its own reason
    none = windows_missing(named, None, "failed", "ValueError: x")
    assert len(none) == 5 and none[0]["cause"] == "no solution: failed: ValueError: x"


def test_a_weak_yaw_without_log_time_and_mag1b_is_reported_not_found_in_the_acc():
    """The log names a yaw but gives no time ("??:??"), MAG1B is absent and the yaw is at the blind scan's
    threshold: the blind scan does not find it, and the solution says so."""
    from cmoffset.event import estimate_event_from_datasets

    acc = burst_dataset([STRONG, (WEAK_START, 180.0, "y", WEAK_AMP)], seed=0)
    mans = [{"kind": "roll", "start_gps": 918.0, "line": 3}, {"kind": "yaw", "start_gps": None, "line": 4}]
    w = detect_windows(acc, BR, CFG, manoeuvres=mans)
    named = json.loads(json.dumps(w.attrs["manoeuvres"]))            # as windows.json holds it
    sol = estimate_event_from_datasets(acc, w, CFG)
    missing = windows_missing(named, sol["acc"])
    assert [(m["kind"], m["source"], m["cause"], m["time_gps"], m["sce_line"]) for m in missing] == [
        ("yaw", "sce", "not found in the ACC", None, 4)]
    # with its log time the same yaw is found, and nothing is missing
    mans[1]["start_gps"] = 1998.0
    w = detect_windows(acc, BR, CFG, manoeuvres=mans)
    sol = estimate_event_from_datasets(acc, w, CFG)
    assert len(w) == 2 and windows_missing(w.attrs["manoeuvres"], sol["acc"]) == []


def test_estimate_json_events_csv_and_the_report_count_them(tmp_path):
    from cmoffset.mission import aggregate as agg
    from cmoffset.steps import pipeline, report

    named = [_named("mag1b", "roll", T, T + 0.04), _named("sce", "yaw", None, None, "not found in the ACC", 9)]
    ctx = pipeline.EventContext({"events": {"pad_s": 0.0}}, "C_2019-01-01", {"satellite": "C", "start_gps": T,
                                "stop_gps": T + 3600.0}, pd.DataFrame(), tmp_path, {"manoeuvres": named})
    sol = {"acc": {"status": "ok", "windows_used": [{"start": T + 0.04}], "windows_dropped": [],
                   "information": {"lost_share_srf": [0, 0, 0], "per_window": []}}}
    res = pipeline.event_result(ctx, sol)
    assert [m["cause"] for m in res["acc"]["windows_missing"]] == ["not found in the ACC"]
    assert res["acc"]["information"]["n_windows_missing"] == 1
    assert "windows_missing" not in sol["acc"]                         # the solution itself is left alone
    ev = tmp_path / "events" / "C_2019-01-01"
    ev.mkdir(parents=True)
    (ev / "estimate.json").write_text(json.dumps(res))
    index = pd.DataFrame([{"event_id": "C_2019-01-01", "satellite": "C", "start": "2019-01-01T00:00:00",
                           "stop": "2019-01-01T01:00:00", "start_gps": T}])
    cm = pd.DataFrame([{"event_id": "C_2019-01-01", "method": "acc", "status": "ok"}])
    events = agg.events_table(index, tmp_path, cm)
    assert events["n_windows_missing"].tolist() == [1]
    assert "1 named manoeuvre(s) without a window (not found in the ACC)" in events["information_given_up"].iloc[0]
    table = agg.windows_missing_table(index, tmp_path)
    assert table.to_dict("records") == [{"event_id": "C_2019-01-01", "time": "?", "kind": "yaw", "source": "sce",
                                         "cause": "not found in the ACC"}]
    page = report.write_report(tmp_path / "report.html", figures_dir=tmp_path, tables={}, simulated=True,
                               windows_missing=table).read_text()
    assert "Manoeuvres without a window in the solution" in page
    assert "<li>? yaw (sce): not found in the ACC</li>" in page
    # an estimate.json from before the record: the count says it does not know
    (ev / "estimate.json").write_text(json.dumps({"acc": {"status": "ok"}}))
    assert agg.events_table(index, tmp_path, cm)["n_windows_missing"].tolist() == [-1]
