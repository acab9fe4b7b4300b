"""Sequence of events: parsing, deleted and unparsed lines, writing; the real SOE extract."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from cmoffset.io import soe
from cmoffset.timeutil import utc_to_gps
from testpaths import REPO_ROOT

SAMPLES = Path("/work/shared/samples")
if not SAMPLES.exists():
    SAMPLES = REPO_ROOT.parent / "shared" / "samples"


def test_sample(caplog):
    with caplog.at_level(logging.WARNING, logger="cmoffset.io.soe"):
        s = soe.read_soe(SAMPLES / "TN-01_SOE.sample.txt")
    assert len(s.records) == 5 and s.n_deleted == 1
    assert [n for n, _ in s.unparsed] == [1]
    assert "1 lines do not parse" in caplog.text
    vcm = s.records[s.records.event == "VCM"].iloc[-1]
    assert vcm["values"] == (0.0000971, -0.0000993, 0.0000452)
    assert vcm["comment"] == "CoM in SRF after the calibration"


def test_the_real_soe_extract(real_dir):
    """GRACE-FO's SOE (the 2018-05-23 .. 06-07 extract): 60 lines, 6 of them deleted (first field x), every
    other one a record; no CMCAL record, and the only VCM and MTEA records are the all-zero defaults."""
    path = real_dir / "TN-01_SOE.txt"
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    s = soe.read_soe(path)
    assert len(lines) == 60
    assert s.n_deleted == sum(ln.split()[0] == "x" for ln in lines) == 6
    assert s.unparsed == [] and len(s.records) == 54
    ev = s.records["event"]
    assert "CMCAL" not in set(ev)
    assert {tuple(v) for v in s.records[ev == "VCM"]["values"]} == {(0.0, 0.0, 0.0)}
    assert set(s.records[ev == "VCM"]["time"]) == {0.0}
    manv = s.records[ev == "MANV"]
    # 2018-05-24 GRACE-C thruster calibration manoeuvre: 06:19:26 UTC in the SCE, 06:19:44 GPS here
    first = manv.iloc[0]
    assert first["spacecraft"] == "GRACEC" and first["time"] == pytest.approx(580414784.600034)
    assert first["values"] == (127.0, 0.0988, 0.0, 0.0) and first["comment"].endswith("(2018-05-24 06:19:44)")
    assert utc_to_gps("2018-05-24T06:19:26") == pytest.approx(first["time"], abs=1.0)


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
