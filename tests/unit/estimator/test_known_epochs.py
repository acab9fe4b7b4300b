"""Search where the record says a manoeuvre is: the one-trial statistic, its threshold, the windows it gives."""

import numpy as np
import pandas as pd
import pytest
from scipy import signal

from cmoffset.estimator import known_epochs as ke
from cmoffset.estimator.signal_model import square_wave_phase
from cmoffset.estimator.windows import (
    detect_windows,
    known_length_burst,
    local_cubic_detrend,
    named_manoeuvres,
    square_wave_switch_phase,
)

from test_windows import ANG_ASD_AF, CFG, burst_dataset

BR = pd.DataFrame([{"start": 500.0, "stop": 4500.0}])
STRONG = (900.05, 180.0, "z", 1e-5)                 # a roll: found by any search
WEAK_START = 2000.05
# a yaw (AF y) at the blind scan's threshold: the ±A square wave's fundamental 4A/π against the
# two-period envelope's noise σ_x √(2/N), N = 2 T fs = 240, σ_x = 1e-8 √5 rad/s² per sample:
# SNR_2T = (4A/π) √(N/2) / σ_x = min_snr = 8 for A = 1.28e-8 rad/s²
WEAK_AMP = CFG["windows"]["min_snr"] * np.pi / 4 * ANG_ASD_AF[1] * np.sqrt(5.0) / np.sqrt(2 * 12.0 * 10.0 / 2)


def test_the_threshold_is_the_chi_square_six_quantile():
    g = ke.known_epoch_threshold(1e-3)
    x = g ** 2
    # eq. ke-3 in closed form: P(χ²₆ > x) = exp(-x/2) (1 + x/2 + x²/8)
    assert np.exp(-x / 2) * (1 + x / 2 + x ** 2 / 8) == pytest.approx(1e-3, rel=1e-9)
    assert g == pytest.approx(4.739, abs=1e-3)
    # the log's minute ± a period searched with a 180 s lock-in: 1 + 144/180 trials, each at α / 1.8
    n = ke.independent_trials(2 * 72.0, 180.0)
    assert n == pytest.approx(1.8)
    assert ke.known_epoch_threshold(1e-3, 3, n) == pytest.approx(np.sqrt(ke.stats.chi2.isf(1e-3 / 1.8, 6)))
    with pytest.raises(ValueError):
        ke.known_epoch_threshold(0.0)


def test_the_false_alarm_rate_at_a_known_epoch_is_alpha():
    """Noise alone, band-passed as the detector does it, locked in over 2000 disjoint known spans: Z exceeds
    γ² of α = 1 % in a binomial share of them, the Rayleigh scale taken from the data's lower quartile."""
    fs, L, n_spans, alpha = 1.0, 180.0, 2000, 0.01
    rng = np.random.default_rng(11)
    t = np.arange(0.0, n_spans * L, 1 / fs)
    sos = signal.butter(4, [0.04, 0.166], btype="bandpass", fs=fs, output="sos")
    x = signal.sosfiltfilt(sos, rng.standard_normal((t.size, 3)) * ANG_ASD_AF, axis=0)
    z = ke.lockin_mean(x, t, 1 / 12.0, fs, L)
    sigma = ke.rayleigh_scale(np.abs(z))
    Z = ke.known_epoch_statistic(z, sigma)
    centres = (np.arange(n_spans) * L + L / 2).astype(int)          # one trial per disjoint span
    k = int(np.sum(Z[centres] > ke.known_epoch_threshold(alpha) ** 2))
    # binomial(2000, 0.01): 20 ± 4.4; 4σ bounds (the quartile's own scatter, 1.5 % in σ, is inside them)
    assert 20 - 4 * 4.45 <= k <= 20 + 4 * 4.45


def test_a_weak_yaw_with_its_log_time_is_found():
    acc = burst_dataset([STRONG, (WEAK_START, 180.0, "y", WEAK_AMP)], seed=0)
    blind = detect_windows(acc, BR, CFG)
    assert len(blind) == 1                      # the blind scan sees the roll only: the yaw is at its threshold
    mans = [{"kind": "roll", "start_gps": 918.0, "line": 3}, {"kind": "yaw", "start_gps": 1998.0, "line": 4}]
    w = detect_windows(acc, BR, CFG, manoeuvres=mans)
    assert len(w) == 2
    yaw = w.iloc[1]
    assert (yaw["kind"], yaw["kind_from"], yaw["found_by"], yaw["axis"]) == ("yaw", "sce", "sce", "y")
    # the square wave's edges: half a 10 Hz sample and the 0.02 s phase grid. (At this SNR a half-cycle
    # of noise outweighs the burst's first one with probability Φ(-u/√2) ≈ 1e-3 per end, u = 4.4 the
    # half-cycle SNR: 1 in 400 seeds is off by T/2)
    assert abs(yaw["start"] - WEAK_START) <= 0.07 and abs(yaw["stop"] - WEAK_START - 180.0) <= 0.07
    out = w.attrs["manoeuvres"]
    assert [m["window"] for m in out] == [0, 1] and all(m["cause"] is None for m in out)
    # one trial over the 180 s span gains √(L / 2T) = 2.7 over the two-period envelope: SNR ≈ 8 × 2.7
    assert out[1]["snr"] > 2 * out[1]["threshold"]


def test_a_weak_yaw_the_log_names_without_a_time_is_reported_not_found():
    acc = burst_dataset([STRONG, (WEAK_START, 180.0, "y", WEAK_AMP)], seed=0)
    mans = [{"kind": "roll", "start_gps": 918.0, "line": 3}, {"kind": "yaw", "start_gps": None, "line": 4}]
    w = detect_windows(acc, BR, CFG, manoeuvres=mans)
    assert len(w) == 1
    out = w.attrs["manoeuvres"]
    assert out[0]["window"] == 0
    assert out[1]["window"] is None and out[1]["cause"] == "not found in the ACC" and out[1]["source"] == "sce"
    assert out[1]["kind"] == "yaw" and out[1]["sce_line"] == 4


def test_a_log_time_over_quiet_data_and_one_in_a_gap():
    acc = burst_dataset([STRONG], seed=5)
    keep = ~((acc["time"] > 3000.0) & (acc["time"] < 3400.0))
    acc = acc.isel(time=keep.values)
    acc.attrs.update(gap_starts=np.array([3000.0]), gap_stops=np.array([3400.0]))
    mans = [{"kind": "pitch", "start_gps": 2000.0, "line": 5}, {"kind": "yaw", "start_gps": 3100.0, "line": 6}]
    w = detect_windows(acc, BR, CFG, manoeuvres=mans)
    assert len(w) == 1                            # no window made of noise
    out = {m["sce_line"]: m for m in w.attrs["manoeuvres"]}
    assert out[5]["cause"] == "not found in the ACC" and out[5]["snr"] < out[5]["threshold"]
    assert out[6]["cause"] == "data gap"


def test_named_manoeuvres_join_the_log_to_the_bursts():
    mans = [{"kind": "roll", "start_gps": 1020.0, "line": 1}, {"kind": "yaw", "start_gps": 5000.0, "line": 2},
            {"kind": "pitch", "start_gps": float("nan"), "line": 3}]
    named = named_manoeuvres(mans, [(1000.05, 1180.05), (3000.05, 3180.05)], 300.0)
    assert [(r["source"], r["kind"], r["sce_line"]) for r in named] == [
        ("mag1b", "roll", 1), ("mag1b", None, None), ("sce", "yaw", 2), ("sce", "pitch", 3)]
    assert named[0]["start_gps"] == 1000.05 and named[0]["sce_start_gps"] == 1020.0
    assert named[3]["start_gps"] is None


def test_an_untimed_log_entry_takes_the_burst_between_its_neighbours():
    # the log's list: roll at 1020, pitch at "??:??", yaw at 5000; MAG1B has bursts at 1000, 3000
    # and 5010: the untimed pitch lies between the roll and the yaw, and so does the one burst no
    # timed entry claims
    mans = [{"kind": "roll", "start_gps": 1020.0, "line": 1}, {"kind": "pitch", "start_gps": None, "line": 2},
            {"kind": "yaw", "start_gps": 5000.0, "line": 3}]
    bursts = [(1000.05, 1180.05), (3000.05, 3180.05), (5010.05, 5190.05)]
    named = named_manoeuvres(mans, bursts, 300.0)
    assert [(r["source"], r["kind"], r["sce_line"]) for r in named] == [
        ("mag1b", "roll", 1), ("mag1b", "pitch", 2), ("mag1b", "yaw", 3)]
    assert named[1]["start_gps"] == 3000.05 and named[1]["sce_start_gps"] is None
    # two untimed entries and one free burst between the same neighbours: ambiguous, not paired
    two = mans[:2] + [{"kind": "yaw", "start_gps": None, "line": 9}] + mans[2:]
    named = named_manoeuvres(two, bursts, 300.0)
    assert [(r["source"], r["sce_line"]) for r in named] == [
        ("mag1b", 1), ("mag1b", None), ("mag1b", 3), ("sce", 2), ("sce", 9)]


def test_known_length_burst_on_the_switching_grid():
    t = np.arange(0.0, 800.0, 0.1)
    x = np.zeros((t.size, 1))
    on = (t >= 300.05) & (t < 480.05)
    x[on, 0] = square_wave_phase(t[on], 300.05, 12.0)
    x += 0.3 * np.random.default_rng(2).standard_normal(x.shape)
    tt, xx = local_cubic_detrend(t, x, 150.0, 650.0)
    inner = (tt >= 320.0) & (tt < 460.0)
    t0 = square_wave_switch_phase(tt[inner], xx[inner], 320.0 + np.arange(0.0, 6.0, 0.02), 12.0)
    a, b, fit = known_length_burst(tt, xx, t0, 230.0, 370.0, 30, 12.0)
    assert abs(a - 300.05) <= 0.07 and abs(b - 480.05) <= 0.07
    # with weight 1 the statistic is (Σ x s)² / Σ s² = n A² over the true span: 1800 samples of A = 1
    assert fit == pytest.approx(1800.0, rel=0.05)


@pytest.fixture(scope="module")
def demo_event_with_mag1b():
    """The demo mission's first event, in memory, with its MAG1B (2 Hz torquer currents and field)."""
    from cmoffset.config import load_config
    from cmoffset.simulate import simulate_event
    from cmoffset.simulate.mission import _mag1b_dataset, plan_mission

    cfg = load_config()
    specs, seeds, _, _ = plan_mission(cfg)
    acc, _, truth = simulate_event(dict(specs[0], keep_signals=True), np.random.default_rng(seeds[0]))
    pad = float(cfg["events"]["pad_s"])
    t = acc["time"].values
    acc = acc.isel(time=(t >= truth["start"] - pad) & (t <= truth["stop"] + pad))
    return cfg, acc, truth, _mag1b_dataset(truth, np.random.default_rng(0))


def _signed_layout(mag):
    """MAG1B with each torquer's signed current in its A branch and nothing in its B branch (the
    simulator wrote that before it wrote the flight layout, A ≥ 0 and B ≤ 0, as the real files do)."""
    cur = mag["mtq_current"].copy()
    for k in "123":
        signed = mag["mtq_current"].sel(torquer=f"{k}A") + mag["mtq_current"].sel(torquer=f"{k}B")
        cur.loc[{"torquer": f"{k}A"}] = signed
        cur.loc[{"torquer": f"{k}B"}] = 0.0
    return mag.assign(mtq_current=cur)


@pytest.mark.parametrize("layout", ["signed", "flight"])
def test_mag1b_timed_windows_on_the_demo(demo_event_with_mag1b, layout):
    cfg, acc, truth, mag = demo_event_with_mag1b
    if layout == "signed":
        mag = _signed_layout(mag)
    br = pd.DataFrame([{"start": truth["start"], "stop": truth["stop"]}])
    w = detect_windows(acc, br, cfg, mag_ds=mag)
    tw = sorted(truth["windows"], key=lambda x: x["start"])
    named = w.attrs["manoeuvres"]
    assert len(w) == len(tw) == len(named) and all(m["source"] == "mag1b" and m["cause"] is None for m in named)
    assert list(w["found_by"]) == ["mag1b"] * len(tw) and list(w["kind_from"]) == ["mag1b"] * len(tw)
    assert list(w["kind"]) == [x["kind"] for x in tw]                 # the commanded torque m × B
    bursts = np.array([m["start_gps"] for m in named])
    # half-cycles from the 2 Hz currents: the start within half a MAG1B sample of the burst's;
    # the phase from the 10 Hz ACC: within half an ACC sample and the 0.02 s grid of the truth
    assert np.max(np.abs(w["start"].to_numpy() - bursts)) <= 0.25
    assert np.max(np.abs(w["start"].to_numpy() - [x["start"] for x in tw])) <= 0.07
    assert np.max(np.abs(w["stop"].to_numpy() - [x["stop"] for x in tw])) <= 0.07
    # the blind ACC scan as the cross-check: its starts within their own uncertainty (half an ACC sample
    # and the phase grid, 0.07 s) and the burst's (half a MAG1B sample, 0.25 s) of the burst
    blind = [m[0] for g in w.attrs["merged"] for m in g["members"] if m[3] == "acc"]
    assert len(blind) == len(tw)
    assert np.max(np.abs(np.sort(blind) - bursts)) <= 0.25 + 0.07


def test_mag1b_bursts_of_the_flight_layout_with_inductive_torquers():
    """Flight MAG1B splits each torquer's current into its A (≥ 0) and B (≤ 0) branch: each alone a square
    wave on a box, whose local trend put the bursts' edges half a period or more off (seen with coil
    currents of time constant 0.15 s). Summed per axis they are the commanded wave: the same bursts as
    the signed currents, within half a 2 Hz sample and the coil's lag τ (the centroid of its response)."""
    from cmoffset.simulate import simulate_event
    from cmoffset.simulate.mission import _mag1b_dataset
    from cmoffset.estimator.windows import mag1b_bursts
    from cmoffset.timeutil import utc_to_gps

    tau = 0.15
    _, _, truth = simulate_event({"start_gps": utc_to_gps("2018-06-06T02:00:00"), "pad_s": 600.0,
                                  "keep_signals": True, "mtq_tau_s": tau}, np.random.default_rng(8))
    mag = _mag1b_dataset(truth, np.random.default_rng(0))
    span = [(truth["start"], truth["stop"])]
    assert float(mag["mtq_current"].sel(torquer=["1A", "2A", "3A"]).min()) >= 0.0     # the flight layout
    assert float(mag["mtq_current"].sel(torquer=["1B", "2B", "3B"]).max()) <= 0.0
    flight = mag1b_bursts(mag, span, 12.0, 180.0, 8.0, 60.0)
    signed = mag1b_bursts(_signed_layout(mag), span, 12.0, 180.0, 8.0, 60.0)
    tw = sorted(truth["windows"], key=lambda x: x["start"])
    assert flight == signed and len(flight) == len(tw)
    assert np.max(np.abs(np.array([b[0] for b in flight]) - [x["start"] for x in tw])) <= 0.25 + tau
    assert np.max(np.abs(np.array([b[1] for b in flight]) - [x["stop"] for x in tw])) <= 0.25 + tau
