"""The results in the mission's own formats: SOE VCM records (vcm_records.txt) and the trim-mass
move that nulls d (trim_advice.csv), with the µm-per-mm ratio measured from the real log."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from cmoffset.io.soe import read_soe
from cmoffset.mission import trim_advice as ta
from cmoffset.mission import vcm
from cmoffset.timeutil import iso_to_gps, utc_to_gps

#: half a unit of the last printed digit of the metres (9 decimals), as µm
HALF_DIGIT_UM = 0.5e-9 * 1e6


def _cm_rows():
    """cm_offsets rows with many digits, both satellites, a row without a solution."""
    rng = np.random.default_rng(7)
    rows = []
    for k, (eid, sat, epoch) in enumerate([("C_2018-06-06", "C", "2018-06-06T12:46:18"),
                                           ("D_2018-06-08", "D", "2018-06-08T03:10:41"),
                                           ("C_2019-01-10", "C", "2019-01-10T20:00:07")]):
        for method in ("acc", "acc_cal", "sca1b", "jpl"):
            d = rng.normal(0, 80, 3)
            s = rng.uniform(0.3, 3, 3)
            status = "ok"
            if eid == "C_2019-01-10" and method == "acc":
                d, s, status = [np.nan] * 3, [np.nan] * 3, "no_data"
            rows.append({"event_id": eid, "satellite": sat, "method": method, "epoch": epoch, "frame": "SRF",
                         **{f"{a}_um": v for a, v in zip("xyz", d)},
                         **{f"sigma_{a}_um": v for a, v in zip("xyz", s)},
                         "n_windows": 7, "status": status})
    return pd.DataFrame(rows)


def test_vcm_records_read_back_by_the_soe_reader_and_by_split_equal_cm_offsets(tmp_path):
    cm = _cm_rows()
    path = tmp_path / "vcm_records.txt"
    n = vcm.write_vcm_records(path, cm)
    want = cm[cm["method"].isin(["acc", "acc_cal"]) & cm["x_um"].notna()]
    assert n == len(want) == 5                       # the no_data row has no value to record
    soe = read_soe(path)
    assert not soe.unparsed and soe.n_deleted == 0 and len(soe.records) == n
    lines = path.read_text().splitlines()
    got = {}
    for rec, line in zip(soe.records.itertuples(), lines):
        f = line.split()
        assert f[2] == "VCM" and f[3] == "3" and f[1] == rec.spacecraft
        assert float(f[0]) == rec.time and tuple(float(v) for v in f[4:7]) == rec.values
        method, eid = re.search(r"CoM offset (\w+) event (\S+)", rec.comment).groups()
        got[(eid, method)] = rec
    assert set(got) == set(zip(want["event_id"], want["method"]))
    for _, r in want.iterrows():
        rec = got[(r["event_id"], r["method"])]
        assert rec.spacecraft == {"C": "GRACEC", "D": "GRACED"}[r["satellite"]]
        assert rec.time == iso_to_gps(r["epoch"])      # the epoch's whole second, exactly
        for a, v in zip("xyz", rec.values):           # metres, to the printed digits
            assert abs(v * 1e6 - r[f"{a}_um"]) <= HALF_DIGIT_UM * (1 + 1e-9), (a, v, r[f"{a}_um"])
        sig = [float(x) * 1e6 for x in re.search(r"sigma (\S+) (\S+) (\S+) m", rec.comment).groups()]
        assert np.allclose(sig, [r[f"sigma_{a}_um"] for a in "xyz"], rtol=0, atol=HALF_DIGIT_UM * (1 + 1e-9))
        assert f"status {r['status']}" in rec.comment
    # sorted by time, acc before acc_cal within an event
    assert list(soe.records["time"]) == sorted(soe.records["time"])
    first = [re.search(r"CoM offset (\w+)", c).group(1) for c in soe.records["comment"][:2]]
    assert first == ["acc", "acc_cal"]


# ---------------------------------------------------------------------- the ratio, from the real log

def _real_sce_moves(real_dir):
    """Every trim-mass move the real SCE fragments state, parsed here on their own: UTC day, axis,
    steps, the log's mm and µm."""
    pat = re.compile(r"in ([+-])([xyz]) direction (?:by )?(\d+) steps \((?:i\.e\. )?([+-]?[\d.]+) mm\)"
                     r".*?(?:CoM|center of mass) of ([+-]?[\d.]+) (?:microns|µm)", re.IGNORECASE)
    rows = []
    for f in sorted(real_dir.glob("TN-01a_SCE_*.txt")):
        day = None
        for line in f.read_text().splitlines():
            m = re.match(r"(\d{4}-\d{2}-\d{2}) ", line)
            day = m.group(1) if m else day
            for sign, axis, steps, mm, um in pat.findall(line):
                s = -1.0 if sign == "-" else 1.0
                rows.append({"date": day, "axis": axis.lower(), "steps": int(steps),
                             "mm": s * abs(float(mm)), "amount_um": float(um)})
    return pd.DataFrame(rows)


def _day_trims(moves, with_mm):
    cols = ["amount_um", "mm", "steps"] if with_mm else ["amount_um"]
    tab = moves.groupby(["date", "axis"], as_index=False)[cols].sum()
    tab["gps"] = [utc_to_gps(d) for d in tab["date"]]
    return tab


def test_the_real_logs_trims_and_mtea_moves_give_the_documented_ratio(real_dir):
    moves = _real_sce_moves(real_dir)
    assert len(moves) == 6                     # 2018-07-18 (2), 07-24 (2), 2020-02-06, 05-14
    mtea = ta.daily_mtea_moves(read_soe(real_dir / "TN-01_SOE_MTEA_2018-2024.txt").records, "C")
    # the trims table without mm (as trims_sce.csv): the SOE's MTEA moves by UTC day and axis
    r = ta.trim_ratio(_day_trims(moves, with_mm=False), mtea)
    assert r["n_pairs"] == 4 and "MTEA" in r["from"]
    ratios = [a / m for _, _, a, m in r["pairs"]]
    assert 8.28 <= min(ratios) and max(ratios) <= 8.291, ratios
    # the documented constant is exactly these four days
    assert r["um_per_mm"] == pytest.approx(ta.UM_PER_MM_GRACEFO_C, rel=1e-12)
    assert r["sigma_um_per_mm"] == pytest.approx(ta.UM_PER_MM_GRACEFO_C_SPREAD, rel=1e-12)
    # a step is 0.0025 mm: every move's steps give the SOE's mm to its printed digits (0.5e-4 mm)
    soe_mm = mtea.set_index(["date", "axis"])["mm"]
    day_steps = moves.groupby(["date", "axis"])["steps"].sum()
    for key, steps in day_steps.items():
        assert abs(abs(soe_mm[key]) - steps * ta.MM_PER_MTE_STEP) <= 0.5e-4 * 2, (key, steps, soe_mm[key])


def test_a_trims_table_with_its_own_mm_is_used_first(real_dir):
    moves = _real_sce_moves(real_dir)
    mtea = ta.daily_mtea_moves(read_soe(real_dir / "TN-01_SOE_MTEA_2018-2024.txt").records, "C")
    r = ta.trim_ratio(_day_trims(moves, with_mm=True), mtea)
    assert r["n_pairs"] == 4 and r["from"].startswith("the trims table's rows")
    # the log writes mm to 0.1 mm in 2018 (6.2, 1.8) and to 0.01 mm in 2020: 8.29 .. 8.34
    ratios = np.array([a / m for _, _, a, m in r["pairs"]])
    assert np.all((ratios > 8.28) & (ratios < 8.34)), ratios
    # its steps and mm give the step: 13.633 mm / 5453 steps, 6.2 mm / 2487 ... within the
    # 0.05 mm rounding of 2018's mm over their ~700 steps
    assert r["mm_per_step"] == pytest.approx(ta.MM_PER_MTE_STEP, abs=0.05 / 700)


def test_without_any_move_in_mm_the_ratio_is_the_documented_constant():
    tab = pd.DataFrame({"date": ["2020-02-06"], "axis": ["x"], "amount_um": [-113.0]})
    r = ta.trim_ratio(tab, None)
    assert r["n_pairs"] == 0 and r["from"].startswith("constant")
    assert (r["um_per_mm"], r["sigma_um_per_mm"]) == (ta.UM_PER_MM_GRACEFO_C, ta.UM_PER_MM_GRACEFO_C_SPREAD)
    assert r["mm_per_step"] == ta.MM_PER_MTE_STEP


# ---------------------------------------------------------------------- the move that nulls d

def test_nulling_move_leaves_less_than_half_a_step_and_propagates_sigma():
    ratio = {"um_per_mm": 8.3, "sigma_um_per_mm": 0.0, "mm_per_step": 0.0025}
    mv = ta.nulling_move(41.5, 1.2, ratio)
    assert mv["move_mm"] == pytest.approx(-5.0, rel=1e-12)
    assert mv["move_steps"] == -2000
    assert mv["sigma_mm"] == pytest.approx(1.2 / 8.3, rel=1e-12)
    assert mv["sigma_steps"] == pytest.approx(1.2 / 8.3 / 0.0025, rel=1e-12)
    # a whole number of steps: what is left is the rounding, at most half a step's CoM change
    mv = ta.nulling_move(41.51, 1.2, ratio)
    assert abs(mv["residual_um"]) <= 0.5 * 8.3 * 0.0025 + 1e-12
    assert mv["residual_um"] == pytest.approx(41.51 + mv["commanded_um"], abs=1e-12)
    # the ratio's spread adds d sigma_kappa / kappa^2 in quadrature
    mv = ta.nulling_move(100.0, 0.0, dict(ratio, sigma_um_per_mm=0.083))
    assert mv["sigma_mm"] == pytest.approx(100.0 * 0.083 / 8.3 ** 2, rel=1e-12)


def _mission_cm(truth_fn, epochs, sigma_um, rng, last_unsolved=False):
    rows = []
    for k, ep in enumerate(epochs):
        d = truth_fn(iso_to_gps(ep)) + rng.normal(0, sigma_um, 3)
        for method in ("acc", "acc_cal"):
            unsolved = last_unsolved and k == len(epochs) - 1
            rows.append({"event_id": f"C_{ep[:10]}", "satellite": "C", "method": method, "epoch": ep,
                         "frame": "SRF", **{f"{a}_um": (np.nan if unsolved else v) for a, v in zip("xyz", d)},
                         **{f"sigma_{a}_um": sigma_um for a in "xyz"}, "n_windows": 7,
                         "status": "no_data" if unsolved else "ok"})
    return pd.DataFrame(rows)


def test_trim_advice_nulls_a_simulated_mission_with_a_trim_after_its_last_event():
    """The simulator's truth d(t) (d0, drift, trims), events with 1.5 µm of noise, a trim after the
    last solved event: the advised move leaves of the truth after that trim only the last event's
    own error and the rounding to whole steps (half a step: 0.01 µm). That the error is within
    its σ on the estimates of a simulated mission: tests/workflow/test_smoke.py."""
    from cmoffset.simulate.mission import com_offset_um

    trims = pd.DataFrame({"date": ["2018-07-18", "2020-02-06", "2023-11-20"], "axis": ["y", "x", "z"],
                          "amount_um": [103.0, -113.0, -32.0], "frame": "SRF"})
    trims["gps"] = [utc_to_gps(d) for d in trims["date"]]
    truth_trims = trims.assign(axis=trims["axis"].str.upper(), t_gps=trims["gps"])
    t_first = iso_to_gps("2018-06-06T12:00:00")

    def truth(t):
        return com_offset_um(t, t_first, truth_trims, d0_um=[97.0, -99.0, 45.0], drift_um_per_yr=[8.0, -2.0, 9.0])

    epochs = ["2018-06-06T12:00:00", "2019-03-01T06:00:00", "2021-05-05T10:00:00", "2023-10-01T08:00:00",
              "2023-12-01T08:00:00"]
    cm = _mission_cm(truth, epochs, 1.5, np.random.default_rng(3), last_unsolved=True)
    kappa = 8.29
    mtea = pd.DataFrame({"time": [t + 13 * 3600 for t in trims["gps"]], "spacecraft": "GRACEC", "event": "MTEA",
                         "values": [(0, 103 / kappa, 0), (-113 / kappa, 0, 0), (0, 0, -32 / kappa)],
                         "comment": "", "line": [1, 2, 3]})
    adv = ta.trim_advice_table(cm, {"C": trims}, None, mtea)
    rows = adv[adv["kind"] == "advice"].set_index("axis")
    assert list(rows.index) == ["X", "Y", "Z"] and set(rows["events"]) == {"C_2023-10-01"}
    assert set(rows["method"]) == {"acc_cal"}
    assert "2023-11-20" in rows.loc["Z", "note"] and "C_2023-12-01 has no acc_cal solution" in rows.loc["Z", "note"]
    assert rows["um_per_mm"].iloc[0] == pytest.approx(kappa, rel=1e-9) and rows["n_ratio_pairs"].iloc[0] == 3
    # the truth at the last solved event, the later trim applied, then the advised move
    t_last = iso_to_gps("2023-10-01T08:00:00")
    after = truth(t_last) + np.array([0.0, 0.0, -32.0])
    last = cm[(cm["event_id"] == "C_2023-10-01") & (cm["method"] == "acc_cal")].iloc[0]
    half_step_um = 0.5 * kappa * ta.MM_PER_MTE_STEP
    for i, a in enumerate("XYZ"):
        r = rows.loc[a]
        error = last[f"{a.lower()}_um"] - truth(t_last)[i]
        assert r["commanded_um"] == pytest.approx(kappa * r["move_steps"] * ta.MM_PER_MTE_STEP, rel=1e-12)
        assert abs(after[i] + r["commanded_um"] + error) <= half_step_um * (1 + 1e-9), a
        assert r["sigma_mm"] * kappa >= 1.5                # d's σ at least, the ratio's spread added


def test_trim_advice_lists_every_past_trim_with_its_move():
    trims = pd.DataFrame({"date": ["2020-02-06"], "axis": ["x"], "amount_um": [-113.0], "frame": "SRF"})
    trims["gps"] = [utc_to_gps("2020-02-06")]
    cm = _mission_cm(lambda t: np.array([10.0, 0.0, 0.0]), ["2020-01-01T00:00:00", "2020-03-01T00:00:00"], 1.0,
                     np.random.default_rng(0))
    tt = pd.DataFrame({"satellite": ["C"], "date": ["2020-02-06"], "axis": ["X"], "commanded_um": [-113.0],
                       "estimated_um": [-110.0], "sigma_um": [1.4], "event_before": ["C_2020-01-01"],
                       "event_after": ["C_2020-03-01"], "note": [""]})
    mtea = pd.DataFrame({"time": [utc_to_gps("2020-02-06") + 45000], "spacecraft": ["GRACEC"], "event": ["MTEA"],
                         "values": [(-13.6325, 0.0, 0.0)], "comment": [""], "line": [1]})
    adv = ta.trim_advice_table(cm, {"C": trims}, tt, mtea)
    past = adv[adv["kind"] == "past trim"].iloc[0]
    assert (past["commanded_um"], past["estimated_um"], past["sigma_um"]) == (-113.0, -110.0, 1.4)
    assert past["move_mm"] == -13.6325 and past["move_steps"] == -5453 and "MTEA" in past["note"]
    assert past["events"] == "C_2020-01-01 -> C_2020-03-01"
    # without the SOE the move is the commanded µm over the ratio, and says so
    past = ta.trim_advice_table(cm, {"C": trims}, tt, None).query("kind == 'past trim'").iloc[0]
    assert past["move_mm"] == pytest.approx(-113.0 / ta.UM_PER_MM_GRACEFO_C, rel=1e-12)
    assert "commanded um / um_per_mm" in past["note"]
