"""TN-01a_SCE: campaigns, manoeuvres, trims and ACC modes from the real extract; writer round trip.

The expected values below are read by hand from ``shared/real/TN-01a_SCE_2018-05_2019-06.txt``
(line numbers in comments). SCE clock times are UTC; GPS = UTC + 18 s since 2017.
"""

from __future__ import annotations

import datetime as dt
import json
import logging
import math

import pandas as pd
import pytest

from cmoffset.io import coverage as K
from cmoffset.io import sce as S
from cmoffset.io import sce_trims as T
from cmoffset.io import soe
from cmoffset.errors import Level1FormatError
from cmoffset.simulate.mission import read_trims
from cmoffset.timeutil import utc_to_gps
from testpaths import REPO_ROOT

REPO = REPO_ROOT
SCE_NAME = "TN-01a_SCE_2018-05_2019-06.txt"
GPS_MINUS_UTC_S = 18.0  # leap seconds in force over 2018-2019
J2000_GPS = dt.datetime(2000, 1, 1, 12, 0, 0)


def gps(text):
    """GPS s of a UTC 'YYYY-MM-DD HH:MM[:SS]' (computed here, not with the library)."""
    t = dt.datetime.fromisoformat(text)
    return (t - J2000_GPS).total_seconds() + GPS_MINUS_UTC_S


@pytest.fixture(scope="module")
def real(real_dir):
    return S.read_sce(real_dir / SCE_NAME)


def sat_campaigns(sce, sat, continued=False):
    c = sce.campaigns
    return c[(c.satellite == sat) & (c.continued == continued)].reset_index(drop=True)


# GRACE-C, every CoM calibration paragraph of the extract, in file order:
# (entry date, span start, span stop, [(kind, start, stop or None) as written], n ??:??)
C_CAMPAIGNS = [
    ("2018-06-04", "2018-06-04 11:31", "2018-06-04 14:48",  # line 26, a test
     [("roll", "2018-06-04 11:44", None), ("pitch", "2018-06-04 13:19", None),
      ("yaw", "2018-06-04 14:40", None)], 0),
    ("2018-06-06", "2018-06-06 01:05", "2018-06-06 15:40",  # line 34
     [("pitch", "2018-06-06 01:20", None), ("pitch", "2018-06-06 11:02", None),
      ("pitch", "2018-06-06 12:36", None), ("roll", "2018-06-06 07:52", None),
      ("roll", "2018-06-06 09:27", None), ("yaw", "2018-06-06 13:57", None),
      ("yaw", "2018-06-06 15:31", None)], 0),
    ("2018-06-21", "2018-06-21 01:10", "2018-06-21 04:30",  # line 43, short
     [("yaw", "2018-06-21 01:23", None), ("roll", "2018-06-21 02:42", None),
      ("pitch", "2018-06-21 04:18", None)], 0),
    ("2018-07-28", "2018-07-28 22:30", "2018-07-29 10:00",  # line 66, over midnight
     [("yaw", "2018-07-28 22:51", None), ("yaw", "2018-07-29 00:25", None),
      ("roll", "2018-07-29 03:10", None), ("roll", "2018-07-29 04:45", None),
      ("pitch", "2018-07-29 06:19", None), ("pitch", "2018-07-29 07:54", None),
      ("pitch", "2018-07-29 09:53", None)], 0),
    ("2018-10-30", "2018-10-30 15:57", "2018-10-31 03:30", [], 0),  # line 71
    ("2018-11-08", "2018-11-08 01:20", "2018-11-08 16:21", [], 0),  # line 75
    ("2018-12-11", "2018-12-11 00:21", "2018-12-11 13:40",  # line 77, stated stops
     [("yaw", "2018-12-11 00:21", "2018-12-11 00:24"), ("roll", "2018-12-11 02:21", "2018-12-11 02:24"),
      ("roll", "2018-12-11 03:55", "2018-12-11 03:58"), ("pitch", "2018-12-11 05:30", "2018-12-11 05:33"),
      ("pitch", "2018-12-11 07:04", "2018-12-11 07:07"), ("pitch", "2018-12-11 11:23", "2018-12-11 11:26"),
      ("yaw", "2018-12-11 13:37", "2018-12-11 13:40")], 0),
    ("2019-01-16", "2019-01-16 14:30", "2019-01-16 23:45",  # line 99, HH:MM:SS
     [("roll", "2019-01-16 14:30:00", "2019-01-16 14:33:00"),
      ("roll", "2019-01-16 16:04:00", "2019-01-16 16:07:00"),
      ("pitch", "2019-01-16 17:39:00", "2019-01-16 17:42:00"),
      ("pitch", "2019-01-16 19:13:00", "2019-01-16 19:16:00"),
      ("yaw", "2019-01-16 22:08:30", "2019-01-16 22:11:30"),
      ("yaw", "2019-01-16 23:42:30", "2019-01-16 23:45:30")], 0),
    ("2019-01-17", "2019-01-17 09:10", "2019-01-17 09:13",  # line 119
     [("pitch", "2019-01-17 09:10:00", "2019-01-17 09:13:00")], 0),
    ("2019-02-26", "2019-02-26 05:35", "2019-02-26 18:40",  # line 122
     [("pitch", "2019-02-26 05:48", None), ("pitch", "2019-02-26 12:20", None),
      ("pitch", "2019-02-26 15:28", None), ("yaw", "2019-02-26 08:02", None),
      ("yaw", "2019-02-26 18:25", None), ("roll", "2019-02-26 10:45", None),
      ("roll", "2019-02-26 13:54", None)], 0),
    ("2019-03-26", "2019-03-26 15:46", "2019-03-27 03:40",  # line 126, two pitches ??:??
     [("yaw", "2019-03-26 16:16", None), ("yaw", "2019-03-26 17:50", None),
      ("roll", "2019-03-26 19:39", None), ("roll", "2019-03-26 21:14", None),
      ("pitch", "2019-03-26 22:49", None), ("pitch", None, None), ("pitch", None, None)], 2),
    ("2019-04-24", "2019-04-24 12:53", "2019-04-24 23:42",  # line 136
     [("pitch", "2019-04-24 12:53", "2019-04-24 12:56"), ("pitch", "2019-04-24 14:12", "2019-04-24 14:15"),
      ("yaw", "2019-04-24 15:21", "2019-04-24 15:24"), ("pitch", "2019-04-24 17:21", "2019-04-24 17:24"),
      ("roll", "2019-04-24 20:30", "2019-04-24 20:33"), ("roll", "2019-04-24 23:39", "2019-04-24 23:42")], 0),
    ("2019-04-25", "2019-04-25 01:29", "2019-04-25 01:32",  # line 149
     [("yaw", "2019-04-25 01:29", "2019-04-25 01:32")], 0),
    ("2019-05-24", "2019-05-23 23:30", "2019-05-24 14:15",  # line 157, CMCal start: 20190523
     [("pitch", "2019-05-23 23:48", None), ("pitch", "2019-05-24 09:29", None),
      ("pitch", "2019-05-24 11:03", None), ("roll", "2019-05-24 06:21", None),
      ("roll", "2019-05-24 08:05", None), ("yaw", "2019-05-24 12:24", None),
      ("yaw", "2019-05-24 13:59", None)], 0),
    ("2019-06-22", "2019-06-22 22:30", "2019-06-23 13:15",  # line 166, pitch 03:27 next day
     [("pitch", "2019-06-23 03:27", None), ("pitch", "2019-06-23 06:35", None),
      ("pitch", "2019-06-23 08:35", None), ("roll", "2019-06-23 09:55", None),
      ("roll", "2019-06-23 12:53", None), ("yaw", "2019-06-22 23:07", None),
      ("yaw", "2019-06-23 00:42", None)], 0),
]


def manoeuvre_tuples(manoeuvres):
    return [(m["kind"], m["start_gps"], m["stop_gps"]) for m in manoeuvres]


def expected_tuples(manoeuvres):
    """As written, in time order (the reader sorts a paragraph's manoeuvres by start); a "??:??"
    manoeuvre (start None) as written, right after the time written before it."""
    timed = sorted(((k, gps(a), gps(b) if b else None) for k, a, b in manoeuvres if a), key=lambda m: m[1])
    out, last = list(timed), None
    for k, a, b in manoeuvres:
        if a:
            last = gps(a)
            continue
        at = 0 if last is None else max(i for i, m in enumerate(out) if m[1] is not None and m[1] <= last) + 1
        while at < len(out) and out[at][1] is None:
            at += 1
        out.insert(at, (k, None, None))
    return out


def test_utc_to_gps_is_plus_18_s(real):
    c = sat_campaigns(real, "C")
    row = c[c.entry_date == "2018-06-06"].iloc[0]
    # 2018-06-06 01:05 UTC = 01:05:18 GPS = 581519118 s past J2000 (GPS); test_soe's anchor:
    # 581521894.3 s = 2018-06-06 01:51:34.3 GPS, 2776.3 s later
    assert row.start_gps == 581519118.0 == gps("2018-06-06 01:05")


def test_real_grace_c_campaigns(real):
    c = sat_campaigns(real, "C")
    assert list(c.entry_date) == [e[0] for e in C_CAMPAIGNS]
    for (_, row), (day, a, b, man, n_unknown) in zip(c.iterrows(), C_CAMPAIGNS):
        assert (row.start_gps, row.stop_gps) == (gps(a), gps(b)), day
        assert manoeuvre_tuples(row.manoeuvres) == expected_tuples(man), day
        assert row.n_unknown_times == n_unknown, day
    assert list(c.test) == [d == "2018-06-04" for d, *_ in C_CAMPAIGNS]
    assert list(c.short) == [d == "2018-06-21" for d, *_ in C_CAMPAIGNS]
    assert list(c.first_line) == [26, 34, 43, 66, 71, 75, 77, 99, 119, 122, 126, 136, 149, 157, 166]


def test_real_continuations(real):
    cont = real.campaigns[real.campaigns.continued]
    # line 73-74: "continued CoM calibration until 03:30"; line 134: "continued See 2019-03-26"
    assert list(zip(cont.satellite, cont.first_line)) == [("C", 73), ("D", 74), ("C", 134), ("D", 134)]
    assert list(cont.stop_gps[:2]) == [gps("2018-10-31 03:30"), gps("2018-10-31 05:50")]
    assert cont.start_gps.isna().all() and cont.stop_gps[2:].isna().all()
    assert real.unparsed == []


def test_real_grace_d_campaigns(real):
    d = sat_campaigns(real, "D").set_index("entry_date")
    assert list(d.index) == ["2018-06-04", "2018-06-06", "2018-06-21", "2018-10-30", "2018-11-08",
                             "2018-12-11", "2019-01-16", "2019-03-26", "2019-04-24", "2019-04-25",
                             "2019-05-24", "2019-06-22"]
    # line 107: "10:11:30 - 101430 yaw maneuver" (the compact stop form)
    assert manoeuvre_tuples(d.loc["2019-01-16", "manoeuvres"])[0] == \
        ("yaw", gps("2019-01-16 10:11:30"), gps("2019-01-16 10:14:30"))
    assert len(d.loc["2019-01-16", "manoeuvres"]) == 7
    # line 130: NOM-AH 2019-03-26 12:45 - 2019-03-27 04:20, one roll and one yaw ??:??
    assert (d.loc["2019-03-26", "start_gps"], d.loc["2019-03-26", "stop_gps"]) == \
        (gps("2019-03-26 12:45"), gps("2019-03-27 04:20"))
    assert d.loc["2019-03-26", "n_unknown_times"] == 2
    # "Roll maneuver at 13:22, ??:??" ... "Yaw maneuver at 19:25, ??:??": all seven named, the
    # untimed ones in the log's order, each after the time written before it
    assert [(m["kind"], m["start_gps"]) for m in d.loc["2019-03-26", "manoeuvres"]] == [
        ("roll", gps("2019-03-26 13:22")), ("roll", None), ("pitch", gps("2019-03-26 15:20")),
        ("pitch", gps("2019-03-26 16:31")), ("pitch", gps("2019-03-26 18:05")),
        ("yaw", gps("2019-03-26 19:25")), ("yaw", None)]
    # line 170: span from 20:26, so pitch 20:54 and 22:52 are on 06-22, 02:02 on 06-23
    assert manoeuvre_tuples(d.loc["2019-06-22", "manoeuvres"])[:3] == expected_tuples(
        [("pitch", "2019-06-22 20:54", None), ("pitch", "2019-06-22 22:52", None),
         ("pitch", "2019-06-23 02:02", None)])
    # line 161: "Roll: 03:12, 04:45," (trailing comma)
    kinds = [m["kind"] for m in d.loc["2019-05-24", "manoeuvres"]]  # in time order
    assert sorted(kinds) == ["pitch"] * 3 + ["roll"] * 2 + ["yaw"] * 2
    assert kinds == ["yaw", "yaw", "roll", "roll", "pitch", "pitch", "pitch"]


def test_look_alikes_are_not_campaigns(real):
    # lines 15-20: thruster calibration and drift-stop manoeuvres; line 135: thruster plateau test
    lines = set(real.campaigns.first_line)
    assert not lines & {15, 16, 17, 18, 19, 20, 135}
    assert not set(real.campaigns.entry_date) & {"2018-05-24", "2018-05-25", "2018-05-26"}


def test_real_events(real):
    ev = S.sce_events(real, ["C", "D"])
    c = ev[ev.satellite == "C"].set_index("event_id")
    assert list(c.index) == ["C_2018-06-04", "C_2018-06-06", "C_2018-06-21", "C_2018-07-28",
                             "C_2018-10-30", "C_2018-11-08", "C_2018-12-11", "C_2019-01-16",
                             "C_2019-02-26", "C_2019-03-26", "C_2019-04-24", "C_2019-05-23",
                             "C_2019-06-22"]
    assert list(c.test) == [True] + [False] * 12
    # the merged campaigns: two entries, the next day's last pitch/yaw, the "continued See .."
    assert c.loc["C_2018-10-30", ["start", "stop", "n_brackets"]].tolist() == \
        [gps("2018-10-30 15:57"), gps("2018-10-31 03:30"), 2]
    assert c.loc["C_2019-01-16", ["start", "stop", "n_brackets"]].tolist() == \
        [gps("2019-01-16 14:30"), gps("2019-01-17 09:13"), 2]
    assert c.loc["C_2018-10-30", "brackets"] == [[gps("2018-10-30 15:57"), gps("2018-10-31 03:30")],
                                                 [gps("2018-10-31 03:30"), gps("2018-10-31 03:30")]]
    assert c.loc["C_2019-03-26", "n_brackets"] == 2 and 134 in c.loc["C_2019-03-26", "sce_lines"]
    assert len(c.loc["C_2019-03-26", "brackets"]) == 1  # "continued See .." states no time
    assert c.loc["C_2019-03-26", "n_unknown_times"] == 2
    assert c.loc["C_2019-04-24", ["start", "stop", "n_brackets"]].tolist() == \
        [gps("2019-04-24 12:53"), gps("2019-04-25 01:32"), 2]
    # the UTC day of the start names the event: CMCal start 20190523 23:30 (entry 2019-05-24)
    assert c.loc["C_2019-05-23", "start"] == gps("2019-05-23 23:30")
    man = c.loc["C_2019-06-22", "manoeuvres"]
    assert [m["start_gps"] for m in man] == sorted(m["start_gps"] for m in man)
    assert man[0]["kind"] == "yaw" and man[0]["start_gps"] == gps("2019-06-22 23:07")
    assert n_events(ev, "D") == 11  # 2018-10-30/31, 2019-03-26/27 and 2019-04-24/25 merged
    # D's 2019-04-24 span stops 22:05 but its roll runs 22:05 - 22:08: the extent is the union
    d = ev[ev.satellite == "D"].set_index("event_id")
    assert d.loc["D_2019-04-24", "stop"] == gps("2019-04-25 02:52")


def n_events(ev, sat):
    return int((ev.satellite == sat).sum())


def test_event_window_like_group_events(real):
    ev = S.sce_events(real, "C", start="2018-06-05", stop=dt.date(2018, 12, 11))
    assert list(ev.event_id) == ["C_2018-06-06", "C_2018-06-21", "C_2018-07-28", "C_2018-10-30",
                                 "C_2018-11-08", "C_2018-12-11"]
    assert list(ev.columns) == S.EVENT_COLUMNS
    with pytest.raises(ValueError, match="'C' or 'D'"):
        S.sce_events(real, "E")


def test_real_trims_moves_and_table2(real, real_dir):
    t = real.trims
    assert list(zip(t.date, t.axis, t.amount_um, t.steps, t.mm, t.line)) == [
        ("2018-07-18", "Y", 51.5, 2487, 6.2, 56), ("2018-07-18", "Y", 51.5, 2488, 6.2, 58),
        ("2018-07-24", "Z", -15.0, 725, -1.8, 62), ("2018-07-24", "Z", -15.0, 724, -1.8, 64)]
    assert list(t.time_gps[:3]) == [gps("2018-07-18 11:55"), gps("2018-07-18 12:06"),
                                    gps("2018-07-24 09:31")]
    assert math.isnan(t.time_gps[3])  # line 64 gives no clock time
    table = T.stated_trims(real, "C")
    assert list(zip(table.date, table.axis, table.amount_um, table.n_moves)) == [
        ("2018-07-18", "Y", 103.0, 2), ("2018-07-24", "Z", -30.0, 2)]
    assert T.stated_trims(real, "D").empty
    # Table 2 (config/trims_gracefo_c.csv) has later trims (2020); the SCE extract covers
    # 2018-05-23 .. 2019-06-23 only, so only that span is compared
    table2 = read_trims(REPO / "config" / "trims_gracefo_c.csv")
    in_extract = table2[(table2.date >= "2018-05-23") & (table2.date <= "2019-06-23")]
    assert len(in_extract) == 2
    assert K.compare_trims(table, in_extract) == []
    assert len(K.compare_trims(table, table2)) == 2  # the 2020 trims are not in the extract


def test_real_acc_lrm_spans(real):
    a = real.acc_modes
    assert list(zip(a.satellite, a.start_gps, a.stop_gps, a.line)) == [
        ("C", gps("2018-06-21 00:01"), gps("2018-06-22 00:00"), 42),  # "00:01 to 24:00"
        ("D", gps("2018-06-21 00:01"), gps("2018-06-22 00:00"), 42),
        ("C", gps("2018-07-18 11:50"), gps("2018-07-18 12:01"), 54),
        ("C", gps("2018-07-24 09:26"), gps("2018-07-24 09:36"), 60)]


def test_real_soe_default_mtea_is_not_a_trim(real, real_dir):
    s = soe.read_soe(real_dir / "TN-01_SOE.txt")
    assert len(s.records[s.records.event == "MTEA"]) == 2  # GRACEC and GRACED defaults
    assert soe.mtea_moves(s).empty
    # the extract's dated records end 2018-06-07: the SCE's July 2018 moves lie beyond it, unchecked
    cov = K.soe_coverage(s)
    assert cov.contains_day("2018-06-07") and not cov.contains_day("2018-07-18")
    assert K.check_trims_against_soe(real.trims, s) == []
    # an SOE that did reach July 2018 and holds no MTEA record there: every move is a problem
    everywhere = K.Coverage("the SOE")
    problems = K.check_trims_against_soe(real.trims, s, soe_cov=everywhere)
    assert len(problems) == 4 and all("has no SOE MTEA record" in p for p in problems)


def write_sce_text(tmp_path, text):
    p = tmp_path / "TN-01a_SCE.txt"
    p.write_text(text)
    return p


def test_unreadable_com_paragraphs_are_reported_and_still_make_events(tmp_path, caplog):
    p = write_sce_text(tmp_path, "\n".join([
        "# header",
        "2020-01-01 GRACE-C Center-of-Mass Calibrations (CMCal) were performed, times in the report",
        "           GRACE-D performed CoM calibration - NOM-AH from 01:00 - 09:00",
        "                                             - Pitch maneuver at about noon",
        "2020-01-02 CoM calibration times to be confirmed",
        "           GRACE-C trim mass moved a little in Y",
        "2020-01-03 GRACE-C, GRACE-D CoM calibration continued See 2020-01-01 Log entries..",
        "           GRACE-D performed a CoM calibration from 2020-01-03 15:57 to 2020-01-02 03:30",
        "           GRACE-C performed a calibration maneuver from 06:19:26 to 06:21:33 "
        "using both OCT thrusters",
    ]) + "\n")
    with caplog.at_level(logging.WARNING, logger="cmoffset.io.sce"):
        s = S.read_sce(p)
    assert [n for n, _, _ in s.unparsed] == [2, 4, 5, 6]
    reasons = [r for _, _, r in s.unparsed]
    assert "no time could be read: the campaign covers 2020-01-01" in reasons[0]
    assert "no time could be read" in reasons[1] and "manoeuvre" in reasons[1]
    assert "the campaign covers 2020-01-02" in reasons[2]
    assert "trim mass moved but states no move" in reasons[3]
    warned = {n: r for n, _, r in s.warnings}
    assert "names no satellite" in warned[5] and "taken as GRACE-C and GRACE-D" in warned[5]
    assert "stops (2020-01-02 03:30) before it starts (2020-01-03 15:57)" in warned[8]
    assert len(caplog.records) == 2  # one line for the unread, one for the contradictions
    assert str(p) in caplog.text and "lines 2, 4, 5, 6" in caplog.text
    # every mention is a campaign; the look-alike (line 9) is not
    c = s.campaigns
    assert list(zip(c.satellite, c.first_line, c.times_from)) == [
        ("C", 2, "day"), ("D", 3, "text"), ("C", 5, "day"), ("D", 5, "day"), ("C", 7, "day"),
        ("D", 7, "day"), ("D", 8, "day")]
    ev = S.sce_events(s, ["C", "D"]).set_index("event_id")
    # no event covers 01-02 or 01-03 for the timeless mentions to join: each makes its own
    assert list(ev.index) == ["C_2020-01-01", "D_2020-01-01", "C_2020-01-02", "D_2020-01-02",
                              "C_2020-01-03", "D_2020-01-03"]
    assert ev.loc["D_2020-01-01", ["start", "stop", "times_from"]].tolist() == [
        gps("2020-01-01 01:00"), gps("2020-01-01 09:00"), "text"]
    assert ev.loc["C_2020-01-01", ["start", "stop", "times_from"]].tolist() == [
        gps("2020-01-01 00:00"), gps("2020-01-02 00:00"), "day"]
    assert ev.loc["D_2020-01-03", "n_brackets"] == 2  # the continuation and the contradictory span
    assert s.trims.empty


def t(text):
    return utc_to_gps(dt.datetime.fromisoformat(text))


def table(rows):
    return pd.DataFrame(rows, columns=["date", "axis", "amount_um"])


def test_compare_trims_reports_missing_extra_and_amount():
    sce_t = table([("2020-02-06", "X", -113.0), ("2020-05-14", "Z", -32.0), ("2021-01-01", "Y", 10.0)])
    other = table([("2020-02-06", "X", -113.04), ("2020-05-14", "Z", -31.0), ("2022-01-01", "X", 5.0)])
    problems = K.compare_trims(sce_t, other)
    assert problems == [
        "2020-05-14 Z: amount -32.0 µm in the SCE, -31.0 µm in the other table (tolerance 0.05 µm)",
        "2021-01-01 Y: +10.0 µm in the SCE, missing from the other table",
        "2022-01-01 X: +5.0 µm in the other table, not in the SCE"]
    assert K.compare_trims(sce_t, sce_t) == []


def test_check_trims_against_soe(tmp_path):
    recs = [
        {"time": 0.0, "spacecraft": "GRACEC", "event": "MTEA", "values": (0.0, 0.0, 0.0),
         "comment": "Initial default"},
        {"time": t("2020-02-06 11:55:00"), "spacecraft": "GRACEC", "event": "MTEA",
         "values": (-6.83, 0.0, 0.0)},                       # matches the SCE's -6.8 mm
        {"time": t("2020-02-06 12:06:00"), "spacecraft": "GRACEC", "event": "MTEA",
         "values": (-6.6, 0.0, 0.0)},                        # 0.2 mm off the SCE's -6.8
        {"time": t("2020-05-14 10:00:00"), "spacecraft": "GRACEC", "event": "MTEA",
         "values": (0.0, 0.0, -4.0)},                        # not in the SCE
    ]
    s = soe.read_soe(soe.write_soe(tmp_path / "TN-01_SOE.txt", recs))
    moves = pd.DataFrame([("C", "2020-02-06", "X", -6.8, 10), ("C", "2020-02-06", "X", -6.8, 12)],
                         columns=["satellite", "date", "axis", "mm", "line"])
    problems = K.check_trims_against_soe(moves, s)
    assert problems == [
        "SCE line 12: GRACE-C 2020-02-06 X -6.8 mm has no SOE MTEA record",
        "SOE line 3: MTEA GRACEC 2020-02-06 X -6.600 mm has no SCE trim move",
        "SOE line 4: MTEA GRACEC 2020-05-14 Z -4.000 mm has no SCE trim move"]


def test_other_wordings_and_rollover_without_a_span(tmp_path):
    p = write_sce_text(tmp_path, "\n".join([
        "2020-03-01 GRACE-C CMCal started at 10:00 and will end at 2020-03-02 02:00",
        "           GRACE-D Center-of-Mass Calibrations (CMCal) were performed from 01:00 to 05:00",
        "2020-04-01 GRACE-C performed CoM calibration",
        "                  - Yaw maneuver at 22:51, 00:25",
        "                  - Roll maneuver at 23:10",
    ]) + "\n")
    s = S.read_sce(p)
    assert s.unparsed == []
    c = s.campaigns
    assert list(zip(c.satellite, c.start_gps, c.stop_gps))[:2] == [
        ("C", gps("2020-03-01 10:00"), gps("2020-03-02 02:00")),
        ("D", gps("2020-03-01 01:00"), gps("2020-03-01 05:00"))]
    # no span: a time earlier than the previous one of its list is on the next day
    assert math.isnan(c.start_gps[2])
    assert manoeuvre_tuples(c.manoeuvres[2]) == expected_tuples(
        [("yaw", "2020-04-01 22:51", None), ("yaw", "2020-04-02 00:25", None),
         ("roll", "2020-04-01 23:10", None)])
    # the extent of a campaign without a span: first start to last start + 3 min, ± the minute's rounding
    ev = S.sce_events(s, "C").set_index("event_id")
    assert ev.loc["C_2020-04-01", ["start", "stop"]].tolist() == [
        gps("2020-04-01 22:51") - S.LOG_ROUNDING_S,
        gps("2020-04-02 00:25") + S.MANOEUVRE_DURATION_S + S.LOG_ROUNDING_S]


def test_header_without_colon_blocks_and_bad_entry_date(tmp_path, caplog):
    p = write_sce_text(tmp_path, "\n".join([
        "2020-05-01 CoM calibration test on both spacecraft - op",
        "           GRACE-C CMCal start: 20200501 01:00, CMCal end: 20200501 05:00",
        "           GRACE-D CMCal start: 20200501 02:00, CMCal end: 20200501 06:00",
        "2020-06-01 GRACE-C continued CoM calibration until 03:30",
    ]) + "\n")
    with caplog.at_level(logging.WARNING, logger="cmoffset.io.sce"):
        s = S.read_sce(p)
        ev = S.sce_events(s, ["C", "D"])
    assert s.unparsed == []
    assert list(zip(s.campaigns.satellite, s.campaigns.test)) == [("C", True), ("D", True),
                                                                  ("C", False)]
    # the 2020-06-01 continuation has no campaign to extend within 24 h: an event of its own,
    # the longest campaign before its stated stop, named by its entry, reported
    assert list(ev.event_id) == ["C_2020-05-01", "D_2020-05-01", "C_2020-06-01"]
    last = ev.iloc[-1]
    assert (last.start, last.stop, last.times_from) == (
        gps("2020-06-01 03:30") - S.LONGEST_CAMPAIGN_H * 3600.0, gps("2020-06-01 03:30"), "day")
    assert f"{p}:4: GRACEC's CoM calibration is known only by its stop" in caplog.text
    bad = write_sce_text(tmp_path, "2019-02-30 GRACE-C performed CoM calibration\n")
    with pytest.raises(Level1FormatError, match=r"TN-01a_SCE.txt:1: entry date 2019-02-30 .*"
                       r"\(expected YYYY-MM-DD\)"):
        S.read_sce(bad)


def test_trim_steps_mm_reproduce_the_real_moves(real):
    # the SCE states amounts to 0.1 µm: +-0.05 µm is +-0.05 / UM_PER_STEP = 2.4 steps
    step_tol = 0.05 / T.UM_PER_STEP
    for _, mv in real.trims.iterrows():
        steps, mm = T.trim_steps_mm(mv.amount_um)
        assert abs(steps - mv.steps) <= step_tol
        assert round(mm, 1) == mv.mm


def test_same_day_events_get_suffixed_ids_and_json_manoeuvres(tmp_path):
    p = write_sce_text(tmp_path, "\n".join([
        "2020-01-01 GRACE-C performed a CoM calibration from 01:00 to 02:00",
        "                  - 01:10 - 01:13 Pitch maneuver",
        "           GRACE-C performed a CoM calibration from 05:00 to 06:00",
    ]) + "\n")
    s = S.read_sce(p)
    assert list(S.sce_events(s, "C").event_id) == ["C_2020-01-01"]  # 3 h apart: one event
    ev = S.sce_events(s, "C", merge_gap_h=1.0)
    assert list(ev.event_id) == ["C_2020-01-01", "C_2020-01-01_2"]
    back = json.loads(json.dumps(ev.to_dict("records")))
    assert back[0]["manoeuvres"] == [{"kind": "pitch", "start_gps": gps("2020-01-01 01:10"),
                                      "stop_gps": gps("2020-01-01 01:13"), "line": 2}]
