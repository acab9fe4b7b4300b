"""Sub-manoeuvre detection from the ACC1A angular accelerations (on simulate_event output)."""

import numpy as np
import pandas as pd
import pytest

from cmoffset.simulate import simulate_event
from cmoffset.estimator.windows import (
    COLUMNS,
    detect_windows,
    envelope_steadiness,
    kind_of_af_axis,
    lockin_envelope,
    refine_edges,
)
from cmoffset.estimator.signal_model import square_wave_phase

CFG = {"af_to_srf": {"x": "+Y", "y": "+Z", "z": "+X"},
       "windows": {"period_s": 12.0, "duration_s": 180.0, "min_snr": 8.0},
       "filters": {"detrend": "linear", "zero_phase": True,
                   "cascade": [{"btype": "highpass", "order": 3, "cutoff_hz": 0.030},
                               {"btype": "highpass", "order": 5, "cutoff_hz": 0.040},
                               {"btype": "lowpass", "order": 4, "cutoff_hz": 0.166}]}}


@pytest.fixture(scope="module")
def event():
    acc, sca, truth = simulate_event({"start_gps": 581_500_000.0 + 4 * 86400 * 3}, np.random.default_rng(4))
    return acc, truth


def test_all_seven_windows_kind_and_edges(event):
    acc, truth = event
    br = pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}])
    w = detect_windows(acc, br, CFG)
    assert list(w.columns) == COLUMNS
    tw = sorted(truth["windows"], key=lambda x: x["start"])
    assert len(w) == 7
    assert list(w["kind"]) == [x["kind"] for x in tw]
    assert list(w["axis"]) == [x["axis_af"] for x in tw]
    # MTQ square-wave edges are sharp: the 10 Hz samples pin them to <= 0.1 s (1 s asked)
    assert np.max(np.abs(w["start"].to_numpy() - [x["start"] for x in tw])) <= 0.1
    assert np.max(np.abs(w["stop"].to_numpy() - [x["stop"] for x in tw])) <= 0.1
    assert np.all(w["score"] > CFG["windows"]["min_snr"])


def test_one_sub_manoeuvre_per_bracket_and_empty_bracket(event):
    acc, truth = event
    x = truth["windows"][3]
    w = detect_windows(acc, pd.DataFrame([{"start": x["start"] - 300.0, "stop": x["stop"] + 300.0}]), CFG)
    assert len(w) == 1 and w["kind"].iloc[0] == x["kind"]
    assert abs(w["start"].iloc[0] - x["start"]) <= 0.1 and abs(w["stop"].iloc[0] - x["stop"]) <= 0.1
    quiet = truth["sim_start"] + 60.0
    w = detect_windows(acc, pd.DataFrame([{"start": quiet, "stop": quiet + 900.0}]), CFG)
    assert len(w) == 0 and list(w.columns) == COLUMNS


def test_kind_follows_the_frame_mapping():
    assert [kind_of_af_axis(a) for a in "xyz"] == ["pitch", "yaw", "roll"]
    other = {"x": "+X", "y": "+Y", "z": "+Z"}
    assert [kind_of_af_axis(a, other) for a in "xyz"] == ["roll", "pitch", "yaw"]


def test_refine_edges_on_a_clean_burst():
    t = np.arange(0.0, 600.0, 0.1)
    x = 1e-5 * square_wave_phase(t, 100.3, 12.0) * ((t >= 100.3) & (t < 280.3))
    x = x + 1e-8 * np.random.default_rng(0).standard_normal(t.size)
    s, e, amp = refine_edges(t, x, 110.0, 270.0, 12.0, duration_s=180.0)
    # the edge lies between two 10 Hz samples: found to within half a sample (+ grid step)
    assert abs(s - 100.25) <= 0.06 and abs(e - 280.25) <= 0.06 and amp == pytest.approx(1e-5, rel=0.01)


# --- regression: events of the simulated demo mission, rebuilt in memory -------------------
# (the same spec and random generator as cmoffset.simulate.mission.simulate_and_write, so the
# in-memory event is the one the mission writes; no data/ or results/ needed)

MISSION_CASES = {
    # yaw window whose first 45 s are led by the cross-coupled roll axis, with a thruster
    # pulse (about SRF X) 64 s after its end: the pulse must not mask it
    "C_2018-09-15": "pulse next to a window",
    # a 4.3 s ACC1A data gap inside the yaw window: the half-cycle run goes on across it
    "C_2018-10-16": "gap inside a window",
    # two pitch-axis thruster pulses 34 s apart between two sub-manoeuvres: not a window
    "C_2020-05-29": "pulse pair between windows",
}


@pytest.fixture(scope="module")
def mission_events():
    from cmoffset.config import load_config
    from cmoffset.simulate.mission import plan_mission
    from cmoffset.timeutil import gps_to_iso

    cfg = load_config()
    specs, seeds, _, _ = plan_mission(cfg)
    pad = float(cfg["events"]["pad_s"])
    out = {}
    for spec, seed in zip(specs, seeds):
        eid = f"{spec['satellite']}_{gps_to_iso(spec['start_gps'])[:10]}"
        if eid not in MISSION_CASES:
            continue
        acc, _, truth = simulate_event(dict(spec, keep_signals=True), np.random.default_rng(seed))
        assert truth["event_id"] == eid
        # what the events step reads: the CMCAL bracket +- events.pad_s
        t = acc["time"].values
        acc = acc.isel(time=(t >= truth["start"] - pad) & (t <= truth["stop"] + pad))
        out[eid] = (acc, truth)
    assert sorted(out) == sorted(MISSION_CASES)
    return cfg, out


@pytest.mark.parametrize("event_id", sorted(MISSION_CASES))
def test_mission_event_seven_windows(mission_events, event_id):
    cfg, events = mission_events
    acc, truth = events[event_id]
    br = pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}])
    w = detect_windows(acc, br, cfg)
    tw = sorted(truth["windows"], key=lambda x: x["start"])
    assert len(w) == 7, MISSION_CASES[event_id]
    assert list(w["kind"]) == [x["kind"] for x in tw]
    # the square-wave edges at 10 Hz: within one sample
    assert np.max(np.abs(w["start"].to_numpy() - [x["start"] for x in tw])) <= 0.1
    assert np.max(np.abs(w["stop"].to_numpy() - [x["stop"] for x in tw])) <= 0.1


def test_mission_pulse_pair_is_not_a_window(mission_events):
    cfg, events = mission_events
    acc, truth = events["C_2020-05-29"]
    tw = sorted(truth["windows"], key=lambda x: x["start"])
    # the simulated pulses between the 1st and 2nd sub-manoeuvre, about SRF Y (pitch)
    between = [p for p in truth["thruster_pulses"] if tw[0]["stop"] < p["start"] < tw[1]["start"]]
    pitch = [p for p in between if abs(p["torque_srf_Nm"][1]) > 0]
    assert len(pitch) >= 2
    br = pd.DataFrame([{"start": tw[0]["stop"] + 60.0, "stop": tw[1]["start"] - 60.0}])
    assert len(detect_windows(acc, br, cfg)) == 0


def test_envelope_steadiness_burst_versus_pulse():
    fs, T = 10.0, 12.0
    t = np.arange(0.0, 600.0, 1 / fs)
    burst = square_wave_phase(t, 200.0, T) * ((t >= 200.0) & (t < 380.0))
    env = lockin_envelope(burst[:, None], t, 1 / T, fs, 2 * T)[:, 0]
    # flat over the burst without its lock-in ramps: exactly 1 up to the sampling ripple
    assert envelope_steadiness(t, env, 200.0, 380.0, T) == pytest.approx(1.0, abs=0.02)
    pulse = np.zeros_like(t)
    pulse[(t >= 290.0) & (t < 290.5)] = 1.0
    env = lockin_envelope(pulse[:, None], t, 1 / T, fs, 2 * T)[:, 0]
    # a pulse: a 2 T boxcar of envelope inside 180 - 4 T s of interior, zero elsewhere
    assert envelope_steadiness(t, env, 200.0, 380.0, T) == pytest.approx(0.0, abs=1e-12)


def test_lockin_envelope_refuses_a_one_dimensional_signal():
    # a (time,) signal would broadcast against the (time, 1) phasor into (time, time)
    t = np.arange(0.0, 60.0, 0.1)
    with pytest.raises(ValueError, match="expected \\(time, n\\)"):
        lockin_envelope(np.sin(t), t, 1 / 12.0, 10.0, 24.0)


def test_refine_edges_across_a_data_gap():
    t = np.arange(0.0, 600.0, 0.1)
    x = 1e-5 * square_wave_phase(t, 100.3, 12.0) * ((t >= 100.3) & (t < 280.3))
    x = x + 1e-8 * np.random.default_rng(1).standard_normal(t.size)
    keep = ~((t > 167.0) & (t < 171.3))          # 4.3 s of epochs missing inside the burst
    s, e, amp = refine_edges(t[keep], x[keep], 110.0, 270.0, 12.0, duration_s=180.0)
    assert abs(s - 100.25) <= 0.06 and abs(e - 280.25) <= 0.06


# --- sub-manoeuvres of any length, few per event, weak next to strong --------

ANG_ASD_AF = np.array([5e-9, 1e-8, 1e-8])      # rad/s²/√Hz (cmoffset.simulate.instruments)


def burst_dataset(bursts, span=(0.0, 6000.0), seed=0):
    """ACC1A-like dataset: square-wave bursts (start, length_s, AF axis, amplitude rad/s²) on
    white angular noise at the simulated levels; edges on the 10 Hz grid's half-sample."""
    import xarray as xr

    rng = np.random.default_rng(seed)
    t = np.arange(span[0], span[1], 0.1)
    ang = rng.standard_normal((t.size, 3)) * ANG_ASD_AF * np.sqrt(5.0)
    for st, length, ax, amp in bursts:
        on = (t >= st) & (t < st + length)
        ang[on, "xyz".index(ax)] += amp * square_wave_phase(t[on], st, 12.0)
    lin = rng.standard_normal((t.size, 3)) * 1e-10
    return xr.Dataset({"lin_acc": (("time", "axis"), lin), "ang_acc": (("time", "axis"), ang)},
                      coords={"time": t, "axis": ["x", "y", "z"]},
                      attrs={"sampling_hz": 10.0, "gap_starts": np.array([]), "gap_stops": np.array([])})


def test_sub_manoeuvres_shorter_and_longer_than_180_s():
    # 60, 120, 180 and 300 s bursts (5, 10, 15 and 25 periods), 10 min apart, at the demo's
    # roll amplitude (1e-5 rad/s², SNR ~ 1e3 per sample)
    bursts = [(600.05, 60.0, "z", 1e-5), (1400.05, 120.0, "x", 1e-5), (2300.05, 180.0, "y", 1e-5),
              (3300.05, 300.0, "z", 1e-5)]
    acc = burst_dataset(bursts)
    w = detect_windows(acc, pd.DataFrame([{"start": 300.0, "stop": 5000.0}]), CFG)
    assert len(w) == 4
    assert list(w["axis"]) == [b[2] for b in bursts]
    # edges between two 10 Hz samples: within half a sample (+ the 0.02 s phase grid)
    assert np.max(np.abs(w["start"].to_numpy() - [b[0] for b in bursts])) <= 0.07
    assert np.max(np.abs(w["stop"].to_numpy() - [b[0] + b[1] for b in bursts])) <= 0.07


def test_event_with_two_sub_manoeuvres():
    bursts = [(900.05, 180.0, "z", 1e-5), (3600.05, 180.0, "x", 5e-6)]
    w = detect_windows(burst_dataset(bursts, seed=1), pd.DataFrame([{"start": 500.0, "stop": 4500.0}]), CFG)
    assert len(w) == 2 and list(w["kind"]) == ["roll", "pitch"]


@pytest.mark.parametrize("gap_s", [120.0, 300.0])
def test_weak_burst_next_to_a_strong_one(gap_s):
    # a pitch burst 20 times weaker (5e-7 rad/s²: per-sample SNR 22, envelope SNR ~ 1e3,
    # far above min_snr) starting gap_s after a strong roll burst ends
    strong = (1000.05, 180.0, "z", 1e-5)
    weak = (1000.05 + 180.0 + gap_s, 180.0, "x", 5e-7)
    w = detect_windows(burst_dataset([strong, weak], seed=2), pd.DataFrame([{"start": 600.0, "stop": 2500.0}]), CFG)
    assert len(w) == 2 and list(w["axis"]) == ["z", "x"]
    assert abs(w["start"].iloc[1] - weak[0]) <= 0.07 and abs(w["stop"].iloc[1] - weak[0] - 180.0) <= 0.07


def test_windows_compared_with_mag1b_torquer_bursts(caplog):
    import logging

    import xarray as xr

    bursts = [(900.05, 180.0, "z", 1e-5), (2000.05, 120.0, "x", 5e-6), (3600.05, 180.0, "y", 4e-6)]
    acc = burst_dataset(bursts, seed=4)
    # MAG1B at 1 Hz: the commanded square wave in the torquer currents (mA) of the first two
    # bursts only (the third missing from MAG1B), with 0.5 mA noise
    t1 = np.arange(0.0, 6000.0, 1.0)
    cur = np.random.default_rng(5).normal(0.0, 0.5, (t1.size, 6))
    for (st, length, _, _), col in zip(bursts[:2], (2, 0)):
        on = (t1 >= st) & (t1 < st + length)
        cur[on, col] += 110.0 * square_wave_phase(t1[on], st, 12.0)
    mag = xr.Dataset({"mtq_current": (("time", "torquer"), cur)},
                     coords={"time": t1, "torquer": ["1A", "2A", "1B", "2B", "3A", "3B"]})
    with caplog.at_level(logging.INFO, logger="cmoffset.estimator.windows"):
        w = detect_windows(acc, pd.DataFrame([{"start": 500.0, "stop": 4500.0}]), CFG, mag_ds=mag)
    assert len(w) == 3 and w.attrs["windows_per_bracket"] == [3]
    cmp = w.attrs["mag1b"]
    assert cmp["n_mag1b"] == 2 and [p["window"] for p in cmp["matched"]] == [0, 1] and cmp["acc_only"] == [2]
    # 1 Hz currents: the switching grid found to within half a sample (+ the 0.02 s phase grid)
    for p in cmp["matched"]:
        assert abs(p["d_start_s"]) <= 0.52 and abs(p["d_stop_s"]) <= 0.52
    assert "MAG1B and ACC disagree" in caplog.text and "SOE bracket" in caplog.text


def test_mag1b_torquers_reading_exactly_zero_between_bursts_are_not_ignored():
    """Flight MAG1B writes a torquer that is off as exactly 0 mA, and the simulator writes the commanded
    levels without noise: such a column has no noise floor (its envelope's lower quartile is 0). Its
    bursts must still be found (they were not: the floor was taken as infinite), at 2 Hz as flight MAG1B."""
    import xarray as xr

    from cmoffset.estimator.windows import mag1b_bursts

    t = np.arange(0.0, 6000.0, 0.5)
    cur = np.zeros((t.size, 6))
    starts = [(600.0, 1), (1500.0, 4), (2400.0, 1), (3300.0, 0), (4200.0, 0)]   # 1A used in two bursts only
    for st, col in starts:
        on = (t >= st) & (t < st + 180.0)
        cur[on, col] = 110.0 * square_wave_phase(t[on], st, 12.0)
    mag = xr.Dataset({"mtq_current": (("time", "torquer"), cur)},
                     coords={"time": t, "torquer": ["1A", "2A", "1B", "2B", "3A", "3B"]})
    found = mag1b_bursts(mag, [(0.0, 6000.0)], 12.0, 180.0, 8.0, 60.0)
    assert len(found) == len(starts)
    # the 2 Hz switching grid: within half a sample
    for (st, _), (b0, b1) in zip(sorted(starts), found):
        assert abs(b0 - st) <= 0.25 and abs(b1 - st - 180.0) <= 0.25
