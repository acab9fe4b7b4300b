"""GRACE-FO C and D in one run stay apart: per-satellite trims tables, JPL pairing,
comparisons, trims, time series and figures; D's degraded accelerometer flagged in events.csv,
the report and the summary. On a constructed two-satellite results tree with known answers,
aggregated by the 04_aggregate notebook itself; and the simulated mission's plan for C and D."""

import json

import numpy as np
import pandas as pd
import pytest

from cmoffset.mission import aggregate as agg
from testpaths import DEFAULT_CONFIG, REPO_ROOT
from cmoffset.config import load_config
from cmoffset.errors import ConfigError
from cmoffset.timeutil import gps_to_iso, utc_to_gps

NOTEBOOK = REPO_ROOT / "notebooks" / "04_aggregate.ipynb"
TRIMS = {"C": str(REPO_ROOT / "config" / "trims_gracefo_c.csv"), "D": str(REPO_ROOT / "config" / "trims_gracefo_d.csv")}

# --- config ---------------------------------------------------------------------------------


def test_the_one_table_trims_key_names_its_replacement():
    with pytest.raises(ConfigError, match=r"trims_file: replaced by trims_files"):
        load_config(DEFAULT_CONFIG, overrides={"trims_file": "config/trims_gracefo_c.csv"})


def test_every_configured_satellite_needs_a_trims_table():
    cfg = load_config(DEFAULT_CONFIG)
    assert set(cfg["trims_files"]) == {"C", "D"}
    import yaml

    raw = yaml.safe_load(DEFAULT_CONFIG.read_text())
    raw["trims_files"] = {"C": raw["trims_files"]["C"]}
    raw["satellites"] = ["C", "D"]
    from cmoffset.config import validate_config

    with pytest.raises(ConfigError, match=r"trims_files: no trims table for satellite\(s\) \['D'\]"):
        validate_config(raw)


def test_the_paper_lists_no_trim_of_d():
    trims = agg.read_trims_by_satellite(TRIMS)
    assert len(trims["C"]) == 4 and len(trims["D"]) == 0
    t2 = agg.table2(trims)
    assert set(t2["satellite"]) == {"C"} and list(t2.columns) == ["satellite", "date", "axis", "trim_um", "frame"]


# --- a constructed two-satellite results tree ----------------------------------------------

# (event id, satellite, day, acc d, sca1b d) in um, SRF. C's events lie on either side of C's
# 2018-07-18 Y trim (+103 um); D's second event is after the 2018-06-21 degradation and its JPL
# value (valid from the day 30 h after the event) falls on C's 2018-07-24 Z trim, which must not
# unpair it (C's trims are not D's).
EVENTS = [
    ("C_2018-06-06", "C", "2018-06-06", [97.0, -99.0, 45.0], [96.0, -100.0, 44.0]),     # acc - sca1b = +1
    ("D_2018-06-08", "D", "2018-06-08", [-60.0, 50.0, 80.0], [-70.0, 40.0, 70.0]),      # acc - sca1b = +10
    ("D_2018-07-23", "D", "2018-07-23", [-58.0, 49.0, 83.0], [-78.0, 29.0, 63.0]),      # acc - sca1b = +20
    ("C_2018-08-10", "C", "2018-08-10", [98.0, 4.0, 16.0], [95.0, 1.0, 13.0]),          # acc - sca1b = +3
]
SIGMA_UM = 2.0
JPL_OFFSET_UM = {"C": 0.5, "D": 5.0}      # JPL value = acc d - this (so acc - jpl = this per axis)


def _two_satellite_tree(root):
    rows, soe_recs = [], []
    for eid, sat, day, d_acc, d_sca in EVENTS:
        t0 = utc_to_gps(f"{day}T03:00:00")
        t1 = t0 + 3.0 * 3600.0
        rows.append({"event_id": eid, "satellite": sat, "start": gps_to_iso(t0), "stop": gps_to_iso(t1),
                     "start_gps": t0, "stop_gps": t1})
        ev = root / "events" / eid
        ev.mkdir(parents=True)
        wins = [{"kind": k, "axis": a, "start": t0 + 600.0 + 900.0 * i, "stop": t0 + 780.0 + 900.0 * i, "score": 20.0}
                for i, (k, a) in enumerate([("roll", "x"), ("roll", "x"), ("pitch", "y"), ("pitch", "y"),
                                            ("pitch", "y"), ("yaw", "z"), ("yaw", "z")])]
        pd.DataFrame(wins).to_csv(ev / "windows.csv", index=False)
        sol = lambda d: {"d_srf_um": d, "sigma_srf_um": [SIGMA_UM] * 3, "windows_used": wins, "status": "ok"}  # noqa: E731
        (ev / "estimate.json").write_text(json.dumps({"event_id": eid, "status": "ok", "acc": sol(d_acc),
                                                      "sca1b": sol(d_sca)}))
        (ev / "inputs.json").write_text(json.dumps({"source": {"source": "synthetic", "location": str(root),
                                                               "tag": "synthetic-test"}, "identities": {}}))
        vcm = np.asarray(d_acc) - JPL_OFFSET_UM[sat]
        soe_recs.append({"satellite": sat, "date": gps_to_iso(t1 + 30.0 * 3600.0)[:10], "x_um": vcm[0],
                         "y_um": vcm[1], "z_um": vcm[2], "frame": "SRF"})
    (root / "events").mkdir(exist_ok=True)
    pd.DataFrame(rows).to_csv(root / "events" / "index.csv", index=False)
    from cmoffset.io import jpl

    jpl.write_jpl_table(root / "jpl.csv", soe_recs)
    # the trims as the events step writes them from the SCE: here, the shipped tables
    agg.read_trims_by_satellite(TRIMS)["C"].assign(satellite="C")[["satellite", "date", "axis", "amount_um", "frame"]] \
        .to_csv(root / "events" / "trims_sce.csv", index=False)
    return root


@pytest.fixture(scope="module")
def aggregated(tmp_path_factory):
    """The 04_aggregate notebook run on the two-satellite tree (its defaults otherwise)."""
    import papermill

    root = _two_satellite_tree(tmp_path_factory.mktemp("two_sat"))
    out = root / "out"
    papermill.execute_notebook(
        str(NOTEBOOK), str(root / "04_aggregate.ipynb"), kernel_name="python3", progress_bar=False,
        cwd=str(NOTEBOOK.parent),
        parameters={"config_file": str(DEFAULT_CONFIG), "source_results": str(root),
                    "index_csv": str(root / "events" / "index.csv"), "soe_path": "",
                    "jpl_csv": str(root / "jpl.csv"), "sce_trims_csv": str(root / "events" / "trims_sce.csv"),
                    "sce_report": "",
                    "trims_csvs": json.dumps(TRIMS), "truth_json": "", "results_dir": str(out)})
    return out


def test_comparisons_never_pool_the_satellites(aggregated):
    comp = pd.read_csv(aggregated / "comparison.csv")
    sca = comp[comp["pair"] == "acc-sca1b"].set_index(["satellite", "axis"])
    # C: differences +1 and +3 on every axis -> sqrt((1 + 9) / 2); D: +10 and +20 -> sqrt(250);
    # pooled, all four would give sqrt(510 / 4) on every axis
    for ax in "xyz":
        assert sca.loc[("C", ax), "rms_um"] == pytest.approx(np.sqrt(5.0), rel=1e-12)
        assert sca.loc[("D", ax), "rms_um"] == pytest.approx(np.sqrt(250.0), rel=1e-12)
        assert sca.loc[("C", ax), "n_events"] == 2 and sca.loc[("D", ax), "n_events"] == 2
    # the paper's RMS are GRACE-FO C's: beside C only
    assert sca.loc["C", "paper_rms_um"].notna().all() and sca.loc["D", "paper_rms_um"].isna().all()


def test_jpl_pairing_uses_each_satellites_own_trims(aggregated):
    cm = pd.read_csv(aggregated / "cm_offsets.csv")
    jpl = cm[cm["method"] == "jpl"].set_index("event_id")
    # D_2018-07-23's JPL value is valid from 2018-07-24, the day of C's Z trim: still D's (C's trims do not move D's CoM)
    assert jpl.loc["D_2018-07-23", "status"] == "ok"
    assert jpl.loc["D_2018-07-23", "x_um"] == pytest.approx(-58.0 - JPL_OFFSET_UM["D"], abs=5e-4)   # the table is written to 1e-3 um
    comp = pd.read_csv(aggregated / "comparison.csv")
    allj = comp[(comp["pair"] == "acc-jpl") & (comp["subset"] == "all")].set_index(["satellite", "axis"])
    # per satellite the acc - jpl difference is its own constant offset (the table written to 1e-3 um)
    assert allj.loc[("C", "y"), "rms_um"] == pytest.approx(JPL_OFFSET_UM["C"], abs=5e-4)   # the table is written to 1e-3 um
    assert allj.loc[("D", "y"), "rms_um"] == pytest.approx(JPL_OFFSET_UM["D"], abs=5e-4)   # the table is written to 1e-3 um


def test_trims_are_compared_with_their_own_satellites_events(aggregated):
    tr = pd.read_csv(aggregated / "trims.csv")
    assert set(tr["satellite"]) == {"C"}
    y = tr[tr["date"] == "2018-07-18"].iloc[0]
    assert (y["event_before"], y["event_after"]) == ("C_2018-06-06", "C_2018-08-10")
    assert y["estimated_um"] == pytest.approx(4.0 - (-99.0))
    assert y["commanded_interval_um"] == pytest.approx(103.0)


def test_time_series_per_satellite_over_its_own_events(aggregated):
    ts = pd.read_csv(aggregated / "cm_timeseries.csv")
    for sat in ("C", "D"):
        days = [e[2] for e in EVENTS if e[1] == sat]
        ep = ts.loc[ts["satellite"] == sat, "epoch"]
        assert ep.min()[:10] == days[0] and ep.max()[:10] == days[-1]
    # each series passes through its own events (pooled, C's and D's offsets ~150 um apart would
    # pull each other): within 3 sigma of the event's acc_cal/acc offset at the event epoch
    cm = pd.read_csv(aggregated / "cm_offsets.csv")
    for eid, sat, day, d_acc, _ in EVENTS:
        row = cm[(cm["event_id"] == eid) & (cm["method"] == "acc")].iloc[0]
        node = ts[(ts["satellite"] == sat) & (ts["epoch"] == row["epoch"])]
        assert len(node) == 1
        assert np.all(np.abs(node[["x_um", "y_um", "z_um"]].to_numpy(float)[0] - d_acc) < 3.0 * SIGMA_UM)


def test_degraded_d_is_flagged_in_events_report_and_summary(aggregated, tmp_path_factory):
    ev = pd.read_csv(aggregated / "events.csv").set_index("event_id")
    # D's accelerometer degraded a month after launch: the 2018-06-08 event before, 2018-07-23 after
    assert ev.loc["D_2018-06-08", "status"] == "ok"
    assert ev.loc["D_2018-07-23", "status"] == "degraded"
    assert "accelerometer degraded" in ev.loc["D_2018-07-23", "reason"]
    assert (ev.loc[["C_2018-06-06", "C_2018-08-10"], "status"] == "ok").all()
    html = (aggregated / "report.html").read_text()
    assert "class='degraded'" in html and "GRACE-FO D: 1 of 2 events solved with a DEGRADED ACCELEROMETER" in html
    assert "GRACE-FO D: 2 of 2 events solved from ACC1A alone (1 with a DEGRADED accelerometer)." in html
    assert "SIMULATED DATA" in html          # the recorded source is the simulated mission
    for stem in ("fig6", "fig7"):
        assert (aggregated / "figures" / f"{stem}.png").stat().st_size > 0


# --- the simulated mission holds C and D ------------------------------------------------------


def test_simulated_d_follows_c_with_its_own_history_and_degraded_acc():
    from cmoffset.simulate.mission import ACC_DEGRADED_FROM_GPS, D0_UM_D, plan_mission

    cfg_c = load_config(DEFAULT_CONFIG)
    cfg_cd = load_config(DEFAULT_CONFIG, overrides={"satellites": ["C", "D"]})
    c_only, _, _, _ = plan_mission(cfg_c, 4)
    both, seeds, _, trims = plan_mission(cfg_cd, 4)
    c = [s for s in both if s["satellite"] == "C"]
    d = [s for s in both if s["satellite"] == "D"]
    assert len(seeds) == 8 and set(trims) == {"C", "D"}
    # C's events do not change when D is added (D has random streams of its own)
    assert [(s["start_gps"], s["d_srf_m"]) for s in c] == [(s["start_gps"], s["d_srf_m"]) for s in c_only]
    for sc, sd in zip(c, d):
        lag_days = (utc_to_gps(gps_to_iso(sd["start_gps"])[:10]) - utc_to_gps(gps_to_iso(sc["start_gps"])[:10])) / 86400
        assert lag_days in (1.0, 2.0)                       # a day or two after C, on another UTC day
        assert sd["acc_noise_scale"] == (cfg_cd["simulation"]["acc_degraded_noise_scale"]
                                         if sd["start_gps"] >= ACC_DEGRADED_FROM_GPS else 1.0)
    # D's CoM: its own start and no trim of C (C's first two trims fall between events 1 and 2)
    assert np.allclose(np.array(d[0]["d_srf_m"]) * 1e6, D0_UM_D, atol=0.5)
    jump_c = (np.array(c[2]["d_srf_m"]) - np.array(c[1]["d_srf_m"])) * 1e6
    jump_d = (np.array(d[2]["d_srf_m"]) - np.array(d[1]["d_srf_m"])) * 1e6
    assert jump_c[1] > 100.0 and abs(jump_d[1]) < 1.0      # C: +103 um Y trim; D: drift only


def test_a_d_only_mission_without_c_trims_names_the_missing_key():
    from cmoffset.errors import ConfigError
    from cmoffset.simulate.mission import plan_mission

    cfg = load_config(DEFAULT_CONFIG)
    cfg["satellites"], cfg["trims_files"] = ["D"], {"D": "config/trims_gracefo_d.csv"}
    with pytest.raises(ConfigError, match=r"trims_files\.C"):
        plan_mission(cfg, 2)


@pytest.mark.parametrize("value", ["3", "null", "[1, 2]", 5])
def test_trims_paths_that_are_not_a_mapping_are_a_value_error(value):
    from cmoffset.mission.aggregate import trims_paths

    with pytest.raises(ValueError, match="expected a mapping of satellite"):
        trims_paths(value)
