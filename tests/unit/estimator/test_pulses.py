"""Thruster pulses inside MTQ sub-manoeuvres: torquer edges are not pulses.

Test signals are built directly: per window a square wave of period 12 s whose edges follow
the torquer's rise (a linear ramp over ``rise_s``, as cmoffset.simulate's ``mtq_rise_s``),
optionally through an instrument response that overshoots (a 3 Hz second-order low-pass,
damping 0.5: 16 % overshoot, the kind of edge a switch faster than the 10 Hz sampling leaves
after the instrument's own filtering), with an amplitude that drifts with the field
(±30 % over the window), the -ω̇ × d image of it in the linear channels, and white noise at
the simulated ACC1A levels times 0.1, 1 or 10.
"""

import numpy as np
import pytest
from scipy import ndimage, signal, stats

from cmoffset.estimator.pulses import (
    bridge_flagged,
    detect_pulses,
    detect_pulses_against_mtq,
    edge_template,
    mtq_square_wave_model,
    pulse_false_alarm_probability,
    pulse_intervals,
)
from cmoffset.estimator.signal_model import square_wave_edges

FS, T = 10.0, 12.0
LIN_ASD = np.array([1e-9, 1e-10, 1e-10])   # m/s²/√Hz, AF x, y, z (cmoffset.simulate.instruments)
ANG_ASD = np.array([5e-9, 1e-8, 1e-8])     # rad/s²/√Hz
D_AF = np.array([-99e-6, 45e-6, 97e-6])    # a CoM offset of the demo's size, m (AF)
K_MAD = 8.0
LIN = (0, 1, 2)                            # the linear columns of x


def edge_response(rise_s, ringing, dt=1e-3):
    """Unit step response of torquer (linear ramp over rise_s) and instrument: (tau, g)."""
    tau = np.arange(-1.0, 8.0, dt)
    g = np.clip(tau / rise_s, 0.0, 1.0) if rise_s > 0 else (tau >= 0).astype(float)
    if ringing:
        wn = 2 * np.pi * 3.0
        b, a = signal.bilinear([wn**2], [1, 2 * 0.5 * wn, wn**2], fs=1 / dt)
        g = signal.lfilter(b, a, g)
    return tau, g


def manoeuvre_signal(n_win, noise, rise_s, ringing, seed, duration=180.0, spacing=420.0):
    """(t, x (time, 6: lin xyz, ang xyz), windows, noise sd per column)."""
    rng = np.random.default_rng(seed)
    n = int((n_win * spacing + 600.0) * FS)
    t = 1000.0 + np.arange(n) / FS
    x = np.zeros((n, 6))
    tau, g = edge_response(rise_s, ringing)
    wins = []
    for i in range(n_win):
        # the window's edges anywhere between two samples (the estimated edges: 0.01 s grid)
        st = round(1300.0 + i * spacing + rng.uniform(0.0, 0.1), 2)
        edges = square_wave_edges(st, st + duration, T)
        levels = np.r_[0.0, np.where(np.arange(edges.size - 1) % 2 == 0, 1.0, -1.0), 0.0]
        sq = np.zeros(n)
        for k, e in enumerate(edges):
            sq += (levels[k + 1] - levels[k]) * np.interp(t - e, tau, g, left=0.0, right=g[-1])
        ax = int(rng.integers(3))
        wd = np.zeros(3)
        wd[ax] = rng.choice([-1.0, 1.0]) * 1e-5                 # rad/s², the manoeuvre axis
        wd[(ax + 1) % 3] = rng.uniform(-0.3, 0.3) * 1e-5       # a cross-coupled axis
        drift = 1.0 + 0.3 * np.sin(2 * np.pi * (t - st) / 500.0 + rng.uniform(0, 2 * np.pi))
        amp = np.concatenate([-np.cross(wd, D_AF), wd])
        x += (drift * sq)[:, None] * amp[None, :]
        wins.append({"start": st, "stop": st + duration})
    sd = np.concatenate([LIN_ASD, ANG_ASD]) * np.sqrt(FS / 2) * noise   # white: σ² = S fs / 2
    x += rng.standard_normal((n, 6)) * sd
    return t, x, wins, sd


def in_windows(t, wins):
    m = np.zeros(t.size, bool)
    for w in wins:
        m |= (t >= w["start"] - T / 2) & (t < w["stop"] + T / 2)
    return m


CASES = [(noise, rise, True) for noise in (0.1, 1.0, 10.0) for rise in (0.0, 0.05, 0.5)]
CASES += [(0.1, rise, False) for rise in (0.0, 0.05, 0.5)]


@pytest.mark.parametrize("noise,rise_s,ringing", CASES)
def test_no_false_alarms_at_torquer_edges(noise, rise_s, ringing):
    n_win = 12
    t, x, wins, _ = manoeuvre_signal(n_win, noise, rise_s, ringing, seed=int(100 * rise_s + 10 * noise) + ringing)
    inside = in_windows(t, wins)
    n_tests = inside.sum() * x.shape[1]          # sample x column tests inside the windows
    # the production threshold: erfc(8/√2) = 1.2e-15 per test, ~2e-10 expected over the
    # 12 windows, whose 99.9 % Poisson quantile is 0: not one false alarm
    flag, _ = detect_pulses_against_mtq(t, x, wins, FS, T, K_MAD, 2.1, margin_s=0.0, linear_columns=LIN)
    mu8 = n_tests * pulse_false_alarm_probability(K_MAD)
    assert flag[inside].sum() <= stats.poisson.ppf(0.999, mu8) == 0
    # a threshold low enough for noise to cross it: k = 4 gives 6.3e-5 per test, ~9 expected;
    # the count (flagged samples with margin 0, each at least one exceedance) stays below the
    # Poisson 99.9 % quantile -- so the edges leave nothing above the noise at any SNR
    k = 4.0
    flag4, _ = detect_pulses_against_mtq(t, x, wins, FS, T, k, 2.1, margin_s=0.0, linear_columns=LIN)
    mu4 = n_tests * pulse_false_alarm_probability(k)
    assert flag4[inside].sum() <= stats.poisson.ppf(0.999, mu4)
    if noise == 0.1:
        # what the plain running-median detector does here: the median of a 2 s stretch at an
        # edge lies half of it away on the drifting plateau, and an overshoot is no step --
        # it flags the edges (the test would catch a detector that ignores the model)
        plain = detect_pulses(x, FS, K_MAD, 2.1, margin_s=0.0)
        assert len(pulse_intervals(t, plain & inside)) >= n_win


@pytest.mark.parametrize("noise", [0.1, 1.0, 10.0])
@pytest.mark.parametrize("rise_s,ringing", [(0.0, True), (0.05, False), (0.5, True)])
def test_thruster_pulses_inside_windows_are_found(noise, rise_s, ringing):
    t, x, wins, sd = manoeuvre_signal(8, noise, rise_s, ringing, seed=7)
    rng = np.random.default_rng(11)
    pulses = []
    for w in wins:
        # one pulse on a torquer edge, one on a plateau: GRACE-FO size, 1e-7 m/s² (random
        # direction) and 1e-6 rad/s² about one axis, 0.1-1 s (cmoffset.simulate's pulses)
        for t0 in (w["start"] + 6.0 * rng.integers(1, 30) - 0.05, w["start"] + rng.uniform(10.0, 170.0)):
            m = (t >= t0) & (t < t0 + rng.uniform(0.1, 1.0))
            u = rng.standard_normal(3)
            ang = np.zeros(3)
            ang[rng.integers(3)] = rng.choice([-1.0, 1.0]) * 1e-6
            x[m] += np.concatenate([u / np.linalg.norm(u) * 1e-7, ang])
            pulses.append((m, np.concatenate([np.abs(u) / np.linalg.norm(u) * 1e-7, np.abs(ang)])))
    flag, model = detect_pulses_against_mtq(t, x, wins, FS, T, K_MAD, 2.1, margin_s=0.5, linear_columns=LIN)
    for m, a in pulses:
        # found when its largest per-column size is k + 4 noise sd (the remainder's sd is
        # σ (1 + π/40)^½): every one of its samples then crosses with probability Φ(4) each
        snr = np.max(a / (sd * np.sqrt(1 + np.pi / 40)))
        assert snr > K_MAD + 4          # true for these pulses at all three noise levels
        assert flag[m].all()
    # and nothing else: no flagged stretch away from the pulses (± the 0.5 s margin)
    near = ndimage.binary_dilation(np.any([m for m, _ in pulses], axis=0), np.ones(11, bool))
    assert not (flag & ~near).any()


def test_model_learns_the_edge_shape_and_leaves_the_noise():
    # one window, noise x 0.1, ringing edges: the remainder inside the window is the noise
    t, x, wins, sd = manoeuvre_signal(1, 0.1, 0.05, True, seed=3)
    w = wins[0]
    model, info = mtq_square_wave_model(t, x, w["start"], w["stop"], T, FS)
    assert info["edges_used"] == 31 and info["edges"].size == 31       # 180 s / 6 s + 1
    inside = in_windows(t, wins)
    r = (x - model)[inside]
    # the remainder holds the noise, the slow drift and the ideal end steps only: its
    # sample-to-sample differences are noise (sd √2 σ) -- at the edges as elsewhere; a
    # difference above 6 √2 σ has probability 2e-9 per test (3800 tests here)
    assert np.max(np.abs(np.diff(r, axis=0)) / (np.sqrt(2) * sd)) < 6.0


def test_edge_template_ignores_one_spoilt_edge():
    # 30 edges of a known shape, one of them carrying a pulse 1000 noise sd high
    rng = np.random.default_rng(0)
    grid = np.arange(-10, 30) / FS
    g_true = np.clip(grid / 0.3, 0, 1)
    C = rng.choice([-2.0, 2.0], size=(30, 1)) * np.ones((1, grid.size))
    Y = C * g_true + 0.01 * rng.standard_normal(C.shape)
    Y[7, 12:15] += 10.0
    g, n_used = edge_template(Y, C, 0.01, 8.0)
    assert n_used == 29
    # least squares over 29 edges with |c| = 2: sd 0.01 / (2 √29) = 9e-4 per grid point;
    # 5 sd over 40 points is crossed with probability 2e-5
    assert np.max(np.abs(g - g_true)) < 5 * 0.01 / (2 * np.sqrt(29))


def test_simulated_event_with_ramped_torquer_edges():
    """cmoffset.simulate: torquer current ramps over 0.05 s, instrument noise x 0.1 (the
    edges 1e4 noise sd high), the pointing control switched off and on at the bursts' ends,
    one thruster pulse inside a window and pulses between them."""
    from cmoffset.simulate import simulate_event

    acc, _, truth = simulate_event({"start_gps": 581_500_000.0 + 4 * 86400 * 3, "mtq_rise_s": 0.05,
                                    "noise_scale": 0.1, "thruster_inside_window": True},
                                   np.random.default_rng(4))
    t = acc["time"].values
    x = np.column_stack([acc["lin_acc"].values, acc["ang_acc"].values])
    wins = truth["windows"]
    flag, _ = detect_pulses_against_mtq(t, x, wins, FS, T, K_MAD, 2.1, margin_s=0.5, linear_columns=LIN)
    inside = in_windows(t, wins)
    true = np.zeros(t.size, bool)
    for p in truth["thruster_pulses"]:
        true |= (t >= p["start"]) & (t < p["stop"])
    assert any(p["inside_window"] is not None for p in truth["thruster_pulses"])
    for p in truth["thruster_pulses"]:
        m = (t >= p["start"]) & (t < p["stop"])
        if inside[m].any():
            assert flag[m].all()            # the pulse inside a window is found
    # nothing flagged inside the windows but the pulse (± its 0.5 s margin and a sample)
    near = ndimage.binary_dilation(true, np.ones(2 * 6 + 1, bool))
    assert not (flag & inside & ~near).any()


def test_median_remainders_equal_the_medians_written_out():
    """Both remainders against their definition, sample by sample: the centred median of
    ``size`` samples and the upper middle of the ``size - 1`` neighbours, ends padded by the
    nearest value; on data with many ties (rounded) and on continuous data."""
    from cmoffset.estimator.pulses import median_remainders

    rng = np.random.default_rng(7)
    size, k = 7, 3
    for x in (np.round(rng.normal(size=(60, 2)) * 1.5), rng.normal(size=(60, 2))):
        pad = np.concatenate([np.repeat(x[:1], k, 0), x, np.repeat(x[-1:], k, 0)])
        want_c, want_n = np.empty_like(x), np.empty_like(x)
        for i in range(x.shape[0]):
            w = pad[i:i + size]
            want_c[i] = np.median(w, axis=0)
            nb = np.sort(np.delete(w, k, axis=0), axis=0)
            want_n[i] = nb[k]                     # 6 neighbours: the upper of the two middle ones
        c, n = median_remainders(x, size)
        assert np.array_equal(c, x - want_c) and np.array_equal(n, x - want_n)
        c1, n1 = median_remainders(x[:, 0], size)
        assert np.array_equal(c1, c[:, 0]) and np.array_equal(n1, n[:, 0])


def test_pulses_found_but_square_wave_edges_kept():
    rng = np.random.default_rng(3)
    t = np.arange(0, 600.0, 0.1)
    sq = 1e-5 * np.where(np.mod(t, 12) < 6, 1.0, -1.0) * ((t > 100) & (t < 280))
    x = sq + 1e-8 * rng.standard_normal(t.size)
    x[4000:4003] += 5e-7  # a 0.3 s thruster pulse (50 sigma)
    flag = detect_pulses(x[:, None], FS, k_mad=8.0, margin_s=0.5)
    assert flag[4000:4003].all()
    assert not flag[:3900].any() and not flag[4110:].any()  # no square-wave edge flagged
    fixed = bridge_flagged(x[:, None], flag)
    # the pulse is gone: what is left is the 1e-8 noise (25 samples: < 5 sigma), not 5e-7
    assert np.max(np.abs(fixed[3990:4015, 0])) < 5e-8
