"""The events step on the real SCE extract, and the windows held against the SCE, MAG1B and the ACC mode."""

from __future__ import annotations

import json

import numpy as np
import pytest
import pandas as pd
import xarray as xr

from cmoffset.steps import cli
from testpaths import REPO_ROOT
from cmoffset.estimator.crosscheck import match_manoeuvres, window_crosscheck
from cmoffset.timeutil import utc_to_gps


def test_events_step_on_the_real_sce(tmp_path, real_dir):
    """The GRACE-C campaigns 2018-06 .. 2019-06 of the operators' log become events; its trims are
    the 2018 ones of paper Table 2, and the shipped table's 2020 trims, which this extract of the log
    does not reach, are reported as a disagreement, not silently dropped."""
    cfg = {"satellites": ["C"], "start": "2018-05-22", "end": "2019-06-30", "max_events": 0,
           "events": {"merge_gap_h": 24.0, "include_tests": True}}
    out = tmp_path / "ev"
    rc = cli.main(["events", "--sce", str(real_dir / "TN-01a_SCE_2018-05_2019-06.txt"),
                   "--soe", str(real_dir / "TN-01_SOE.txt"),
                   "--trims", json.dumps({"C": str(REPO_ROOT / "config" / "trims_gracefo_c.csv")}),
                   "--out", str(out / "index.csv"), "--trims-out", str(out / "trims.csv"),
                   "--report", str(out / "sce.json"), "--config-json", json.dumps(cfg)])
    assert rc == 0
    idx = pd.read_csv(out / "index.csv")
    assert set(idx["satellite"]) == {"C"}
    # by hand from the log: 06-04 (test), 06-06, 06-21, 07-28/29, 10-30/31, 11-08, 12-11, 2019-01-16/17,
    # 02-26, 03-26/27, 04-24/25, 05-23/24 (CMCal start 20190523 23:30), 06-22/23
    assert list(idx["event_id"]) == [
        "C_2018-06-04", "C_2018-06-06", "C_2018-06-21", "C_2018-07-28", "C_2018-10-30", "C_2018-11-08",
        "C_2018-12-11", "C_2019-01-16", "C_2019-02-26", "C_2019-03-26", "C_2019-04-24", "C_2019-05-23",
        "C_2019-06-22"]
    e = idx.set_index("event_id")
    assert list(idx["test"]) == [True] + [False] * 12
    # 2018-06-06: NOM-AH 01:05 - 15:40 UTC, 7 manoeuvres; on the GPS scale (+18 s)
    assert e.loc["C_2018-06-06", "start_gps"] == utc_to_gps("2018-06-06T01:05:00")
    assert e.loc["C_2018-06-06", "stop_gps"] >= utc_to_gps("2018-06-06T15:40:00")
    assert e.loc["C_2018-06-06", "n_manoeuvres"] == 7
    # 2019-01-16 14:30 - 23:45 and the next day's pitch at 09:10: one event
    mans = json.loads(e.loc["C_2019-01-16", "manoeuvres"])
    assert mans[-1]["kind"] == "pitch" and mans[-1]["start_gps"] == utc_to_gps("2019-01-17T09:10:00")
    assert e.loc["C_2019-03-26", "n_unknown_times"] == 2          # "Pitch maneuver at 22:49, ??:??, ??:??"
    trims = pd.read_csv(out / "trims.csv")
    assert [(d, a.lower(), v) for d, a, v in zip(trims["date"], trims["axis"], trims["amount_um"])] == [
        ("2018-07-18", "y", 103.0), ("2018-07-24", "z", -30.0)]
    rep = json.loads((out / "sce.json").read_text())
    assert rep["unparsed"] == []
    # Table 2's 2020 trims lie beyond the log extract (to 2019-06-22) and the SOE extract (to
    # 2018-06-07): not checked, not "missing"; its 2018 trims agree
    assert rep["trims"]["C"]["against_trims_files"] == []
    assert rep["coverage"]["sce"] == "the SCE (2018-05-23 .. 2019-06-22)"
    assert rep["coverage"]["soe"] == "the SOE (2018-05-23 .. 2018-06-07)"
    # the SOE extract holds only the default MTEA record, and ends before the SCE's July-2018 moves:
    # nothing to disagree with; the trims are the log's (none lost)
    assert rep["trims"]["C"]["against_soe_mtea"] == [] and rep["trims"]["C"]["sources"] == ["sce"]
    assert any(m["satellite"] == "C" for m in rep["acc_large_range_mode"])   # 2018-06-21 and the trims' LRM


def _windows(starts, kinds):
    return pd.DataFrame({"kind": kinds, "axis": ["x"] * len(kinds), "start": starts,
                         "stop": [s + 180.0 for s in starts], "score": 20.0})


def test_each_window_is_matched_to_the_sce_once():
    t0 = 6.0e8
    win = _windows([t0, t0 + 3000.0, t0 + 9000.0], ["roll", "pitch", "yaw"])
    mans = [{"kind": "roll", "start_gps": t0 + 40.0, "line": 10},        # the log's minute
            {"kind": "roll", "start_gps": t0 + 3020.0, "line": 11},      # a different kind logged here
            {"kind": "yaw", "start_gps": t0 + 20000.0, "line": 12},      # no window near it
            {"kind": "pitch", "start_gps": None, "line": 13}]            # ??:?? in the log
    per, sce_only = match_manoeuvres(win, mans, 300.0)
    assert [p["dt_sce_s"] for p in per] == [-40.0, -20.0, None]
    assert per[0]["problems"] == []
    assert "the SCE logs a roll manoeuvre here (line 11), the ACC shows pitch" in per[1]["problems"]
    assert per[2]["problems"] == ["no SCE manoeuvre within 300 s of its start"]
    assert sce_only == [{"kind": "yaw", "start_gps": t0 + 20000.0, "line": 12}]


def test_crosscheck_with_mag1b_and_large_range_mode():
    t0 = 6.0e8
    win = _windows([t0, t0 + 3000.0], ["roll", "pitch"])
    mag = {"matched": [{"window": 0, "d_start_s": 0.3}], "acc_only": [1], "mag1b_only": [[t0 + 7000.0, t0 + 7180.0]]}
    t = t0 - 100.0 + 0.1 * np.arange(40000)
    lrm = (t >= t0 + 3000.0) & (t < t0 + 3045.0)          # a quarter of the second window
    acc = xr.Dataset({"large_range_mode": ("time", lrm)}, coords={"time": t})
    out = window_crosscheck(win, [{"kind": "roll", "start_gps": t0, "line": 3}], mag, acc, 300.0)
    w0, w1 = out["windows"]
    assert w0["dt_mag1b_s"] == 0.3 and w0["large_range_fraction"] == 0.0 and w0["problems"] == []
    assert w1["large_range_fraction"] == np.float64(450 / 1801)
    assert "no MAG1B torquer burst overlaps it" in w1["problems"]
    assert any("large-range mode for 25 %" in p for p in w1["problems"])
    assert out["mag1b_only"] == [[t0 + 7000.0, t0 + 7180.0]]
    assert out["checked"] == {"sce": True, "mag1b": True, "large_range_mode": True}
    assert out["n_problems"] == 4       # w1: no SCE manoeuvre, no burst, LRM; one burst without a window
    none = window_crosscheck(win)
    assert none["n_problems"] == 0 and none["checked"] == {"sce": False, "mag1b": False, "large_range_mode": False}


def test_a_yaw_that_rolls_is_physics_not_a_disagreement():
    from cmoffset.estimator.crosscheck import kind_agreement, magnetic_latitude_deg, yaw_roll_latitude_band

    lo, hi = yaw_roll_latitude_band()
    # m × B of the Y coil, m_y (B_z, 0, -B_x), with B_z / B_h = 2 tan λ: mostly yaw below atan(1/2); its
    # roll leads the response above atan(I_xx / 2 I_zz) (115 and 571 kg m²)
    assert lo == pytest.approx(np.degrees(np.arctan(0.5 * 115 / 571))) and hi == pytest.approx(26.565, abs=1e-3)
    lam = np.radians(10.0)
    assert magnetic_latitude_deg([25.0, 0.0, 50.0 * np.tan(lam)]) == pytest.approx(10.0)
    low = {"coil": "Y", "kind": "yaw", "dipole_mA": [0.0, 110.0, 0.0], "field_uT": [25.0, 0.0, 50.0 * np.tan(lam)]}
    problem, note = kind_agreement("yaw", 12, "roll", low)
    assert problem is None
    assert note.startswith("log: yaw, torquer: Y coil, response: roll (expected at |lat| < 27° for this coil, m × B")
    assert note.endswith("|magnetic latitude| 10°)")
    # no MAG1B: a yaw is flown with the Y coil at low latitude
    problem, note = kind_agreement("yaw", 12, "roll")
    assert problem is None and note.startswith("log: yaw, response: roll (expected at |lat| < 27° for the Y coil")
    # the Y coil at high latitude commands a roll: the log's yaw is then a disagreement with the torquer
    high = {"coil": "Y", "kind": "roll", "dipole_mA": [0.0, 110.0, 0.0], "field_uT": [5.0, 1.0, 40.0]}
    problem, note = kind_agreement("yaw", 12, "roll", high)
    assert note is None and "the torquer (Y coil, m × B) commanded a roll" in problem
    # no physics makes a pitch roll without a torquer to say so
    problem, _ = kind_agreement("pitch", 13, "roll")
    assert problem == "the SCE logs a pitch manoeuvre here (line 13), the ACC shows roll"


def test_the_crosscheck_says_log_torquer_and_response():
    t0 = 6.0e8
    win = pd.DataFrame({"kind": ["yaw"], "response_axis": ["roll"], "axis": ["z"], "start": [t0 + 0.04],
                        "stop": [t0 + 180.04], "score": [12.0], "kind_from": ["mag1b"], "found_by": ["mag1b"]})
    torquer = {"coil": "Y", "kind": "yaw", "dipole_mA": [0.0, 110.0, 0.0], "field_uT": [25.0, 0.5, 8.0]}
    mag = {"matched": [{"window": 0, "mag1b_start": t0, "mag1b_stop": t0 + 180.0, "d_start_s": 0.04,
                        "d_stop_s": 0.04, "torquer": torquer}], "acc_only": [], "mag1b_only": []}
    merged = [{"kept": [t0 + 0.04, t0 + 180.04, "roll"],
               "members": [[t0 + 6.04, t0 + 186.04, "roll", "acc"], [t0 + 0.04, t0 + 180.04, "roll", "mag1b"]]}]
    out = window_crosscheck(win, [{"kind": "yaw", "start_gps": t0 + 42.0, "line": 7}], mag, None, 300.0, merged)
    w = out["windows"][0]
    assert out["n_problems"] == 0 and w["problems"] == []
    assert w["notes"][0].startswith("log: yaw, torquer: Y coil, response: roll (expected at |lat| < 27°")
    # the blind ACC scan's start was half a period off the burst: said, and the window follows the burst
    assert w["dt_acc_blind_s"] == pytest.approx(6.04)
    assert "the blind ACC scan put its start +6.04 s off the torquer burst's" in w["notes"][1]
    # a window the burst did not place, 6 s off it: beyond what the two records' sampling allows
    mag["matched"][0]["d_start_s"] = 6.04
    out = window_crosscheck(win.assign(found_by="acc"), None, mag, None, 300.0)
    assert any("+6.04 s off the MAG1B burst's" in p for p in out["windows"][0]["problems"])


def test_events_csv_shows_the_physics_note_beside_agree(tmp_path):
    from cmoffset.mission.aggregate import window_check_summary

    t0 = 6.0e8
    win = pd.DataFrame({"kind": ["yaw"], "response_axis": ["roll"], "start": [t0], "stop": [t0 + 180.0]})
    cc = window_crosscheck(win, [{"kind": "yaw", "start_gps": t0 + 30.0, "line": 7}])
    (tmp_path / "windows.json").write_text(json.dumps({"crosscheck": cc}))
    text = window_check_summary(tmp_path / "windows.json")
    assert text.startswith("agree (SCE); window 0: log: yaw, response: roll (expected at |lat| < 27°")


def test_simulated_yaws_that_roll_are_yaws_with_a_note_not_a_disagreement():
    """The simulator's low-latitude yaws where the roll response leads (EventSpec.yaw_roll_led): the blind
    scan calls them roll; with the log's times they are yaws, response roll, and the cross-check explains it."""
    from cmoffset.simulate import simulate_event
    from cmoffset.estimator.windows import detect_windows
    from cmoffset.timeutil import utc_to_gps

    acc, _, truth = simulate_event({"start_gps": utc_to_gps("2018-06-06T02:00:00"), "pad_s": 600.0,
                                    "yaw_roll_led": True}, np.random.default_rng(4))
    cfg = {"af_to_srf": {"x": "+Y", "y": "+Z", "z": "+X"}}
    tw = sorted(truth["windows"], key=lambda x: x["start"])
    br = pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}])
    blind = detect_windows(acc, br, cfg)
    assert len(blind) == 7 and list(blind["response_axis"]) == ["roll" if x["kind"] == "yaw" else x["kind"] for x in tw]
    # the log as the SCE gives it: the UTC minute (GPS - UTC = 18 s)
    mans = [{"kind": x["kind"], "start_gps": 60.0 * np.floor((x["start"] - 18.0) / 60.0) + 18.0, "line": i}
            for i, x in enumerate(tw)]
    w = detect_windows(acc, br, cfg, manoeuvres=mans)
    assert list(w["kind"]) == [x["kind"] for x in tw] and set(w["kind_from"]) == {"sce"}
    cc = window_crosscheck(w, mans, None, None, 300.0, w.attrs["merged"])
    assert cc["n_problems"] == 0
    notes = [n for r in cc["windows"] for n in r["notes"]]
    assert len(notes) == 2 and all(n.startswith("log: yaw, response: roll (expected at |lat| < 27°") for n in notes)
