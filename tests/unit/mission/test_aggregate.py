"""Aggregate tables: RMS comparisons and trim jumps on constructed offsets with known answers."""

import numpy as np
import pandas as pd
import pytest

from cmoffset.mission import aggregate as agg
from testpaths import DEFAULT_CONFIG
from cmoffset.config import load_config
from cmoffset.timeutil import gps_to_iso, utc_to_gps


def _cm(rows):
    out = []
    for eid, day, method, d, s in rows:
        out.append({"event_id": eid, "satellite": "C", "method": method,
                    "epoch": gps_to_iso(utc_to_gps(day + "T12:00:00")), "frame": "SRF",
                    "x_um": d[0], "y_um": d[1], "z_um": d[2],
                    "sigma_x_um": s, "sigma_y_um": s, "sigma_z_um": s, "n_windows": 7, "status": "ok"})
    return pd.DataFrame(out, columns=agg.CM_COLUMNS)


def test_rms_difference_and_date_cut():
    cm = _cm([("C_1", "2019-01-10", "acc", [3, 0, 1], 1), ("C_1", "2019-01-10", "jpl", [0, 0, 0], 0),
              ("C_2", "2020-01-10", "acc", [-4, 2, 1], 1), ("C_2", "2020-01-10", "jpl", [0, 0, 0], 0),
              ("C_3", "2022-01-10", "acc", [10, 10, 10], 1), ("C_3", "2022-01-10", "jpl", [0, 0, 0], 0)])
    before = agg.rms_difference(cm, "acc", "jpl", utc_to_gps("2021-10-01"))
    # x: sqrt((9 + 16) / 2), y: sqrt(4 / 2), z: 1
    assert [r["rms_um"] for r in before] == pytest.approx([np.sqrt(12.5), np.sqrt(2.0), 1.0], rel=1e-12)
    assert all(r["n_events"] == 2 for r in before)
    everything = agg.rms_difference(cm, "acc", "jpl")
    assert everything[0]["rms_um"] == pytest.approx(np.sqrt((9 + 16 + 100) / 3), rel=1e-12)


def test_comparison_table_carries_paper_numbers():
    cfg = load_config(DEFAULT_CONFIG)
    cm = _cm([("C_1", "2019-01-10", "acc", [1, 1, 1], 1), ("C_1", "2019-01-10", "sca1b", [0, 0, 0], 1),
              ("C_1", "2019-01-10", "jpl", [0, 0, 0], 0)])
    tab = agg.comparison_table(cm, cfg)
    sca = tab[tab["pair"] == "acc-sca1b"]
    assert list(sca["paper_rms_um"]) == [9.6, 9.3, 7.9]
    jpl = tab[(tab["pair"] == "acc-jpl") & tab["subset"].str.startswith("before")]
    assert list(jpl["paper_rms_um"]) == [7.4, 3.8, 4.7]
    assert list(sca["rms_um"]) == [1.0, 1.0, 1.0]


def test_trims_between_the_same_events_are_compared_together(tmp_path):
    trims_csv = tmp_path / "trims.csv"
    trims_csv.write_text("# test\ndate,axis,amount_um,frame\n2018-07-18,Y,103.0,SRF\n2018-07-24,Z,-30.0,SRF\n"
                         "2018-07-26,Y,-3.0,SRF\n2020-02-06,X,-113.0,SRF\n")
    trims = agg.read_trims(trims_csv)
    cm = _cm([("C_a", "2018-07-01", "acc", [97, -103, 45], 2), ("C_b", "2018-08-01", "acc", [97, -2, 16], 2),
              ("C_c", "2020-01-01", "acc", [100, 0, 15], 2), ("C_d", "2020-03-01", "acc", [-12, 1, 14], 2)])
    tab = agg.trims_table(cm, trims).set_index("date")
    y = tab.loc["2018-07-18"]
    assert y["commanded_interval_um"] == pytest.approx(100.0)     # +103 and -3 on Y between C_a and C_b
    assert y["estimated_um"] == pytest.approx(101.0)
    assert y["sigma_um"] == pytest.approx(np.hypot(2, 2))
    assert "2018-07-24" in y["note"]
    x = tab.loc["2020-02-06"]
    assert (x["event_before"], x["event_after"]) == ("C_c", "C_d")
    assert x["difference_um"] == pytest.approx(-112.0 + 113.0)


def test_missing_estimate_gives_missing_rows():
    ev = {"event_id": "C_9", "satellite": "C", "start_gps": 6.0e8, "stop_gps": 6.0e8 + 3600}
    rows = agg.cm_offset_rows(ev, None, (6.0e8 + 4000, np.array([1e-4, -2e-5, 3e-6])))
    by = {r["method"]: r for r in rows}
    assert by["acc"]["status"] == "missing" and np.isnan(by["acc"]["x_um"])
    assert by["jpl"]["x_um"] == pytest.approx(100.0) and by["jpl"]["z_um"] == pytest.approx(3.0)


def test_unpaired_jpl_row_carries_the_reason(tmp_path):
    from cmoffset.io import jpl as jpl_mod

    t0 = utc_to_gps("2020-02-01T00:00:00")
    table = jpl_mod.read_jpl_table(jpl_mod.write_jpl_table(tmp_path / "jpl.csv", [
        {"satellite": "C", "date": "2020-02-02", "x_um": 100.0, "y_um": 0.0, "z_um": 0.0, "frame": "SRF"},
        {"satellite": "C", "date": "2020-02-10", "x_um": 200.0, "y_um": 0.0, "z_um": 0.0, "frame": "SRF"}]))
    index = pd.DataFrame([{"event_id": "C_a", "satellite": "C", "start_gps": t0, "stop_gps": t0 + 3600.0 * 8},
                          {"event_id": "C_b", "satellite": "C", "start_gps": t0 + 86400.0 * 4,
                           "stop_gps": t0 + 86400.0 * 4 + 3600.0 * 8}])
    trims = pd.DataFrame({"date": ["2020-02-06"], "axis": ["x"], "amount_um": [-113.0], "frame": ["SRF"],
                          "gps": [utc_to_gps("2020-02-06")]})
    cm = agg.cm_offsets_table(index, tmp_path, table, trims=trims, jpl_max_age_d=7.0)
    jpl = cm[cm["method"] == "jpl"].set_index("event_id")
    # C_a: the value valid from the next day (16 h after its stop), no trim in between
    assert jpl.loc["C_a", "status"] == "ok" and jpl.loc["C_a", "x_um"] == pytest.approx(100.0)
    # C_b: the next value is valid 4.7 d after the stop but the 2020-02-06 trim lies between
    assert jpl.loc["C_b", "status"].startswith("unpaired: a CoM trim (2020-02-06)")
    assert np.isnan(jpl.loc["C_b", "x_um"])
    # unpaired rows never enter the comparisons
    assert list(agg.wide(cm, "jpl").index) == ["C_a"]


def test_without_a_jpl_table_the_jpl_rows_say_unavailable_and_why(tmp_path):
    t0 = utc_to_gps("2020-02-01T00:00:00")
    index = pd.DataFrame([{"event_id": "C_a", "satellite": "C", "start_gps": t0, "stop_gps": t0 + 3600.0 * 8}])
    cm = agg.cm_offsets_table(index, tmp_path, None)
    row = cm[cm["method"] == "jpl"].iloc[0]
    assert row["status"].startswith("unavailable: no jpl_file given") and "all-zero default" in row["status"]
    assert np.isnan(row[["x_um", "y_um", "z_um"]].astype(float)).all()
    comp = agg.comparison_table(cm, {})
    assert (comp[comp["pair"] == "acc-jpl"]["n_events"] == 0).all()


def test_information_given_up_names_each_window_and_its_share():
    est = {"acc": {"information": {
        "lost_share_srf": [0.0, 0.09, 0.04], "crb_all_windows_srf_um": [1.6, 0.35, 1.5], "crb_used_srf_um": [1.6, 0.38, 1.52],
        "per_window": [{"kind": "roll", "start": utc_to_gps("2019-01-05T22:40:00"), "used": False, "reason": "a data gap"},
                       {"kind": "yaw", "start": utc_to_gps("2019-01-05T23:00:00"), "used": True,
                        "variance_factor_af": [1.0, 2.5, 1.0]},
                       {"kind": "pitch", "start": utc_to_gps("2019-01-05T23:30:00"), "used": True}]}}}
    text = agg.information_given_up(est)
    assert text.startswith("x 0 %, y 9 %, z 4 %: roll at 2019-01-05T22:40:18 dropped (a data gap); yaw at")
    assert "down-weighted (variance x 1/2.5/1 per AF axis)" in text and "pitch" not in text
    assert text.endswith("CRB all 1.6/0.35/1.5, used 1.6/0.38/1.5 um")
    kept = {"acc": {"information": {"lost_share_srf": [0.0, 0.0, 0.0], "per_window": [{"kind": "roll", "start": 0.0, "used": True}]}}}
    assert agg.information_given_up(kept) == "none"
    assert agg.information_given_up(None) == "-" and agg.information_given_up({"acc": {}}) == "-"
