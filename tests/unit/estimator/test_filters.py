"""Butterworth cascade of paper section 2.1: response, phase and gaps."""

import numpy as np
import pytest
from scipy import signal

from cmoffset.errors import ConfigError
from cmoffset.estimator.filters import (
    apply_cascade,
    bridge_short_gaps,
    butterworth_cascade,
    cascade_response,
    contiguous_segments,
    detrend,
    group_delay_s,
)

FS = 10.0
PAPER = [{"btype": "highpass", "order": 3, "cutoff_hz": 0.030},
         {"btype": "highpass", "order": 5, "cutoff_hz": 0.040},
         {"btype": "lowpass", "order": 4, "cutoff_hz": 0.166}]


def butterworth_power_gain(f, fs=FS):
    """|H(f)|^2 of the paper's cascade: Butterworth prototypes through the bilinear
    transform (frequencies and cut-offs pre-warped, f -> fs/π tan(π f / fs))."""
    w = lambda x: fs / np.pi * np.tan(np.pi * np.asarray(x, float) / fs)  # noqa: E731
    fa = w(f)
    hp3 = 1.0 / (1.0 + (w(0.030) / fa) ** 6)
    hp5 = 1.0 / (1.0 + (w(0.040) / fa) ** 10)
    lp4 = 1.0 / (1.0 + (fa / w(0.166)) ** 8)
    return hp3 * hp5 * lp4


def test_cascade_response_at_83_mHz_and_stop_bands():
    sos = butterworth_cascade(PAPER, FS)
    assert sos.shape == (2 + 3 + 2, 6)  # ceil(order/2) sections per stage
    f = np.array([0.001, 1.0 / 12.0, 1.0])
    # zero-phase filtering (sosfiltfilt) has the amplitude response |H|^2
    g = np.real(cascade_response(sos, f, FS, zero_phase=True))
    expect = butterworth_power_gain(f)
    assert np.allclose(g, expect, rtol=1e-6)
    # 83 mHz: 0.99320 -- the paper's "amplitude almost unchanged"
    assert g[1] == pytest.approx(0.99320, abs=5e-5)
    # stop bands: 1 mHz (gravity gradient, drag) and 1 Hz (above the manoeuvre band)
    assert g[0] < 1e-24      # about (1/30)^6 (1/40)^10 = 1.3e-25
    assert g[2] < 5e-7       # about (0.166/1.03)^8 = 4.4e-7
    # the causal (single pass) amplitude is the square root of that
    assert np.allclose(np.abs(cascade_response(sos, f, FS, zero_phase=False)), np.sqrt(expect), rtol=1e-6)


def test_zero_phase_preserves_phase_causal_delays_by_group_delay():
    sos = butterworth_cascade(PAPER, FS)
    t = np.arange(0, 3000.0, 1 / FS)
    f0 = 1.0 / 12.0
    x = np.sin(2 * np.pi * f0 * t + 0.3)
    gain = np.real(cascade_response(sos, f0, FS, True))[0]
    y = apply_cascade(x, sos, zero_phase=True)
    mid = slice(5000, 25000)  # away from the transients
    # the slowest pole (|p| = 0.992 at 10 Hz: a 13 s time constant) leaves e^-39 of the start
    # transient 500 s in: what remains is rounding (30000 samples through 7 sections)
    tau_s = -1.0 / (FS * np.log(np.max(np.abs(signal.sos2zpk(sos)[1]))))
    assert np.exp(-500.0 / tau_s) < 1e-12
    assert np.max(np.abs(y[mid] - gain * x[mid])) < 1e-9
    yc = apply_cascade(x, sos, zero_phase=False)
    h = cascade_response(sos, f0, FS, False)[0]
    assert np.max(np.abs(yc[mid] - np.abs(h) * np.sin(2 * np.pi * f0 * t[mid] + 0.3 + np.angle(h)))) < 1e-9
    # the group delay is the delay of a narrow-band packet's envelope: a Gaussian-modulated
    # 83 mHz tone (σ_t = 200 s, bandwidth 0.8 mHz) through the causal cascade; its envelope
    # peak (Hilbert, parabolic sub-sample) moves by the group delay to ~ms (dispersion over
    # 0.8 mHz), 0.01 s = a tenth of a sample asked
    env = np.exp(-0.5 * ((t - 1500.0) / 200.0) ** 2)
    e = np.abs(signal.hilbert(apply_cascade(env * np.sin(2 * np.pi * f0 * t), sos, zero_phase=False)))
    i = int(np.argmax(e))
    frac = 0.5 * (e[i - 1] - e[i + 1]) / (e[i - 1] - 2 * e[i] + e[i + 1])
    assert group_delay_s(sos, f0, FS) == pytest.approx(t[i] + frac / FS - 1500.0, abs=0.01)


def test_bad_cascade_is_named():
    with pytest.raises(ConfigError, match=r"filters.cascade\[0\]"):
        butterworth_cascade([{"btype": "highpass", "order": 3, "cutoff_hz": 6.0}], FS)
    with pytest.raises(ConfigError, match="filters.cascade"):
        butterworth_cascade([], FS)
    with pytest.raises(ConfigError, match="filters.detrend"):
        detrend(np.zeros(10), "quadratic")


def test_detrend_removes_a_line_exactly():
    t = np.arange(100.0)
    x = np.column_stack([3.0 + 0.5 * t, -2.0 * t])
    assert np.max(np.abs(detrend(x, "linear"))) < 1e-12
    assert np.max(np.abs(detrend(x, "constant").mean(axis=0))) < 1e-12


def test_segments_and_bridging():
    t = np.arange(0, 100.0, 0.1)
    t = np.delete(t, np.r_[200:203, 600:700])  # 0.4 s gap (bridged) and a 10 s gap (split)
    v = np.sin(t)[:, None] * np.ones((1, 2))
    tb, vb, bridged = bridge_short_gaps(t, v, FS, max_gap_s=1.0)
    assert bridged.sum() == 3 and np.allclose(np.diff(tb)[:590], 0.1)
    # linear interpolation across h = 0.4 s: error <= h^2/8 max|sin''| = 0.02
    assert np.max(np.abs(vb[bridged] - np.sin(tb[bridged])[:, None])) <= 0.4**2 / 8
    segs = contiguous_segments(tb, FS, gap_starts=[59.95], gap_stops=[70.0])
    assert [s.stop - s.start for s in segs] == [600, 300]
