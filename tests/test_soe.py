"""Sequence of events: parsing, deleted and unparsed lines, brackets, events, VCM."""

from __future__ import annotations

import datetime as dt
import logging
from pathlib import Path

import numpy as np
import pytest

from cmoffset import soe
from cmoffset.timeutil import utc_to_gps

SAMPLES = Path("/work/shared/samples")
if not SAMPLES.exists():
    SAMPLES = Path(__file__).resolve().parents[2] / "shared" / "samples"


def test_sample(caplog):
    with caplog.at_level(logging.WARNING, logger="cmoffset.soe"):
        s = soe.read_soe(SAMPLES / "TN-01_SOE.sample.txt")
    assert len(s.records) == 5 and s.n_deleted == 1
    assert [n for n, _ in s.unparsed] == [1]
    assert "1 lines do not parse" in caplog.text
    vcm = s.records[s.records.event == "VCM"].iloc[-1]
    assert vcm["values"] == (0.0000971, -0.0000993, 0.0000452)
    assert vcm["comment"] == "CoM in SRF after the calibration"
    br = soe.cmcal_brackets(s, "C")
    assert list(br["start"]) == [581521894.3] and list(br["stop"]) == [581553000.6]
    assert soe.cmcal_brackets(s, "D").empty
    ev = soe.group_events(s, ["C"])
    # 581521894.3 GPS s = 2018-06-06 01:51:34 GPS = 01:51:16 UTC (GPS - UTC = 18 s)
    assert list(ev["event_id"]) == ["C_2018-06-06"] and ev["n_brackets"][0] == 1


def write(tmp_path, lines):
    p = tmp_path / "TN-01_SOE.txt"
    p.write_text("\n".join(lines) + "\n")
    return p


def test_unparsed_lines_are_counted_with_reasons(tmp_path):
    p = write(tmp_path, [
        "GRACE-FO SOE, edition 12",
        "   gps_sec   spacecraft event N values comment",
        "",
        "600000000.0 GRACEC CMCAL 2 1 a bad value count",   # N = 2 but one value
        "600000001.0 GRACEZ CMCAL 1 1 unknown spacecraft",
        "600000002.0 GRACEC CMCAL 1 1 fine",
        "x 600000003.0 GRACEC CMCAL 1 0 deleted",
        "600000004.0 GRACEC CMCAL one 0 bad N",
    ])
    s = soe.read_soe(p)
    assert [n for n, _ in s.unparsed] == [1, 2, 4, 5, 8]
    assert "N = 2" in s.unparsed_reasons[2] and "GRACEZ" in s.unparsed_reasons[3]
    assert len(s.records) == 1 and s.n_deleted == 1 and s.records["line"][0] == 6


def test_write_read_round_trip(tmp_path):
    recs = [
        {"time": 600000000.5, "spacecraft": "GRACEX", "event": "CMCAL", "values": (1.0,),
         "comment": "both start"},
        {"time": 600036000.25, "spacecraft": "GRACEC", "event": "VCM",
         "values": (1.23e-4, -4.5e-5, 3.3333333333333335e-06), "comment": ""},
        {"time": 600040000.0, "spacecraft": "GRACED", "event": "ACCT", "values": (),
         "comment": "no values"},
        {"time": 600050000.0, "spacecraft": "GRACEC", "event": "CMCAL", "values": (0.0,),
         "comment": "deleted stop", "deleted": True},
    ]
    p = soe.write_soe(tmp_path / "s.txt", recs, preamble_lines=["Sequence of events", "---"])
    s = soe.read_soe(p)
    assert len(s.unparsed) == 2 and s.n_deleted == 1
    assert list(s.records["time"]) == [600000000.5, 600036000.25, 600040000.0]
    assert s.records["values"][1] == recs[1]["values"]
    assert list(s.records["comment"]) == ["both start", "", "no values"]


def cmcal(t, sc, v):
    return {"time": t, "spacecraft": sc, "event": "CMCAL", "values": (v,), "comment": ""}


def test_brackets_events_and_filters(tmp_path, caplog):
    day = 86400.0
    t0 = utc_to_gps("2019-03-10T06:00:00")
    recs = [
        cmcal(t0, "GRACEC", 1), cmcal(t0 + 3600, "GRACEC", 0),              # event 1 ...
        cmcal(t0 + 8 * 3600, "GRACEC", 1), cmcal(t0 + 9 * 3600, "GRACEC", 0),  # ... merged
        cmcal(t0 + 3 * day, "GRACEX", 1), cmcal(t0 + 3 * day + 7200, "GRACEX", 0),  # both
        cmcal(t0 + 10 * day, "GRACEC", 0),                                  # stop alone
        cmcal(t0 + 20 * day, "GRACED", 1), cmcal(t0 + 20 * day + 60, "GRACED", 1),
        cmcal(t0 + 20 * day + 600, "GRACED", 0),                            # start twice
        cmcal(t0 + 30 * day, "GRACEC", 1),                                  # no stop
    ]
    s = soe.read_soe(soe.write_soe(tmp_path / "s.txt", recs))
    with caplog.at_level(logging.WARNING, logger="cmoffset.soe"):
        bc = soe.cmcal_brackets(s, "C")
    assert bc.attrs["n_unmatched_stops"] == 1 and bc.attrs["n_unmatched_starts"] == 1
    assert "without a start" in caplog.text and "without a stop" in caplog.text
    assert len(bc) == 3
    bd = soe.cmcal_brackets(s, "D")
    assert bd.attrs["n_unmatched_starts"] == 1
    assert list(bd["start"]) == [t0 + 3 * day, t0 + 20 * day + 60]

    ev = soe.group_events(s, ["C", "D"], merge_gap_h=24)
    assert list(ev["event_id"]) == ["C_2019-03-10", "C_2019-03-13", "D_2019-03-13",
                                    "D_2019-03-30"]
    assert list(ev["n_brackets"]) == [2, 1, 1, 1]
    assert ev["stop"][0] == t0 + 9 * 3600
    # a smaller merge gap (6 h < the 7 h between the first two brackets) splits event 1
    ev6 = soe.group_events(s, "C", merge_gap_h=6)
    assert list(ev6["n_brackets"]) == [1, 1, 1]
    assert list(ev6["event_id"]) == ["C_2019-03-10", "C_2019-03-10_2", "C_2019-03-13"]
    # date filters: [start, stop + 1 day)
    f = soe.group_events(s, ["C", "D"], start="2019-03-13", stop=dt.date(2019, 3, 13))
    assert list(f["event_id"]) == ["C_2019-03-13", "D_2019-03-13"]
    assert soe.group_events(s, ["C"], start="2019-03-11", stop="2019-03-12").empty


def test_event_id_is_the_utc_day(tmp_path):
    # the id is the UTC day of the first start: 23:59:55 UTC is the previous day even
    # though it is 00:00:13 on the GPS scale (GPS - UTC = 18 s)
    t = utc_to_gps("2019-03-10T00:00:00") + 10.0                # 00:00:10 UTC
    t_prev = utc_to_gps("2019-03-10T00:00:00") - 5.0            # 23:59:55 UTC
    recs = [cmcal(t_prev, "GRACEC", 1), cmcal(t_prev + 60, "GRACEC", 0),
            cmcal(t + 5 * 86400, "GRACEC", 1), cmcal(t + 5 * 86400 + 60, "GRACEC", 0)]
    s = soe.read_soe(soe.write_soe(tmp_path / "s.txt", recs))
    assert list(soe.group_events(s, "C")["event_id"]) == ["C_2019-03-09", "C_2019-03-15"]


def test_jpl_vcm_after(tmp_path, caplog):
    recs = [
        {"time": 100.0, "spacecraft": "GRACEC", "event": "VCM", "values": (1e-4, 2e-4, 3e-4)},
        {"time": 200.0, "spacecraft": "GRACED", "event": "VCM", "values": (9e-4, 9e-4, 9e-4)},
        {"time": 300.0, "spacecraft": "GRACEC", "event": "VCM", "values": (1e-4, 2e-4)},
        {"time": 400.0, "spacecraft": "GRACEX", "event": "VCM", "values": (4e-4, 5e-4, 6e-4)},
    ]
    s = soe.read_soe(soe.write_soe(tmp_path / "s.txt", recs))
    t, d = soe.jpl_vcm_after(s, "C", 100.0)
    assert t == 100.0 and np.array_equal(d, [1e-4, 2e-4, 3e-4])
    with caplog.at_level(logging.WARNING, logger="cmoffset.soe"):
        t, d = soe.jpl_vcm_after(s, "C", 150.0)
    assert t == 400.0 and np.array_equal(d, [4e-4, 5e-4, 6e-4])
    assert "expected 3" in caplog.text
    assert soe.jpl_vcm_after(s, "D", 150.0)[0] == 200.0
    assert soe.jpl_vcm_after(s, "C", 401.0) is None
    with pytest.raises(ValueError):
        soe.jpl_vcm_after(s, "E", 0.0)


def test_pair_jpl_vcm_age_trim_and_next_event(tmp_path):
    day = 86400.0
    stop = utc_to_gps("2019-03-10T12:00:00")
    vcm = {"spacecraft": "GRACEC", "event": "VCM", "values": (1e-4, -2e-5, 3e-6)}
    s = soe.read_soe(soe.write_soe(tmp_path / "s.txt", [dict(vcm, time=stop + 0.5 * day)]))
    p = soe.pair_jpl_vcm(s, "C", stop, max_age_d=7.0)
    assert p.paired and p.time == stop + 0.5 * day and p.age_d == pytest.approx(0.5)
    assert np.array_equal(p.d_srf_m, [1e-4, -2e-5, 3e-6])
    # older than the limit: no pairing, the reason names the age and the key
    p = soe.pair_jpl_vcm(s, "C", stop, max_age_d=0.25)
    assert not p.paired and p.d_srf_m is None and "0.5 d" in p.reason and "jpl_max_age_d" in p.reason
    # a trim whose UTC day overlaps (stop, VCM]: the VCM describes the trimmed spacecraft
    trim_day = utc_to_gps("2019-03-10")              # 00:00 UTC of the stop's own day
    p = soe.pair_jpl_vcm(s, "C", stop, 7.0, trim_times_gps=[trim_day])
    assert not p.paired and "2019-03-10" in p.reason
    # trims wholly before the stop's day or after the VCM do not matter
    p = soe.pair_jpl_vcm(s, "C", stop, 7.0, trim_times_gps=[trim_day - day, stop + 2 * day])
    assert p.paired
    # the next calibration starts before the VCM: it is that event's
    p = soe.pair_jpl_vcm(s, "C", stop, 7.0, next_start_gps=stop + 0.25 * day)
    assert not p.paired and "next calibration" in p.reason
    assert soe.pair_jpl_vcm(s, "C", stop + day, 7.0).reason == "no VCM record after the bracket"
