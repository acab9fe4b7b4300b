"""The simulated operators' log: written in every real wording (and the simulator's variants), read back.

The writer (cmoffset.simulate.sce_log) rotates through the wordings of the real log; the reader
(cmoffset.io.sce) must give back every campaign as one event, every manoeuvre and every trim.
"""

from __future__ import annotations

import datetime as dt

import pytest

from cmoffset.io import sce as S
from cmoffset.io import sce_trims as T
from cmoffset.simulate import sce_log as W
from cmoffset.timeutil import utc_to_gps


def t(text):
    return utc_to_gps(dt.datetime.fromisoformat(text))


def campaign(sat, a, b, mans, test=False):
    return {"satellite": sat, "start_gps": t(a), "stop_gps": t(b), "test": test,
            "manoeuvres": [{"kind": k, "start_gps": t(m0), "stop_gps": t(m1) if m1 else None}
                           for k, m0, m1 in mans]}


# seconds off the minute on purpose: the writer rounds to the minute (UTC)
SIM_CAMPAIGNS = [
    campaign("C", "2021-03-01 01:05:10", "2021-03-01 15:40:20",
             [("pitch", "2021-03-01 01:20:20", None), ("pitch", "2021-03-01 11:02:40", None),
              ("roll", "2021-03-01 07:52:00", None), ("yaw", "2021-03-01 13:57:50", None)], test=True),
    campaign("D", "2021-03-01 01:07:00", "2021-03-01 15:41:00", [("roll", "2021-03-01 07:53:10", None)]),
    campaign("C", "2021-04-01 02:00:00", "2021-04-01 14:00:00",
             [("yaw", "2021-04-01 02:10:00", None), ("pitch", "2021-04-01 13:50:15", None)]),
    campaign("D", "2021-04-01 20:26:00", "2021-04-02 13:00:00",   # over midnight
             [("pitch", "2021-04-01 20:54:00", None), ("pitch", "2021-04-02 02:02:00", None),
              ("yaw", "2021-04-02 12:39:00", None)]),
    campaign("C", "2021-05-01 00:21:00", "2021-05-01 13:40:00",
             [("yaw", "2021-05-01 00:21:05", "2021-05-01 00:24:05"),
              ("roll", "2021-05-01 02:21:00", "2021-05-01 02:24:00"), ("pitch", "2021-05-01 05:30:00", None)]),
    campaign("C", "2021-06-01 22:30:00", "2021-06-02 10:00:00",   # over midnight
             [("yaw", "2021-06-01 22:51:00", None), ("yaw", "2021-06-02 00:25:00", None),
              ("pitch", "2021-06-02 09:53:00", None)]),
    campaign("D", "2021-07-01 05:35:00", "2021-07-01 18:40:00", [("roll", "2021-07-01 10:45:00", None)]),
    campaign("C", "2021-08-01 15:57:00", "2021-08-02 03:30:00",   # over midnight
             [("pitch", "2021-08-01 16:10:00", "2021-08-01 16:13:00"),
              ("roll", "2021-08-02 01:00:00", "2021-08-02 01:03:00")]),
    campaign("C", "2021-09-01 23:30:00", "2021-09-02 14:15:00",   # over midnight
             [("pitch", "2021-09-01 23:48:00", None), ("yaw", "2021-09-02 13:59:00", None)]),
    campaign("D", "2021-10-01 04:00:00", "2021-10-01 09:00:00", []),  # the log states only its span
]
SIM_TRIMS = [
    {"satellite": "C", "time_gps": t("2021-03-20 11:55:10"), "axis": "Y", "amount_um": 51.5,
     "mm": 6.2175, "steps": 2487},
    {"satellite": "C", "time_gps": t("2021-03-20 12:06:00"), "axis": "Y", "amount_um": 51.5,
     "mm": 6.22, "steps": 2488},
    {"satellite": "D", "time_gps": t("2021-05-20 09:31:00"), "axis": "Z", "amount_um": -15.0,
     "mm": -1.8125, "steps": 725},
    {"satellite": "C", "time_gps": t("2021-06-20 12:45:00"), "axis": "X", "amount_um": -113.0,
     "mm": -13.6325, "steps": 5453},
]
MINUTE_ROUNDING_S = 30.0  # the writer rounds UTC to the minute; UTC -> GPS is exact
N_SEEDS = 10              # len(_SAME_DAY_WORDINGS): every same-day wording on every campaign


@pytest.mark.parametrize("seed", range(N_SEEDS))
def test_every_wording_reads_back(tmp_path, seed):
    p = W.write_sce(tmp_path / "TN-01a_SCE.txt", SIM_CAMPAIGNS, SIM_TRIMS, wording_seed=seed)
    s = S.read_sce(p)
    # the simulator's "timeless" mention is the only passage that cannot be read: reported, and searched
    assert all("no time could be read" in r and "maneuver times to follow" in t for _, t, r in s.unparsed)
    assert s.warnings == []
    ev = S.sce_events(s, ["C", "D"])
    assert len(ev) == len(SIM_CAMPAIGNS)
    by_start = ev.sort_values("start").reset_index(drop=True)
    for c, (_, e) in zip(sorted(SIM_CAMPAIGNS, key=lambda c: c["start_gps"]), by_start.iterrows()):
        assert e.satellite == c["satellite"]
        assert bool(e.test) == bool(c["test"]), (seed, e.event_id)
        if e.times_from == "day":  # a timeless mention: its whole UTC day, no manoeuvre
            day0 = utc_to_gps(W.gps_to_utc(c["start_gps"]).date())
            assert (e.start, e.stop, e.manoeuvres) == (day0, day0 + 86400.0, [])
            continue
        man = sorted(c["manoeuvres"], key=lambda m: m["start_gps"])
        assert [m["kind"] for m in e.manoeuvres] == [m["kind"] for m in man]
        for b, m in zip(e.manoeuvres, man):
            assert abs(b["start_gps"] - m["start_gps"]) <= MINUTE_ROUNDING_S
        # the event starts at the stated span, or where the wording states none at the first
        # manoeuvre's logged minute less its rounding (S.LOG_ROUNDING_S): within the minute of either
        first = min([c["start_gps"]] + [m["start_gps"] for m in man])
        starts = [c["start_gps"]] + ([man[0]["start_gps"] - S.LOG_ROUNDING_S] if man else [])
        assert min(abs(e.start - x) for x in starts) <= MINUTE_ROUNDING_S, (seed, e.event_id)
        assert e.start >= first - MINUTE_ROUNDING_S - S.LOG_ROUNDING_S
        # every simulated manoeuvre (3 min from its start) lies inside the event
        for m in man:
            stop = m["stop_gps"] or m["start_gps"] + S.MANOEUVRE_DURATION_S
            assert e.start <= m["start_gps"] and stop <= e.stop, (seed, e.event_id)
        assert e.times_from == "text"
    assert list(zip(s.trims.satellite, s.trims.axis, s.trims.amount_um, s.trims.steps)) == [
        ("C", "Y", 51.5, 2487), ("C", "Y", 51.5, 2488), ("D", "Z", -15.0, 725), ("C", "X", -113.0, 5453)]
    for (_, back), sent in zip(s.trims.iterrows(), SIM_TRIMS):
        assert abs(back.mm - sent["mm"]) <= 0.05 + 1e-9  # written to 0.1 mm (2018 form) or 0.001 mm
        assert abs(back.time_gps - sent["time_gps"]) <= MINUTE_ROUNDING_S
    assert T.stated_trims(s, "C").amount_um.tolist() == [103.0, -113.0]


def test_the_rotation_writes_every_real_wording(tmp_path):
    text = "\n".join(W.write_sce(tmp_path / f"{k}.txt", SIM_CAMPAIGNS, SIM_TRIMS, wording_seed=k).read_text()
                     for k in range(N_SEEDS))
    for wording in ["NOM-AH from 01:05 - 15:40", "Pitch maneuvers at 01:20, 11:03",
                    "CoM calibration on both spacecraft", "GRACE-C: CMCal start: 20210401 02:00",
                    "performed a CoM calibration from 00:21 to 13:40", "- 00:21 - 00:24 Yaw maneuver",
                    "Until 2021-06-02 GRACE-C", "continued CoM calibration until 03:30",
                    "and will end at", "from Ops Status Report", "CMCal started at", "and ended at",
                    "the following day", "which started at", "the previous day ended at",
                    "and ended on 2021-", "(next day)", "were executed on 01-Mar at:",
                    "were executed on 02-Sep:", "Ongoing Center-of-Mass Calibrations (CMCal)",
                    "LRI was powered on", "CMCal Center-of-Mass calibrations maneuver",
                    "00:21:05 – 00:24:05 / YAW / NOM-AH", "PITCH: ", "pitch: ", "Yaw: ",
                    "At 11:55 trim mass moved in +Y direction 2487 steps (6.2 mm)",
                    "for a change in CoM of +51.5 microns (12:06)",
                    "the trim mass was moved in -x direction by 5453 steps (i.e. -13.633 mm) for a change in "
                    "the center of mass of -113.0 µm.",
                    "  by 2487 steps (i.e. 6.218 mm)",
                    "CoM-calibration performed; maneuver times to follow",
                    "calibration maneuver from", "drift stop", "KBR calibration", "IPU reset",
                    "Thruster plateau test"]:
        assert wording in text, wording


def test_writer_is_deterministic_and_seed_rotates_wordings(tmp_path):
    a = W.write_sce(tmp_path / "a.txt", SIM_CAMPAIGNS, SIM_TRIMS, wording_seed=0).read_text()
    b = W.write_sce(tmp_path / "b.txt", SIM_CAMPAIGNS, SIM_TRIMS, wording_seed=0).read_text()
    c = W.write_sce(tmp_path / "c.txt", SIM_CAMPAIGNS, SIM_TRIMS, wording_seed=1).read_text()
    assert a == b and a != c
    ea = S.sce_events(S.read_sce(tmp_path / "a.txt"), ["C", "D"])
    ec = S.sce_events(S.read_sce(tmp_path / "c.txt"), ["C", "D"])
    assert list(ea.event_id) == list(ec.event_id)


def test_timeless_mentions_are_searched_over_their_day(tmp_path):
    n_day = 0
    for k in range(N_SEEDS):
        ev = S.sce_events(S.read_sce(W.write_sce(tmp_path / f"{k}.txt", SIM_CAMPAIGNS, SIM_TRIMS, wording_seed=k)),
                          ["C", "D"])
        assert len(ev) == len(SIM_CAMPAIGNS)
        n_day += int((ev.times_from == "day").sum())
    assert n_day >= 1


def test_writer_refuses_a_campaign_without_a_span(tmp_path):
    bad = [dict(SIM_CAMPAIGNS[0], stop_gps=float("nan"))]
    with pytest.raises(ValueError, match="finite start_gps and stop_gps"):
        W.write_sce(tmp_path / "x.txt", bad, [])


def test_writer_derives_steps_and_mm_when_absent(tmp_path):
    moves = [{"satellite": "C", "time_gps": t("2020-02-06 13:00:00"), "axis": "X", "amount_um": -113.0}]
    s = S.read_sce(W.write_sce(tmp_path / "x.txt", [], moves))
    assert list(zip(s.trims.axis, s.trims.amount_um, s.trims.steps, s.trims.mm)) == [
        ("X", -113.0, T.trim_steps_mm(-113.0)[0], round(T.trim_steps_mm(-113.0)[1], 1))]
