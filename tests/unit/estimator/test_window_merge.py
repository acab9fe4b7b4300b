"""One stretch, one window: overlapping detections are one manoeuvre; kinds by torquer, log, response."""

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from cmoffset.estimator.signal_model import square_wave_phase
from cmoffset.estimator.windows import (
    COLUMNS,
    LEGACY_COLUMNS,
    detect_windows,
    label_kinds,
    merge_overlapping_windows,
    overlapping_groups,
    read_windows_csv,
    square_wave_fit_statistic,
    torquer_command,
    write_windows_csv,
)

from test_windows import ANG_ASD_AF, CFG

T0 = 2000.05            # the burst's first switch, on the 10 Hz grid's half sample
BR = pd.DataFrame([{"start": 1000.0, "stop": 4000.0}])


def rotating_response_burst(split_s: float, seed: int = 0):
    """One 180 s square wave whose response is led by AF z (roll) for its first ``split_s`` and by
    AF x (pitch) after it: the cross-coupled axes follow the slowly turning field. The detector
    splits it where the leading axis changes and refines each piece: two detections over one burst."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 6000.0, 0.1)
    ang = rng.standard_normal((t.size, 3)) * ANG_ASD_AF * np.sqrt(5.0)
    for a, b, amps in ((T0, T0 + split_s, [3e-7, 0.0, 1e-6]), (T0 + split_s, T0 + 180.0, [1e-6, 0.0, 3e-7])):
        on = (t >= a) & (t < b)
        ang[on] += np.outer(square_wave_phase(t[on], T0, 12.0), amps)
    lin = rng.standard_normal((t.size, 3)) * 1e-10
    return xr.Dataset({"lin_acc": (("time", "axis"), lin), "ang_acc": (("time", "axis"), ang)},
                      coords={"time": t, "axis": ["x", "y", "z"]},
                      attrs={"sampling_hz": 10.0, "gap_starts": np.array([]), "gap_stops": np.array([])})


def test_two_detections_sharing_126_s_of_one_square_wave_are_one_window():
    # the case: the burst found once whole (as roll) and once as its last 126 s, 54 s late
    # (as pitch); both entered the solution, the same data counted twice
    acc = rotating_response_burst(126.0)
    w = detect_windows(acc, BR, CFG)
    merged = w.attrs["merged"]
    assert len(merged) == 1 and len(merged[0]["members"]) == 2           # the two detections were there
    assert len(w) == 1 and list(w.columns) == COLUMNS
    # the kept span is the square wave's: edges within half a 10 Hz sample (+ the 0.02 s phase grid)
    assert abs(w["start"].iloc[0] - T0) <= 0.07 and abs(w["stop"].iloc[0] - (T0 + 180.0)) <= 0.07
    # the response: 2 ln Λ per axis ∝ Σ A² L / σ²: AF x (54 s of 1e-6, 126 s of 3e-7, σ 5e-9) 2.6e-10 against
    # AF z (126 s of 1e-6, 54 s of 3e-7, σ 1e-8) 1.3e-10 (s (rad/s²)² / σ²): pitch
    assert w["response_axis"].iloc[0] == "pitch" and w["axis"].iloc[0] == "x" and w["kind_from"].iloc[0] == "acc"


@pytest.mark.parametrize("split_s", [54.0, 90.0, 126.0])
def test_no_two_windows_share_data(split_s):
    w = detect_windows(rotating_response_burst(split_s, seed=1), BR, CFG)
    assert len(w) == 1
    assert np.all(w["start"].to_numpy()[1:] >= w["stop"].to_numpy()[:-1])


def test_the_log_labels_the_kind_and_the_response_stays():
    acc = rotating_response_burst(126.0)
    mans = [{"kind": "yaw", "start_gps": T0 + 40.0, "line": 7}]     # the log's minute
    w = detect_windows(acc, BR, CFG, manoeuvres=mans)
    assert len(w) == 1
    assert (w["kind"].iloc[0], w["kind_from"].iloc[0], w["response_axis"].iloc[0]) == ("yaw", "sce", "pitch")


def test_the_best_fitting_span_is_kept():
    t = np.arange(0.0, 1000.0, 0.1)
    rng = np.random.default_rng(3)
    x = np.zeros((t.size, 3))
    on = (t >= 300.05) & (t < 480.05)
    x[on, 0] = 1e-6 * square_wave_phase(t[on], 300.05, 12.0)
    x += 1e-8 * rng.standard_normal(x.shape)
    w = 1.0 / np.array([1e-8, 1e-8, 1e-8]) ** 2
    true = square_wave_fit_statistic(t, x, 300.05, 480.05, 12.0, w).sum()
    # A² L over the true span (2 ln Λ = (A/σ)² n): within the noise's share of it
    assert true == pytest.approx((1e-6 / 1e-8) ** 2 * 1800, rel=0.01)
    for a, b in ((354.05, 480.05), (306.05, 486.05), (300.05, 540.05)):      # late, half a period off, long
        assert square_wave_fit_statistic(t, x, a, b, 12.0, w).sum() < true
    dets = pd.DataFrame([{"kind": "roll", "response_axis": "roll", "axis": "z", "start": 300.05, "stop": 430.05,
                          "score": 10.0, "kind_from": "acc", "found_by": "acc"},
                         {"kind": "pitch", "response_axis": "pitch", "axis": "x", "start": 354.05, "stop": 480.05,
                          "score": 10.0, "kind_from": "acc", "found_by": "acc"}])
    out, merges = merge_overlapping_windows(dets, t, x, 12.0, 180.0, weights=w)
    assert len(out) == 1 and len(merges) == 1
    assert abs(out["start"].iloc[0] - 300.05) <= 0.07 and abs(out["stop"].iloc[0] - 480.05) <= 0.07
    assert out["axis"].iloc[0] == "x"
    # a member timed by the torquer currents is the manoeuvre's own record: kept as it is
    dets.loc[1, "found_by"] = "mag1b"
    out, _ = merge_overlapping_windows(dets, t, x, 12.0, 180.0, weights=w)
    assert len(out) == 1 and (out["start"].iloc[0], out["found_by"].iloc[0]) == (354.05, "mag1b")


def test_overlapping_groups():
    assert overlapping_groups([0.0, 100.0, 150.0, 400.0, 580.0], [180.0, 280.0, 200.0, 580.0, 760.0]) == \
        [[0, 1, 2], [3], [4]]          # touching spans (580 s) do not overlap


def _mag(coil_col: int, field_uT, start=600.0, signed_branches=True):
    t = np.arange(0.0, 2000.0, 0.5)
    cur = np.zeros((t.size, 6))
    on = (t >= start) & (t < start + 180.0)
    sq = 110.0 * square_wave_phase(t[on], start, 12.0)
    # flight MAG1B: the A branch carries the positive half-cycles, the B branch the negative ones
    cur[on, coil_col] = np.maximum(sq, 0.0) if signed_branches else sq
    if signed_branches:
        cur[on, coil_col + 1] = np.minimum(sq, 0.0)
    mag = np.tile(np.asarray(field_uT, float), (t.size, 1))
    return xr.Dataset({"mtq_current": (("time", "torquer"), cur), "mag": (("time", "axis"), mag)},
                      coords={"time": t, "torquer": ["1A", "1B", "2A", "2B", "3A", "3B"], "axis": ["x", "y", "z"]})


def test_the_commanded_torque_gives_the_kind():
    # Y coil (2A/2B) near the magnetic equator: B mostly along-track (SRF X): torque about Z (yaw)
    low = torquer_command(_mag(2, [25.0, 1.0, 5.0]), 600.0, 780.0, 12.0)
    assert low["coil"] == "Y" and low["kind"] == "yaw"
    assert low["dipole_mA"][1] == pytest.approx(110.0, rel=1e-9)       # A and B branches lock in alike
    # the same coil at high latitude (B mostly radial, SRF Z): roll
    assert torquer_command(_mag(2, [5.0, 1.0, 40.0]), 600.0, 780.0, 12.0)["kind"] == "roll"
    # an X coil pitches at any latitude; without the field a Y coil is undecided
    assert torquer_command(_mag(0, [5.0, 1.0, 40.0]), 600.0, 780.0, 12.0)["kind"] == "pitch"
    nofield = _mag(2, [25.0, 1.0, 5.0]).drop_vars("mag")
    cmd = torquer_command(nofield, 600.0, 780.0, 12.0)
    assert cmd["coil"] == "Y" and cmd["kind"] is None


def test_kind_by_torquer_before_log_before_response():
    w = pd.DataFrame([{"kind": "roll", "response_axis": "roll", "axis": "z", "start": 600.0, "stop": 780.0,
                       "score": 20.0, "kind_from": "acc", "found_by": "acc"},
                      {"kind": "roll", "response_axis": "roll", "axis": "z", "start": 1500.0, "stop": 1680.0,
                       "score": 20.0, "kind_from": "acc", "found_by": "acc"}])
    mans = [{"kind": "pitch", "start_gps": 630.0}, {"kind": "yaw", "start_gps": 1530.0}]
    out = label_kinds(w, mans, _mag(2, [25.0, 1.0, 5.0]), [(600.0, 780.0)], 12.0, 300.0)
    # the first: the Y coil at low latitude commanded a yaw (over the log's pitch); the second: the log's
    assert list(out["kind"]) == ["yaw", "yaw"] and list(out["kind_from"]) == ["mag1b", "sce"]
    assert list(out["response_axis"]) == ["roll", "roll"]
    assert list(label_kinds(w)["kind_from"]) == ["acc", "acc"]


def test_an_older_windows_csv_reads_with_the_new_columns(tmp_path):
    p = tmp_path / "windows.csv"
    p.write_text("# start, stop: GPS time\n" + pd.DataFrame(
        [{"kind": "yaw", "axis": "y", "start": 1.0, "stop": 181.0, "score": 9.0}])[LEGACY_COLUMNS].to_csv(index=False))
    w = read_windows_csv(p)
    assert list(w.columns) == COLUMNS
    assert (w["response_axis"].iloc[0], w["kind_from"].iloc[0], w["found_by"].iloc[0]) == ("yaw", "acc", "acc")
    write_windows_csv(tmp_path / "again.csv", w)
    assert read_windows_csv(tmp_path / "again.csv").equals(w)

