"""The operators' log in any wording: the held-out real text, the MTEA trims, constructed wordings.

The reader (cmoffset.io.sce) was built on ``TN-01a_SCE_2018-05_2019-06.txt`` (test_sce.py) and
then run, unchanged, on ``TN-01a_SCE_2019-07_2020-05.txt`` before that text was read: it found
every campaign, manoeuvre and trim but put one stop a day late (line 14, "which started at 17:00
the previous day ended at 01:53"). The expected values below are read by hand from the files
(line numbers in comments). SCE clock times are UTC; GPS = UTC + 18 s since 2017.
"""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from cmoffset.io import coverage as K
from cmoffset.io import sce as S
from cmoffset.io import sce_trims as T
from cmoffset.io import soe

GPS_MINUS_UTC_S = 18.0
J2000_GPS = dt.datetime(2000, 1, 1, 12, 0, 0)
LATER = "TN-01a_SCE_2019-07_2020-05.txt"
EARLIER = "TN-01a_SCE_2018-05_2019-06.txt"


def gps(text):
    """GPS s of a UTC 'YYYY-MM-DD HH:MM[:SS]' (computed here, not with the library)."""
    return (dt.datetime.fromisoformat(text) - J2000_GPS).total_seconds() + GPS_MINUS_UTC_S


def times(day, kind, *clocks):
    return [(kind, f"{day} {c}") for c in clocks]


@pytest.fixture(scope="module")
def later(real_dir):
    return S.read_sce(real_dir / LATER)


# GRACE-C of the later text: event id, span (start, stop) of the event, manoeuvres (kind, UTC start)
C_LATER = {
    "C_2019-07-24": ("2019-07-24 06:20", "2019-07-24 16:35", []),  # line 12: the span only
    "C_2019-08-26": ("2019-08-26 03:55", "2019-08-26 19:10",  # line 17, "will end at"
                     times("2019-08-26", "yaw", "17:04", "18:39") + times("2019-08-26", "pitch", "04:28", "07:22", "10:33")
                     + times("2019-08-26", "roll", "12:06", "15:16")),
    # line 25: "started at 04:35 and ended on 2019-09-29 at 02:43", "(next day)" lists; the first
    # yaw (04:32) is logged 3 min before the stated start, so the event opens with it
    "C_2019-09-28": ("2019-09-28 04:32", "2019-09-29 02:43",
                     times("2019-09-28", "yaw", "04:32") + times("2019-09-29", "yaw", "02:36")
                     + times("2019-09-28", "pitch", "14:15", "15:50") + times("2019-09-29", "pitch", "01:41")
                     + times("2019-09-28", "roll", "18:59", "22:08")),
    # line 33: "Center-of-Mass Calibrations (CMCal) were performed ... executed on 01-Feb at:" (no span)
    "C_2020-02-01": ("2020-02-01 04:49", "2020-02-01 19:00",
                     times("2020-02-01", "pitch", "04:49", "06:37", "08:12") + times("2020-02-01", "roll", "09:46", "11:21")
                     + times("2020-02-01", "yaw", "17:25", "19:00")),
    # line 43: the paragraph opens with LRI times (01:57, 02:05) that are not the campaign's
    "C_2020-02-14": ("2020-02-14 03:17", "2020-02-14 17:27",
                     times("2020-02-14", "pitch", "03:17", "06:50", "08:25") + times("2020-02-14", "roll", "11:34", "13:08")
                     + times("2020-02-14", "yaw", "05:30", "17:27")),
    "C_2020-05-09": ("2020-05-09 10:26", "2020-05-09 21:28",  # line 51, no span: the manoeuvres
                     times("2020-05-09", "yaw", "10:26", "12:01") + times("2020-05-09", "pitch", "13:49", "15:23", "21:28")
                     + times("2020-05-09", "roll", "16:58", "18:33")),
    # lines 61 and 65: one campaign written on two days ("executed on 15-May" / "on 16-May")
    "C_2020-05-15": ("2020-05-15 21:28", "2020-05-16 08:30",
                     times("2020-05-15", "yaw", "21:28", "23:03") + times("2020-05-16", "roll", "01:47", "03:21")
                     + times("2020-05-16", "pitch", "04:56", "06:30", "08:30")),
}
D_LATER = {
    # lines 13-14: "ended at 01:53 the following day", and the next day's "which started at 17:00
    # the previous day ended at 01:53": one event, to 07-25 01:53 (first contact: 07-26 01:53)
    "D_2019-07-24": ("2019-07-24 17:00", "2019-07-25 01:53", []),
    "D_2019-08-27": ("2019-08-27 03:30", "2019-08-27 18:50",
                     times("2019-08-27", "pitch", "04:07", "07:01", "10:11") + times("2019-08-27", "roll", "11:45", "14:55")
                     + times("2019-08-27", "yaw", "16:43", "18:18")),
    # line 29: "started at 02:06"; the first pitch is logged at 02:03
    "D_2019-09-28": ("2019-09-28 02:03", "2019-09-28 16:21",
                     times("2019-09-28", "pitch", "02:03", "06:23", "09:31") + times("2019-09-28", "roll", "11:06", "12:41")
                     + times("2019-09-28", "yaw", "14:39", "16:14")),
}


def check_events(ev, expected):
    got = ev.set_index("event_id")
    assert list(got.index) == list(expected)
    for eid, (a, b, man) in expected.items():
        row = got.loc[eid]
        # a manoeuvre logged at HH:MM covers the minute's rounding before it, 3 min and the rounding after
        start = min([gps(a)] + [gps(t) - S.LOG_ROUNDING_S for _, t in man])
        stop = max([gps(b)] + [gps(t) + S.MANOEUVRE_DURATION_S + S.LOG_ROUNDING_S for _, t in man])
        assert (row.start, row.stop) == (start, stop), eid
        want = sorted(((k, gps(t)) for k, t in man), key=lambda m: m[1])
        assert [(m["kind"], m["start_gps"]) for m in row.manoeuvres] == want, eid
        assert row.times_from == "text", eid


def test_later_real_text_grace_c(later):
    check_events(S.sce_events(later, "C"), C_LATER)


def test_later_real_text_grace_d(later):
    check_events(S.sce_events(later, "D"), D_LATER)


def test_later_real_text_nothing_unread(later):
    assert later.unparsed == [] and later.warnings == []
    assert (later.first_date, later.last_date) == (dt.date(2019, 7, 24), dt.date(2020, 5, 16))


def test_later_real_text_trims_over_bullet_lines(later):
    t = later.trims
    # line 38: "At 12:45 the trim mass was moved in -x direction by 5453 steps (i.e. -13.633 mm) for a
    # change in the center of mass of -113.0 µm."; line 56: the same at 8:42, -z, 1544 steps
    assert list(zip(t.satellite, t.date, t.axis, t.amount_um, t.steps, t.mm, t.line)) == [
        ("C", "2020-02-06", "X", -113.0, 5453, -13.633, 38), ("C", "2020-05-14", "Z", -32.0, 1544, -3.86, 56)]
    assert list(t.time_gps) == [gps("2020-02-06 12:45"), gps("2020-05-14 08:42")]
    table = T.stated_trims(later, "C")
    assert list(zip(table.date, table.axis, table.amount_um)) == [("2020-02-06", "X", -113.0),
                                                                  ("2020-05-14", "Z", -32.0)]


def test_earlier_extract_events_unchanged(real_dir):
    ev = S.sce_events(S.read_sce(real_dir / EARLIER), "C")
    # the 13 GRACE-C events of the extract, by their spans (test_sce.py checks every manoeuvre)
    assert [(e, gps_iso(a), gps_iso(b)) for e, a, b in zip(ev.event_id, ev.start, ev.stop)] == [
        ("C_2018-06-04", "2018-06-04 11:31", "2018-06-04 14:48"), ("C_2018-06-06", "2018-06-06 01:05", "2018-06-06 15:40"),
        ("C_2018-06-21", "2018-06-21 01:10", "2018-06-21 04:30"), ("C_2018-07-28", "2018-07-28 22:30", "2018-07-29 10:00"),
        ("C_2018-10-30", "2018-10-30 15:57", "2018-10-31 03:30"), ("C_2018-11-08", "2018-11-08 01:20", "2018-11-08 16:21"),
        ("C_2018-12-11", "2018-12-11 00:21", "2018-12-11 13:40"), ("C_2019-01-16", "2019-01-16 14:30", "2019-01-17 09:13"),
        ("C_2019-02-26", "2019-02-26 05:35", "2019-02-26 18:40"), ("C_2019-03-26", "2019-03-26 15:46", "2019-03-27 03:40"),
        ("C_2019-04-24", "2019-04-24 12:53", "2019-04-25 01:32"), ("C_2019-05-23", "2019-05-23 23:30", "2019-05-24 14:15"),
        ("C_2019-06-22", "2019-06-22 22:30", "2019-06-23 13:15")]
    assert set(ev.times_from) == {"text"}


def gps_iso(t):
    return f"{J2000_GPS + dt.timedelta(seconds=float(t) - GPS_MINUS_UTC_S):%Y-%m-%d %H:%M}"


def test_the_whole_real_log_joined(real_dir, tmp_path):
    a = (real_dir / EARLIER).read_text().splitlines()
    b = [ln for ln in (real_dir / LATER).read_text().splitlines() if not ln.startswith("#")]
    p = tmp_path / "TN-01a_SCE.txt"
    p.write_text("\n".join(a + b) + "\n")
    s = S.read_sce(p)
    ev = S.sce_events(s, ["C", "D"])
    assert (ev.satellite == "C").sum() == 13 + len(C_LATER)
    assert (ev.satellite == "D").sum() == 11 + len(D_LATER)
    assert s.unparsed == [] and s.warnings == []


# ---------------------------------------------------------------------------------------------
# MTEA


def test_mtea_trims_of_the_real_records(real_dir, later):
    s = soe.read_soe(real_dir / "TN-01_SOE_MTEA_2018-2024.txt")
    mt = soe.mtea_trims(s, later.trims)
    assert len(mt) == 7
    ratio = mt.attrs["mte_ratio"]
    # the later log states two trims in µm beside their MTEA moves: -113.0 / -13.6325, -32.0 / -3.86
    assert ratio["n_pairs"] == 2 and ratio["source"] == "SCE pairs"
    assert ratio["um_per_mm"] == pytest.approx((113.0 + 32.0) / (13.6325 + 3.86))
    assert 8.28 <= ratio["um_per_mm"] <= 8.29 and ratio["spread"] < 0.01
    days = mt.groupby(["date", "axis"])["amount_um"].sum()
    # the SCE states 0.1 µm; the ratio's spread (0.005 µm/mm) over 14 mm is 0.07 µm: ±1 µm holds
    for (date, axis), um in [(("2018-07-18", "Y"), 103.0), (("2018-07-24", "Z"), -30.0),
                             (("2020-02-06", "X"), -113.0), (("2020-05-14", "Z"), -32.0),
                             (("2024-01-18", "X"), 119.0)]:
        assert days[(date, axis)] == pytest.approx(um, abs=1.0), (date, axis)
    # without a stated trim: the ratio of the real log's four pairs, recorded as the default
    alone = soe.mtea_trims(s).attrs["mte_ratio"]
    assert alone["n_pairs"] == 0 and alone["um_per_mm"] == soe.MTE_UM_PER_MM


def test_commanded_trims_keep_what_only_one_document_states(real_dir, later):
    early = S.read_sce(real_dir / EARLIER)
    s = soe.read_soe(real_dir / "TN-01_SOE_MTEA_2018-2024.txt")
    tab = K.commanded_trims(early, s, "C")
    # the MTEA records are the trims; the early log's own µm (2018) are their cross-check
    assert list(zip(tab.date, tab.axis, tab.source)) == [
        ("2018-07-18", "Y", "mtea"), ("2018-07-24", "Z", "mtea"), ("2020-02-06", "X", "mtea"),
        ("2020-05-14", "Z", "mtea"), ("2024-01-18", "X", "mtea")]
    assert tab.attrs["mte_ratio"]["n_pairs"] == 2  # 2018-07-18 Y and 2018-07-24 Z
    # an SOE without MTEA records (the real extract): the log's trims, none lost
    extract = soe.read_soe(real_dir / "TN-01_SOE.txt")
    tab = K.commanded_trims(early, extract, "C")
    assert list(zip(tab.date, tab.amount_um, tab.source)) == [("2018-07-18", 103.0, "sce"),
                                                               ("2018-07-24", -30.0, "sce")]


def test_checks_only_where_the_files_reach(real_dir):
    early = S.read_sce(real_dir / EARLIER)
    extract = soe.read_soe(real_dir / "TN-01_SOE.txt")  # dated records 2018-05-23 .. 06-07
    # the log's July-2018 moves lie beyond the SOE extract: not "missing from the SOE"
    assert K.check_trims_against_soe(early.trims, extract, K.sce_coverage(early)) == []
    mtea = soe.read_soe(real_dir / "TN-01_SOE_MTEA_2018-2024.txt")
    # the 2020 and 2024 MTEA moves lie beyond the log extract (it ends 2019-06-22): not missing
    # from it; the 2018 moves agree within the log's 0.1 mm
    assert K.check_trims_against_soe(early.trims, mtea, K.sce_coverage(early)) == []
    # Table 2 (its '# coverage:' line: 2018-05-22 .. 2023-10-31) against the log extract
    from cmoffset.simulate.mission import read_trims
    from testpaths import REPO_ROOT

    path = REPO_ROOT / "config" / "trims_gracefo_c.csv"
    t2 = read_trims(path)
    t2_cov = K.table_coverage(path, t2)
    assert t2_cov.contains_day("2023-10-31") and not t2_cov.contains_day("2024-01-18")
    assert K.compare_trims(T.stated_trims(early, "C"), t2, K.sce_coverage(early), t2_cov) == []
    # the MTEA trims against Table 2: the 2024 trim is after the paper's data, not "extra"
    assert K.compare_trims(K.commanded_trims(early, mtea, "C"), t2, K.soe_coverage(mtea), t2_cov, tol_um=1.0) == []


# ---------------------------------------------------------------------------------------------
# constructed wordings


def read_text(tmp_path, *lines):
    p = tmp_path / "TN-01a_SCE.txt"
    p.write_text("\n".join(lines) + "\n")
    return S.read_sce(p)


def test_over_midnight_with_an_unmarked_next_day_list(tmp_path):
    s = read_text(tmp_path,
                  "2021-03-01 GRACE-C CMCal started at 19:49 and ended at 03:27 the following day - op",
                  "           Yaw: 01:27, 03:02",
                  "           Pitch: 20:10, 21:45, 23:20",
                  "           Roll: 00:10")
    ev = S.sce_events(s, "C").iloc[0]
    assert (ev.start, ev.stop) == (gps("2021-03-01 19:49"), gps("2021-03-02 03:27"))
    assert [(m["kind"], m["start_gps"]) for m in ev.manoeuvres] == [
        ("pitch", gps("2021-03-01 20:10")), ("pitch", gps("2021-03-01 21:45")),
        ("pitch", gps("2021-03-01 23:20")), ("roll", gps("2021-03-02 00:10")),
        ("yaw", gps("2021-03-02 01:27")), ("yaw", gps("2021-03-02 03:02"))]
    assert s.warnings == []


def test_ended_on_the_next_date(tmp_path):
    s = read_text(tmp_path, "2021-04-10 GRACE-D CMCal started at 14:11 and ended on 2021-04-11 at 00:02")
    ev = S.sce_events(s, "D").iloc[0]
    assert (ev.event_id, ev.start, ev.stop, ev.times_from) == (
        "D_2021-04-10", gps("2021-04-10 14:11"), gps("2021-04-11 00:02"), "text")


def test_list_over_midnight_without_a_span(tmp_path):
    s = read_text(tmp_path, "2021-05-01 GRACE-C performed CoM calibration",
                  "           - Yaw maneuvers at 22:51, 00:25", "           - ROLL maneuver at 23:10")
    man = S.sce_events(s, "C").iloc[0].manoeuvres
    assert [(m["kind"], m["start_gps"]) for m in man] == [
        ("yaw", gps("2021-05-01 22:51")), ("roll", gps("2021-05-01 23:10")), ("yaw", gps("2021-05-02 00:25"))]


@pytest.mark.parametrize("row", [
    "04:49:00 – 04:52:00 / PITCH / lat 70",
    "04:49:00-04:52:00 / Pitch / lat 70",
    "- 04:49:00 - 04:52:00 pitch maneuver at longitude -32",
    "04:49 — 04:52  PITCH",
    "04:49:00 to 04:52:00 Pitch manoeuvre",
])
def test_manoeuvre_tables_in_any_separator_form(tmp_path, row):
    s = read_text(tmp_path, "2021-06-01 GRACE-C performed a CoM calibration from 04:00 to 12:00",
                  f"           {row}", "           05:30:00 – 05:33:00 / yaw / lat 10")
    man = S.sce_events(s, "C").iloc[0].manoeuvres
    assert [(m["kind"], m["start_gps"], m["stop_gps"]) for m in man] == [
        ("pitch", gps("2021-06-01 04:49"), gps("2021-06-01 04:52")),
        ("yaw", gps("2021-06-01 05:30"), gps("2021-06-01 05:33"))]


@pytest.mark.parametrize("mention", ["CMCAL", "cmcal", "CoM-Calibration", "COM calibrations",
                                     "centre of mass calibration", "C.o.M. cal", "calibration of the CoM"])
def test_a_mention_in_any_spelling_is_a_campaign(tmp_path, mention):
    s = read_text(tmp_path, f"2021-07-01 GRACE-C {mention} today, times not yet known")
    ev = S.sce_events(s, "C")
    assert list(zip(ev.event_id, ev.start, ev.stop, ev.times_from)) == [
        ("C_2021-07-01", gps("2021-07-01 00:00"), gps("2021-07-02 00:00"), "day")]
    assert [n for n, _, _ in s.unparsed] == [1]


def test_a_mention_without_times_spans_the_next_day_where_the_text_says_so(tmp_path):
    s = read_text(tmp_path, "2021-07-05 GRACE-C CoM calibration, continuing through 2021-07-06")
    ev = S.sce_events(s, "C").iloc[0]
    assert (ev.start, ev.stop, ev.times_from) == (gps("2021-07-05 00:00"), gps("2021-07-07 00:00"), "day")
    s = read_text(tmp_path, "2021-07-05 GRACE-C CoM calibration, extending into the next day")
    assert S.sce_events(s, "C").iloc[0].stop == gps("2021-07-07 00:00")


def test_times_that_contradict_the_span_are_reported_and_the_event_kept(tmp_path):
    s = read_text(tmp_path, "2021-08-01 GRACE-C CMCal started at 02:00 and ended at 06:00",
                  "           Pitch: 03:00, 15:30")
    ev = S.sce_events(s, "C").iloc[0]
    assert [n for n, _, _ in s.warnings] == [2]
    assert "pitch at 15:30 lies outside the stated span" in s.warnings[0][2]
    # kept, on the day nearest the span: the event reaches it, and the windows come from the data
    assert [m["start_gps"] for m in ev.manoeuvres] == [gps("2021-08-01 03:00"), gps("2021-08-01 15:30")]
    assert ev.stop == gps("2021-08-01 15:30") + S.MANOEUVRE_DURATION_S + S.LOG_ROUNDING_S


def test_a_timeless_continuation_joins_the_event_that_covers_its_day(tmp_path):
    s = read_text(tmp_path, "2021-09-01 GRACE-C CMCal start: 20210901 20:00, CMCal end: 20210902 08:00",
                  "2021-09-02 GRACE-C CoM calibration continued, see yesterday's entry")
    ev = S.sce_events(s, "C")
    assert list(zip(ev.event_id, ev.start, ev.stop, ev.n_brackets)) == [
        ("C_2021-09-01", gps("2021-09-01 20:00"), gps("2021-09-02 08:00"), 2)]
    assert np.isnan(s.campaigns.start_gps[1]) and s.unparsed == []


@pytest.mark.parametrize("who, sats", [("GF1", ["C"]), ("GF-2", ["D"]), ("GRACE-FO 1", ["C"]), ("Grace D", ["D"]),
                                       ("GRACE-C and D", ["C", "D"]), ("GF1/GF2", ["C", "D"])])
def test_satellites_in_the_logs_other_names(tmp_path, who, sats):
    # the real log also numbers the satellites: "the mass trim on GF1" (2020-02-06, GRACE-C)
    s = read_text(tmp_path, f"2021-10-01 {who} CMCal started at 01:00 and ended at 12:00")
    assert sorted(s.campaigns.satellite) == sats and s.warnings == []
