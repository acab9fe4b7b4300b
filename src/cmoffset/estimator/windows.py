"""Sub-manoeuvre windows: where the SCE log and MAG1B say a manoeuvre is, then from the ACC1A alone.

Inside each CoM calibration campaign (its span in the SCE, :mod:`cmoffset.io.sce`) the MTQ square wave (period ``windows.period_s`` = 12 s,
83 mHz) drives the satellite about one axis for ``windows.duration_s`` = 180 s. Detection:

1. the angular accelerations are band-passed with the cascade of :mod:`cmoffset.estimator.filters`
   (per contiguous segment) and demodulated at f0 = 1/period (lock-in: multiply by
   exp(-2πi f0 t), average over two periods); the envelope 2|z| per AF axis;
2. the noise scale of the envelope is taken from its 25 % quantile over all the data
   (a Rayleigh variable: q25 = 0.7585 σ), so it is robust whether a bracket holds one
   sub-manoeuvre or seven; a sub-manoeuvre holds its amplitude for the whole duration,
   a thruster pulse or a filter transient for about one lock-in average, so the
   combined SNR is first passed through a grey opening over ``windows.min_duration_s``
   - 2 periods (sub-manoeuvres from that length on survive it, whatever their nominal
   length; pulses neither form windows nor raise the half-of-local-maximum threshold
   that masks a neighbouring sub-manoeuvre); samples inside a bracket with that steady
   SNR > ``windows.min_snr`` σ (and > half its maximum within ± 4 periods, so that a weak
   burst a couple of minutes from a strong one is kept) form candidate windows, split
   where the dominant axis changes for longer than min(0.3 ``duration_s``, 0.9
   ``min_duration_s``) (shorter stretches, where a cross-coupled axis leads, stay with
   their neighbour);
3. edges are refined on the raw ω̇ minus a local cubic trend (slow torques and biases
   removed, the burst's sharp edges intact), all three axes together (the
   cross-coupled axes follow the slowly turning field and may change sign within a
   window): the square wave's switching phase t0 by a matched-filter grid search (0.02 s),
   then the burst as the run of half-cycles on the grid t0 + k T/2 whose mean amplitude
   vector is large — of the nominal length ``windows.duration_s`` when the run is within
   two half-cycles of it; a half-cycle emptied by a data gap does not end the run; a
   candidate is refined as a whole (a burst of any length is one run) and what its run
   leaves over on either side is refined in turn;
4. a window shorter than ``min_duration_s`` (less half a period), whose half-cycles do
   not keep the square wave's sign above their noise (``refine_edges`` with ``min_snr``),
   or whose envelope is not steady (q25/q75 of the envelope inside it < 1/2, see
   ``envelope_steadiness``) is rejected as a transient.

The AF axis of the dominant angular acceleration gives the response through the AF->SRF mapping
(``af_to_srf``): roll = SRF X, pitch = SRF Y, yaw = SRF Z. The windows are counted per SOE
bracket (logged, ``attrs["windows_per_bracket"]``); when MAG1B is given, the square-wave
bursts of its torquer currents are found the same way (:func:`mag1b_bursts`) and compared
with the windows -- counts, edge differences, either side's unmatched ones -- in the log
and ``attrs["mag1b"]`` (:func:`compare_with_mag1b`).

Where a record names a manoeuvre the ACC is searched there first (:func:`detect_windows`,
``windows.search_records``): each MAG1B burst (its half-cycles from the currents, its phase from
the ACC within half a 2 Hz sample) and each logged start (the log's minute ± a period, the start
of the known length that fits best, :func:`known_length_burst`), at the threshold of one trial
(:mod:`cmoffset.estimator.known_epochs`: χ²₆ of the lock-in over the known span, false-alarm rate
``windows.known_epoch_false_alarm``) instead of the blind scan's ``min_snr``. The blind scan above
stays: for events without a record, and as the cross-check. Then:

5. one stretch, one window: detections that overlap are one manoeuvre
   (:func:`merge_overlapping_windows`), kept as the span the square wave fits best (2 ln Λ,
   :func:`square_wave_fit_statistic`), or as a MAG1B burst placed it;
6. the kind is the commanded torque's (m × B of the MAG1B coil and field,
   :func:`torquer_command`), else the log's, else the response's (:func:`label_kinds`); the
   response stays beside it (``response_axis``);
7. what became of each named manoeuvre -- its window, or the cause: data gap, not found in the
   ACC -- is in ``attrs["manoeuvres"]`` (:func:`manoeuvre_outcomes`).
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd
from scipy import ndimage

from cmoffset.estimator import filters as flt
from cmoffset.estimator import known_epochs as ke
from cmoffset.estimator.known_epochs import lockin_mean
from cmoffset.estimator.pairing import pair_by_start  # noqa: F401 (re-exported)
from cmoffset.estimator.signal_model import square_wave_phase
from cmoffset.estimator.window_table import (  # noqa: F401 (windows.csv: re-exported)
    COLUMNS,
    CSV_NOTE,
    LEGACY_COLUMNS,
    read_windows_csv,
    with_window_columns,
    write_windows_csv,
)
from cmoffset.config import with_defaults
from cmoffset.frames import AXES, srf_from_af_matrix

log = logging.getLogger(__name__)

KINDS_SRF = ("roll", "pitch", "yaw")  # rotation about SRF X, Y, Z
#: MAG1B torquer coils -> the SRF axis of their dipole (torquer 1 X, 2 Y, 3 Z; the A and B coils of
#: one torquer along the same axis). Assumed, as the simulator writes MAG1B: not confirmed against
#: flight documentation.
COIL_AXIS_SRF = {"1A": 0, "1B": 0, "2A": 1, "2B": 1, "3A": 2, "3B": 2}
#: ``found_by``, the strongest record first: a torquer burst, the log's time, the blind ACC scan
FOUND_BY_RANK = ("mag1b", "sce", "acc")


def kind_of_af_axis(af_axis: str, af_to_srf: dict | None = None) -> str:
    """roll | pitch | yaw for a rotation about the given AF axis (via the frame mapping).

    The kind is that of the SRF axis (X roll, Y pitch, Z yaw) the AF axis maps to.

    Parameters
    ----------
    af_axis : {"x", "y", "z"}
        The AF axis of the rotation.
    af_to_srf : dict, optional
        The AF->SRF mapping (config ``af_to_srf``, :func:`cmoffset.frames.srf_from_af_matrix`);
        default the GRACE convention (X_AF = Y_SRF: AF x is pitch).

    Returns
    -------
    str
        "roll", "pitch" or "yaw".
    """
    R = srf_from_af_matrix(af_to_srf)
    j = AXES.index(af_axis)
    return KINDS_SRF[int(np.argmax(np.abs(R[:, j])))]


def lockin_envelope(x, t, f0_hz: float, fs_hz: float, avg_s: float) -> np.ndarray:
    """Amplitude of the f0 component of ``x``: 2 |moving average of x e^(-2πi f0 t)|.

    The phase is taken from ``t[0]``; the moving average runs over round(avg_s fs) samples,
    ends padded by the nearest value.

    Parameters
    ----------
    x : array_like, shape (time, n)
        Data on a uniform grid (e.g. band-passed angular accelerations, rad/s²).
    t : array_like, shape (time,)
        Sample times (s).
    f0_hz : float
        Demodulation frequency (Hz; 1/period, 83 mHz).
    fs_hz : float
        Sampling rate (Hz).
    avg_s : float
        Length of the moving average (s; two periods in :func:`detect_windows`).

    Returns
    -------
    ndarray, shape (time, n)
        The envelope: the amplitude of a sinusoid at f0 (unit of ``x``).

    Raises
    ------
    ValueError
        When ``x`` is not two-dimensional with one row per epoch of ``t``.
    """
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[0] != np.size(t):
        raise ValueError(f"lockin_envelope: x has shape {x.shape}; expected (time, n) with time = {np.size(t)}")
    return 2.0 * np.abs(lockin_mean(x, t, f0_hz, fs_hz, avg_s))


def _runs(mask):
    d = np.diff(np.concatenate([[0], np.asarray(mask, int), [0]]))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def square_wave_switch_phase(t, x, grid, period_s: float, circular: bool = False) -> float:
    """The switching phase t0 of a square wave in ``x``: the matched filter over a grid of phases.

    For each t0 of the grid the correlations of the unbounded square wave
    (:func:`cmoffset.estimator.signal_model.square_wave_phase`) with every column are squared and
    summed, Σ_a (Σ_k x_a(t_k) s_t0(t_k))²: insensitive to a column changing sign within the data
    (cross-coupled axes follow the slowly turning field). The sampled wave is the same for every
    t0 between two samples, so the middle of the plateau of maximal correlation is taken (the
    edge to within half a sample).

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (s), the burst's interior.
    x : array_like, shape (time, n)
        The data there, free of slow trends (:func:`local_cubic_detrend`).
    grid : array_like
        The candidate phases t0 (s), ascending: a half period of them (the wave's sign is not
        determined), or a short span around a known switch.
    period_s : float
        Period of the square wave (s).
    circular : bool, optional
        The grid steps evenly over one half period, so that its ends are neighbours (t0 and
        t0 + T/2 switch alike): a plateau may run across them. Default False.

    Returns
    -------
    float
        t0 (s); with ``circular`` it may lie up to half a plateau outside the grid.
    """
    grid = np.asarray(grid, float)
    x = np.asarray(x, float)
    corr = np.array([np.sum((square_wave_phase(t, g, period_s) @ x) ** 2) for g in grid])
    i = int(np.argmax(corr))
    top = corr >= corr[i] * (1.0 - 1e-9)
    n = grid.size
    if circular and n > 1 and not top.all():
        # the plateau of the sampled wave (e.g. 0.5 s wide at 2 Hz) may run across the grid's ends
        step = float(grid[1] - grid[0])
        left = right = 0
        while top[(i - left - 1) % n]:
            left += 1
        while top[(i + right + 1) % n]:
            right += 1
        return float(grid[i] + 0.5 * (right - left) * step)
    a_, b_ = i, i
    while a_ > 0 and top[a_ - 1]:
        a_ -= 1
    while b_ < n - 1 and top[b_ + 1]:
        b_ += 1
    return float(0.5 * (grid[a_] + grid[b_]))


def known_length_burst(t, x, t0: float, lo: float, hi: float, n_half: int, period_s: float, weights=None):
    """The burst of ``n_half`` half-cycles on the switching grid t0 + k T/2, starting in [lo, hi], that fits best.

    The maximum-likelihood start of a square wave of known length and phase: over the grid's
    starts k, the one with the largest Σ_a 2 ln Λ_a of :func:`square_wave_fit_statistic` (eq.
    sw-fit, each axis's amplitude drifting linearly over the span). The half-cycles add coherently
    (their signed means must follow the amplitude), so a half-cycle of noise at either end costs what a half-cycle of the burst brings:
    unlike a run of half-cycles whose amplitude exceeds a level, it does not drift by half a
    period, or lose the burst's first minute, when the burst is weak.

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (s).
    x : array_like, shape (time, n)
        The data, free of slow trends (:func:`local_cubic_detrend`).
    t0 : float
        A switch of the square wave (s; :func:`square_wave_switch_phase`).
    lo, hi : float
        The range of starts searched (s).
    n_half : int
        The burst's length in half-periods.
    period_s : float
        Period T (s).
    weights : array_like, shape (n,), optional
        Inverse noise variance per column; default 1.

    Returns
    -------
    start, stop : float
        The best burst (s); NaN when the range holds no start with data.
    fit : float
        Its Σ_a 2 ln Λ_a (with ``weights`` the inverse noise variance per sample); NaN likewise.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    w = np.ones(x.shape[1]) if weights is None else np.asarray(weights, float)
    half = period_s / 2
    k0 = int(np.ceil((lo - t0) / half - 1e-9))
    k1 = int(np.floor((hi - t0) / half + 1e-9))
    if k1 < k0:
        return float("nan"), float("nan"), float("nan")
    edges = t0 + half * np.arange(k0, k1 + n_half + 1)
    sq = square_wave_phase(t, t0, period_s)
    j = np.searchsorted(edges, t, side="right") - 1
    inside = (j >= 0) & (j < edges.size - 1)
    # per half-cycle: Σ x s and Σ x s τ, the sample count, Σ τ, Σ τ² (τ = t - t0, in half periods),
    # so that each start's fit with a linearly drifting amplitude (eq. sw-fit) is a few differences
    tau = (t - t0) / half
    nh = edges.size - 1
    c0 = np.zeros((nh, x.shape[1]))
    c1 = np.zeros((nh, x.shape[1]))
    mom = np.zeros((nh, 3))
    xs = x[inside] * sq[inside][:, None]
    np.add.at(c0, j[inside], xs)
    np.add.at(c1, j[inside], xs * tau[inside][:, None])
    np.add.at(mom, j[inside], np.stack([np.ones(inside.sum()), tau[inside], tau[inside] ** 2], axis=1))

    def windowed(c):
        cc = np.concatenate([np.zeros((1,) + c.shape[1:]), np.cumsum(c, axis=0)])
        n_k = k1 - k0 + 1
        return cc[n_half:n_half + n_k] - cc[:n_k]

    S0, S1, M = windowed(c0), windowed(c1), windowed(mom)
    N, M1, M2 = M[:, 0], M[:, 1], M[:, 2]
    det = N * M2 - M1 ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        # bᵀ G⁻¹ b per axis, G = [[N, M1], [M1, M2]], b = (S0, S1)
        energy = (M2[:, None] * S0 ** 2 - 2 * M1[:, None] * S0 * S1 + N[:, None] * S1 ** 2) / det[:, None]
    fit = np.where((N > 2) & (det > 0), np.sum(w * energy, axis=1), -np.inf)
    if not np.any(np.isfinite(fit)):
        return float("nan"), float("nan"), float("nan")
    k = int(np.argmax(fit))
    start = float(edges[k])
    return start, start + n_half * half, float(fit[k])


def refine_edges(t, x, start0: float, stop0: float, period_s: float, search_s: float = 30.0,
                 duration_s: float | None = None, min_snr: float | None = None):
    """Onset and end of a square-wave burst in ``x`` near the coarse [start0, stop0].

    The MTQ square wave switches sharply, and the burst begins and ends with a switch, so
    its edges lie on the grid t0 + k T/2 of the square wave's switching times. A local cubic
    trend (slow torques, biases) over the stretch ± (search_s + T) is removed first. The phase t0
    is found by a 0.02 s grid search of Σ (x·sq)² over the burst's interior (matched filter, all
    axes together: insensitive to an axis changing sign within the window); then every
    half-cycle of the grid gets its mean amplitude h_k = |mean(x·sq)|, and the burst is the
    contiguous run of half-cycles with h_k above half the interior's median (a half-cycle
    emptied by a data gap does not end it). When the run's length is within two half-cycles of
    ``duration_s``, the run of exactly that length with the largest summed amplitude is taken.
    With ``min_snr``, a run is no burst (amplitude NaN) when the median over it of |d_k|, d_k the
    mean of two neighbouring sign-corrected half-cycle means (a level alternating with the square
    wave's sign cancels in it), is not above ``min_snr`` / 2 times that of noise, 1.54 σ_h / √2
    (σ_h from the lower quartile of the half-cycles outside the run).

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (GPS s).
    x : array_like, shape (time,) or (time, n)
        Data holding the burst (e.g. raw angular accelerations, rad/s², or MAG1B currents).
    start0, stop0 : float
        Coarse start and stop of the burst (GPS s).
    period_s : float
        Period T of the square wave (s).
    search_s : float, optional
        How far beyond [start0, stop0] the edges are searched (s; default 30).
    duration_s : float, optional
        Nominal burst length (s; ``windows.duration_s``); None: no snapping to it.
    min_snr : float, optional
        The square-wave test above; None: no test.

    Returns
    -------
    start, stop : float
        The burst's first and last switch (GPS s); ``start0``, ``stop0`` when no burst is found.
    amplitude : float
        The median half-cycle amplitude over the interior (unit of ``x``); NaN when there is no
        burst.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    half = period_s / 2
    # local cubic trend (slow torques, biases) from the stretch around the burst; the
    # square wave over whole periods is nearly orthogonal to it
    t, x = local_cubic_detrend(t, x, start0 - search_s - period_s, stop0 + search_s + period_s)
    inner = (t >= start0 + period_s) & (t < stop0 - period_s)
    if inner.sum() < 10:
        inner = (t >= start0) & (t < stop0)
    t0 = square_wave_switch_phase(t[inner], x[inner], np.arange(0.0, half, 0.02), period_s, circular=True)
    k0 = int(np.floor((start0 - search_s - t0) / half))
    k1 = int(np.ceil((stop0 + search_s - t0) / half))
    edges = t0 + half * np.arange(k0, k1 + 1)
    sq = square_wave_phase(t, t0, period_s)
    h = np.full(edges.size - 1, np.nan)
    a_vec = np.full((edges.size - 1, x.shape[1]), np.nan)
    for k in range(edges.size - 1):
        m = (t >= edges[k]) & (t < edges[k + 1])
        if m.sum() >= 0.5 * half * (1.0 / np.median(np.diff(t))):
            a_vec[k] = np.mean(x[m] * sq[m][:, None], axis=0)
            h[k] = np.linalg.norm(a_vec[k])
    mid = 0.5 * (edges[:-1] + edges[1:])
    interior = (mid > start0 + period_s) & (mid < stop0 - period_s) & np.isfinite(h)
    if not interior.any():
        interior = (mid > start0) & (mid < stop0) & np.isfinite(h)
    if not interior.any():
        return start0, stop0, float("nan")
    ref = float(np.median(h[interior]))
    on = np.nan_to_num(h, nan=-np.inf) > 0.5 * ref
    # the run of "on" half-cycles that holds the interior's centre
    centre = int(np.argmin(np.abs(mid - 0.5 * (start0 + stop0))))
    if not on[centre]:
        cands = np.nonzero(on & interior)[0]
        if cands.size == 0:
            return start0, stop0, float("nan")
        centre = int(cands[np.argmin(np.abs(cands - centre))])
    # a half-cycle without enough samples (a data gap) is unknown, not "off": the run goes
    # on across it when an "on" half-cycle follows (the burst does not stop for a gap)
    gap = ~np.isfinite(h)
    a = centre
    while a > 0 and (on[a - 1] or gap[a - 1]):
        a -= 1
    b = centre
    while b < on.size - 1 and (on[b + 1] or gap[b + 1]):
        b += 1
    while a < centre and gap[a]:
        a += 1
    while b > centre and gap[b]:
        b -= 1
    n_run = b - a + 1
    # the run must be a square wave: its sign-corrected half-cycle means a_k keep their sign,
    # so the mean of two neighbours d_k = (a_k + a_k+1) / 2 keeps the amplitude, while a level
    # (e.g. the pointing control reacting to a thruster pulse) alternates with the square
    # wave's sign and cancels in it. Noise: σ_h per component of a_k, from the half-cycles
    # outside the run (|a_k| there the norm of 3 Gaussian means: a Maxwell variable, lower
    # quartile 1.10 σ_h), so |d_k| of noise has the median 1.54 σ_h / √2. A burst's median
    # |d_k| over the run (robust to the few half-cycles a pulse spoils) stands min_snr / 2
    # times above that (the envelope's SNR min_snr averages 2 periods = 4 half-cycles)
    out = np.isfinite(h) & ((np.arange(h.size) < a) | (np.arange(h.size) > b))
    if min_snr is not None and out.sum() >= 4 and b > a:
        sigma_h = float(np.quantile(h[out], 0.25)) / 1.10
        d = np.linalg.norm(0.5 * (a_vec[a:b] + a_vec[a + 1:b + 1]), axis=1)
        d = d[np.isfinite(d)]
        if d.size and not np.median(d) > 0.5 * float(min_snr) * 1.54 * sigma_h / np.sqrt(2.0):
            return start0, stop0, float("nan")
    if duration_s and abs(n_run - round(duration_s / half)) <= 2:
        # nominal length (paper Table 1): the run of that many half-cycles with the largest
        # summed amplitude (a matched filter on the half-cycle amplitudes)
        n = int(round(duration_s / half))
        hh = np.nan_to_num(h, nan=0.0)
        c = np.concatenate([[0.0], np.cumsum(hh)])
        lo, hi = max(0, a - 3), min(h.size - n, a + 3)
        if hi >= lo:
            a = lo + int(np.argmax([c[i + n] - c[i] for i in range(lo, hi + 1)]))
            b = a + n - 1
    return float(edges[a]), float(edges[b + 1]), ref


def local_cubic_detrend(t, x, lo: float, hi: float):
    """The stretch [lo, hi) of ``x`` less its least-squares cubic in time.

    Slow torques and biases are removed, the sharp edges of a square-wave burst kept: over
    whole periods the square wave is nearly orthogonal to a cubic.

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (s).
    x : array_like, shape (time, n)
        The data.
    lo, hi : float
        The stretch (s).

    Returns
    -------
    t, x : ndarray
        The times in [lo, hi) and the data there less its cubic trend (unit of ``x``); as they
        are when the stretch holds fewer than 4 samples.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    loc = (t >= lo) & (t < hi)
    t, x = t[loc], x[loc]
    if t.size < 4:
        return t, x
    tc = (t - t.mean()) / max(np.ptp(t), 1.0)
    V = np.vander(tc, 4)
    return t, x - V @ np.linalg.lstsq(V, x, rcond=None)[0]


def square_wave_fit_statistic(t, x, start: float, stop: float, period_s: float, weights=None,
                              drift: bool = True) -> np.ndarray:
    """How well a square-wave burst on [start, stop) explains ``x``: 2 ln Λ per axis.

    The burst model is x_a(t) = (A_a + B_a τ) s(t) + noise, s the unit square wave switching at
    ``start`` (+1 for the first half-period, :func:`cmoffset.estimator.signal_model.square_wave_phase`)
    and zero outside [start, stop), τ the time from the span's middle: the amplitude of each axis
    may drift linearly over the span (the cross-coupled axes follow the slowly turning field, and
    the roll of a low-latitude yaw, m_y B_z, passes through zero where B_z does); A_a, B_a fitted
    by least squares. Against noise alone (white, variance 1/w_a per sample) twice the
    log-likelihood ratio is the energy of x_a projected on {s, τ s}:

        2 ln Λ_a = w_a bᵀ G⁻¹ b,  b = (Σ x_a s, Σ x_a τ s),  G = [[Σ s², Σ τ s²], [Σ τ s², Σ τ² s²]]   (sw-fit)

    (without ``drift``: w_a (Σ x_a s)² / Σ s²). For a burst of amplitude A and length L it grows
    as A² L over the true span and falls for a span that is shifted (by half a period: T/2 of noise
    in, T/2 of signal out), cut short (A² (L - ΔL)) or too long (A² L² / (L + ΔL)): of several
    spans over one burst, the true one has the largest Σ_a 2 ln Λ_a. ``x`` should be free of slow
    trends (:func:`local_cubic_detrend`).

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (s).
    x : array_like, shape (time, n)
        The data (e.g. angular accelerations less their local trend, rad/s²).
    start, stop : float
        The span of the burst (s); ``start`` is a switch of the square wave.
    period_s : float
        Period of the square wave (s).
    weights : array_like, shape (n,), optional
        w_a, the inverse noise variance of each column (its unit: 1 / unit of ``x`` squared);
        default 1.
    drift : bool, optional
        Let each axis's amplitude drift linearly over the span; default True.

    Returns
    -------
    ndarray, shape (n,)
        2 ln Λ_a per column (dimensionless with ``weights`` the inverse noise variance); zeros
        when the span holds no sample.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    w = np.ones(x.shape[1]) if weights is None else np.asarray(weights, float)
    m = (t >= start) & (t < stop)
    if not m.any():
        return np.zeros(x.shape[1])
    s = square_wave_phase(t[m], start, period_s)
    if not drift or m.sum() < 3:
        return w * (s @ x[m]) ** 2 / float(s @ s)
    tau = (t[m] - 0.5 * (start + stop)) / max(0.5 * (stop - start), 1e-9)
    U = np.stack([s, tau * s], axis=1)
    b = U.T @ x[m]
    return w * np.einsum("ka,ka->a", b, np.linalg.solve(U.T @ U, b))


def _merged_window(members, t, ang, period_s, duration_s, search, weights, af_to_srf, snr, merges) -> dict:
    """The one window of a group of overlapping detections (:func:`merge_overlapping_windows`)."""
    lo = min(float(r["start"]) for r in members)
    hi = max(float(r["stop"]) for r in members)
    tt, xx = local_cubic_detrend(t, ang, lo - search - 2 * period_s, hi + search + 2 * period_s)
    spans = [(float(r["start"]), float(r["stop"])) for r in members]
    found = [str(r.get("found_by") or "acc") for r in members]
    st, sp, amp = refine_edges(t, ang, lo, hi, period_s, search_s=search, duration_s=duration_s)
    if np.isfinite(amp) and sp > st:
        spans.append((float(st), float(sp)))
        found.append("acc")
        # and the burst of the nominal length on that switching grid that fits best
        n_half = int(round(duration_s / (period_s / 2)))
        ks, kp, _ = known_length_burst(tt, xx, st, lo - search, max(lo - search, hi + search - duration_s), n_half,
                                       period_s, weights)
        if np.isfinite(ks):
            spans.append((ks, kp))
            found.append("acc")
    fit = [float(np.sum(square_wave_fit_statistic(tt, xx, a, b, period_s, weights))) for a, b in spans]
    by_mag = [k for k, fb in enumerate(found) if fb == "mag1b"]
    best = max(by_mag, key=lambda k: fit[k]) if by_mag else int(np.argmax(fit))
    a, b = spans[best]
    ax = int(np.argmax(square_wave_fit_statistic(tt, xx, a, b, period_s, weights)))
    kind = kind_of_af_axis(AXES[ax], af_to_srf)
    score = max(float(r["score"]) for r in members)
    if snr is not None:
        inwin = (t >= a) & (t < b)
        if inwin.any():
            score = float(np.median(np.asarray(snr)[inwin, ax]))
    row = dict(members[min(best, len(members) - 1)])
    # the strongest record that placed a member: the torquer's, the log's, the blind scan's
    found_by = min(found, key=FOUND_BY_RANK.index)
    row.update(kind=kind, response_axis=kind, axis=AXES[ax], start=a, stop=b, score=score, kind_from="acc",
               found_by=found_by)
    merges.append({"kept": [a, b, kind],
                   "members": [[float(r["start"]), float(r["stop"]), str(r["kind"]), str(r.get("found_by") or "acc")]
                               for r in members],
                   "fit": fit})
    log.info("windows %s overlap: one manoeuvre, kept %.1f-%.1f (%s, found by %s; square-wave fit 2 ln L %s)",
             ", ".join(f"{m[3]} {m[2]} {m[0]:.1f}-{m[1]:.1f}" for m in merges[-1]["members"]), a, b, kind, found_by,
             ", ".join(f"{v:.0f}" for v in fit))
    return row


def overlapping_groups(starts, stops) -> list[list[int]]:
    """The windows that share data, grouped: each group a chain of spans that overlap.

    Parameters
    ----------
    starts, stops : array_like
        The spans (s).

    Returns
    -------
    list of list of int
        The positions of the spans, in groups sorted by start; a span that overlaps none is a
        group of one. Spans that only touch (one's stop the other's start) do not overlap.
    """
    order = np.argsort(np.asarray(starts, float), kind="stable")
    groups, end = [], -np.inf
    for i in order:
        if groups and float(starts[i]) < end:
            groups[-1].append(int(i))
            end = max(end, float(stops[i]))
        else:
            groups.append([int(i)])
            end = float(stops[i])
    return groups


def merge_overlapping_windows(windows: pd.DataFrame, t, ang, period_s: float, duration_s: float,
                              weights=None, af_to_srf: dict | None = None, snr=None):
    """One window per stretch of data: detections that overlap are one manoeuvre.

    Each group of overlapping windows (:func:`overlapping_groups`) becomes the one span the
    square wave fits best (largest Σ_a 2 ln Λ_a, :func:`square_wave_fit_statistic`, on the
    angular accelerations less their local cubic trend): of the members' spans and of the
    burst that :func:`refine_edges` finds over their union. A member placed by a MAG1B burst (the
    commanded currents: ``found_by`` ``mag1b``) is kept as it is: the torquer's own record of
    the manoeuvre beats a fit. The kept window's ``found_by`` is the strongest record among the
    members (:data:`FOUND_BY_RANK`). The kept window's ``axis`` and ``response_axis`` are those of the
    largest 2 ln Λ_a over its span, its ``kind`` the response's (:func:`label_kinds` may label
    it by the torquer or the log afterwards). Repeated until no two windows overlap. A window on
    its own (not placed by MAG1B) gets the same choice between its span and the best-fitting burst
    of the nominal length on its switching grid (:func:`known_length_burst`), and is recorded in
    ``merges`` when that moves it.

    Parameters
    ----------
    windows : pandas.DataFrame
        The detections (:data:`COLUMNS`; ``start``, ``stop`` GPS s).
    t : array_like, shape (time,)
        ACC1A times (GPS s).
    ang : array_like, shape (time, 3)
        The angular accelerations (AF, rad/s²).
    period_s, duration_s : float
        Period and nominal length of the square wave (s).
    weights : array_like, shape (3,), optional
        Inverse noise variance per AF axis (:func:`square_wave_fit_statistic`); default 1.
    af_to_srf : dict, optional
        The AF->SRF mapping (:func:`kind_of_af_axis`).
    snr : array_like, shape (time, 3), optional
        The lock-in SNR per AF axis: a merged window's ``score`` is its median over the span
        on the window's axis; without it the members' largest score.

    Returns
    -------
    windows : pandas.DataFrame
        The windows, none overlapping another, sorted by start (the columns of ``windows``).
    merges : list of dict
        One per merged group (or moved window): ``kept`` [start, stop, kind], ``members``
        ([start, stop, kind, found_by] each) and ``fit`` (Σ 2 ln Λ of each member's span and,
        last, of the union's refined burst and of the best burst of the nominal length).
    """
    out = pd.DataFrame(windows).reset_index(drop=True)
    merges = []
    t = np.asarray(t, float)
    ang = np.asarray(ang, float)
    search = min(60.0, duration_s / 3)

    def merge_groups(out):
        while len(out) > 1:
            groups = overlapping_groups(out["start"].to_numpy(float), out["stop"].to_numpy(float))
            if all(len(g) == 1 for g in groups):
                break
            rows = []
            for g in groups:
                members = out.loc[g].to_dict("records")
                if len(members) == 1:
                    rows.append(members[0])
                    continue
                rows.append(_merged_window(members, t, ang, period_s, duration_s, search, weights, af_to_srf,
                                           snr, merges))
            out = pd.DataFrame(rows, columns=out.columns).sort_values("start").reset_index(drop=True)
        return out

    out = merge_groups(out)
    # a window on its own gets the same choice: its span or the burst of the nominal length on its
    # switching grid that fits better (a weak burst's run of half-cycles may lose its first minute)
    rows = []
    for r in out.to_dict("records"):
        if str(r.get("found_by") or "acc") != "mag1b":
            trial = []
            new = _merged_window([r], t, ang, period_s, duration_s, search, weights, af_to_srf, snr, trial)
            if abs(new["start"] - float(r["start"])) > 1e-6 or abs(new["stop"] - float(r["stop"])) > 1e-6:
                merges += trial
                r = new
        rows.append(r)
    if rows:
        out = merge_groups(pd.DataFrame(rows, columns=out.columns).sort_values("start").reset_index(drop=True))
    return out, merges


def _bracket_records(brackets):
    if brackets is None:
        return []
    if hasattr(brackets, "to_dict"):
        return [(float(r["start"]), float(r["stop"])) for r in brackets.to_dict("records")]
    return [(float(a), float(b)) for a, b in brackets]


def envelope_steadiness(t, env, start: float, stop: float, period_s: float) -> float:
    """q25 / q75 of the lock-in envelope over the window without its two-period flanks.

    The envelope of a square-wave burst is flat over the burst (lock-in ramps of one average
    = 2 periods at each end): ≈ 1. A pulse or a filter transient is a peak on its own
    skirts: ≪ 1.

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (GPS s).
    env : array_like, shape (time,)
        The envelope or its SNR (:func:`lockin_envelope`).
    start, stop : float
        The window (GPS s).
    period_s : float
        Period of the square wave (s).

    Returns
    -------
    float
        The ratio in [0, 1]; NaN when the interior holds no finite sample or q75 is not positive.
    """
    t = np.asarray(t, float)
    m = (t >= start + 2 * period_s) & (t < stop - 2 * period_s)
    e = np.asarray(env, float)[m]
    e = e[np.isfinite(e)]
    if e.size == 0:
        return float("nan")
    q25, q75 = np.quantile(e, [0.25, 0.75])
    return float(q25 / q75) if q75 > 0 else float("nan")


def _merge_short_pieces(pieces, t, min_len_s: float):
    """Merge every piece (i0, i1) shorter than ``min_len_s`` into its shorter neighbour."""
    pieces = [list(p) for p in pieces]
    while len(pieces) > 1:
        lens = [t[p1 - 1] - t[p0] for p0, p1 in pieces]
        k = int(np.argmin(lens))
        if lens[k] >= min_len_s:
            break
        if k == 0:
            j = 1
        elif k == len(pieces) - 1:
            j = k - 1
        else:
            j = k - 1 if lens[k - 1] <= lens[k + 1] else k + 1
        lo, hi = min(k, j), max(k, j)
        pieces[lo:hi + 1] = [[pieces[lo][0], pieces[hi][1]]]
    return [tuple(p) for p in pieces]


def _lockin_snr(acc_ds, cfg: dict, period: float):
    """Step 1-2: the band-passed ω̇ and its lock-in SNR at 1/period.

    Short gaps bridged, the cascade per contiguous segment (zero phase), the envelope per AF
    axis, its noise scale from the 25 % quantile (Rayleigh: q25 = 0.7585 σ). Returns
    (t, ang, snr (time, 3), snr_max (time,) combined over the axes, dom (time,) the dominant
    axis, sigma (3,) the envelope's noise scale per axis, bp the band-passed ω̇, segs the contiguous
    segments), or None when too few samples have a finite envelope."""
    fc = flt.filter_config(cfg)
    fs = float(acc_ds.attrs.get("sampling_hz", 10.0))
    ds = acc_ds.transpose("time", "axis").sel(axis=list(AXES))
    t = np.asarray(ds["time"].values, float)
    ang = np.asarray(ds["ang_acc"].values, float)
    t, ang, bridged = flt.bridge_short_gaps(t, ang, fs, float(fc["bridge_max_s"]))
    segs = flt.contiguous_segments(t, fs, acc_ds.attrs.get("gap_starts", ()), acc_ds.attrs.get("gap_stops", ()))
    sos = flt.butterworth_cascade(fc["cascade"], fs)
    bp = flt.filter_segments(ang, segs, sos, fc["detrend"], True)

    env = np.full_like(bp, np.nan)
    for s in segs:
        if s.stop - s.start > 2:
            env[s] = lockin_envelope(bp[s], t[s], 1.0 / period, fs, 2 * period)
    good = np.all(np.isfinite(env), axis=1)
    if good.sum() < 10 * period * fs:
        log.warning("too little ACC1A data (%d usable samples) to detect sub-manoeuvres", int(good.sum()))
        return None
    sigma = np.nanquantile(env[good], 0.25, axis=0) / 0.7585
    snr = env / sigma[None, :]
    # combined over the axes (the cross-coupled axes share the burst's time profile)
    snr_max = np.sqrt(np.sum(np.where(np.isfinite(snr), snr, 0.0) ** 2, axis=1))
    dom = np.argmax(np.where(np.isfinite(snr), snr, 0.0), axis=1)
    return t, ang, snr, snr_max, dom, sigma, bp, segs


def _bracket_runs(t, steady, b0: float, b1: float, period: float, fs: float, min_snr: float):
    """Step 2: the runs (i0, i1) of samples of one bracket whose steady SNR exceeds
    ``min_snr`` and half its local maximum, holes shorter than one period closed."""
    inb = (t >= b0 - period) & (t <= b1 + period)
    # half of the local maximum: the lock-in average of a burst crosses it at the burst's
    # edges (and the filters' ringing of a strong burst stays below it)
    # the local maximum over ± 4 periods: enough to reach a burst's plateau from its
    # lock-in ramp (2 T) and past a strong burst's filter ringing, short enough that a
    # weak burst a couple of minutes from a strong one is not masked by it
    local_max = ndimage.maximum_filter1d(np.where(inb, steady, 0.0), int(8 * period * fs), mode="constant")
    det = inb & (steady > np.maximum(min_snr, 0.5 * local_max))
    # close holes shorter than one period
    det = ndimage.binary_closing(det, np.ones(int(period * fs), bool)) & inb
    return _runs(det)


def _split_at_axis_changes(dom, a: int, b: int, t, period: float, fs: float, min_piece: float):
    """Step 2: the run [a, b) split where the dominant axis changes for longer than one
    period, pieces shorter than ``min_piece`` (s) merged into their shorter neighbour."""
    # split where the dominant axis changes (smoothed over two periods)
    d = dom[a:b]
    pieces = []
    start = a
    for k in range(1, d.size):
        if d[k] != d[k - 1]:
            # accept a change only if it persists for > one period
            nxt = d[k: k + int(period * fs)]
            if nxt.size and np.all(nxt == d[k]):
                pieces.append((start, a + k))
                start = a + k
    pieces.append((start, b))
    # an axis change marks two sub-manoeuvres only if both sides are long enough to be
    # one: a short stretch where a cross-coupled axis leads (it follows the slowly
    # turning field) belongs to its neighbour
    return _merge_short_pieces(pieces, t, min_piece)


def _refined_windows(t, ang, snr, snr_max, s0: float, s1: float, ax: int, period: float, duration: float,
                     min_duration: float, min_snr: float, af_to_srf) -> list[dict]:
    """Steps 3-4: the windows of the candidate stretch [s0, s1] on AF axis ``ax``.

    The stretch is refined as a whole (:func:`refine_edges`); what it leaves over on either
    side, if long enough to be a sub-manoeuvre of its own (two bursts whose envelopes merged),
    is refined next. A result too short, not a square wave or not steady
    (:func:`envelope_steadiness` < 1/2) is rejected as a transient (logged)."""
    rows = []
    todo = [(s0, s1)]
    while todo:
        e0, e1 = todo.pop()
        st, sp, amp = refine_edges(t, ang, e0, e1, period, search_s=min(60.0, duration / 3),
                                   duration_s=duration, min_snr=min_snr)
        if np.isfinite(amp) and sp > st:
            if st - e0 >= min_duration + period:
                todo.append((e0, st - period))
            if e1 - sp >= min_duration + period:
                todo.append((sp + period, e1))
        inwin = (t >= st) & (t < sp)
        steadiness = envelope_steadiness(t, snr_max, st, sp, period)
        if not np.isfinite(amp) or sp - st < min_duration - 0.5 * period or not steadiness >= 0.5:
            # a pulse or a transient (its envelope a peak on its own skirts), not a
            # sub-manoeuvre (steady over the whole duration)
            log.info("candidate %.1f-%.1f rejected: %.0f s long, envelope steadiness %.2f",
                     st, sp, sp - st, steadiness)
            continue
        score = float(np.median(snr[inwin, ax])) if inwin.any() else float("nan")
        kind = kind_of_af_axis(AXES[ax], af_to_srf)
        rows.append({"kind": kind, "response_axis": kind, "axis": AXES[ax], "start": st, "stop": sp,
                     "score": score, "kind_from": "acc", "found_by": "acc"})
    return rows


def _report_windows(out: pd.DataFrame, brs, period: float, bursts, mag_ds=None) -> None:
    """What the SOE brackets and MAG1B say about the windows: logged and in ``out.attrs``
    (``windows_per_bracket``; ``mag1b`` with the MAG1B bursts, each matched pair with what the
    torquer commanded, :func:`torquer_command`). Reported, never required."""
    log.info("%d sub-manoeuvre window(s): %s", len(out), ", ".join(out["kind"]) if len(out) else "none")
    per_bracket = [int(((out["start"] >= b0 - period) & (out["stop"] <= b1 + period)).sum()) for b0, b1 in brs]
    for (b0, b1), n_in in zip(brs, per_bracket):
        log.info("SOE bracket %.1f-%.1f (%.1f h): %d window(s) from the ACC", b0, b1, (b1 - b0) / 3600.0, n_in)
    out.attrs["windows_per_bracket"] = per_bracket
    if bursts is not None:
        cmp = compare_with_mag1b(out, bursts, period)
        for p in cmp["matched"]:
            p["torquer"] = torquer_command(mag_ds, p["mag1b_start"], p["mag1b_stop"], period) if mag_ds is not None \
                else None
        out.attrs["mag1b"] = cmp


def torquer_command(mag_ds, start: float, stop: float, period_s: float) -> dict | None:
    """What the MAG1B torquer currents commanded over [start, stop): the coil, its dipole, the torque's axis.

    Each coil's current is locked in against the unit square wave switching at ``start``
    (:func:`cmoffset.estimator.signal_model.square_wave_phase`), I_c = Σ I_c(t_k) s(t_k) / Σ s²
    (mA; flight MAG1B writes the A branch ≥ 0 and the B branch ≤ 0 of one torquer: both lock in
    with the same sign), summed per SRF axis (:data:`COIL_AXIS_SRF`): the dipole direction m.
    The torque is m × B (B the mean MAG1B field over the span, ``mag``, taken as SRF axes, as
    the simulator writes it), and the commanded kind is the SRF axis of its largest component:
    roll, pitch or yaw. Without a usable field the coil alone decides where it can: an X or a Z
    coil turns the satellite about Y (pitch: m_x B_z at high, m_z B_x at low latitude); a Y coil
    rolls (m_y B_z, high latitude) or yaws (-m_y B_x, low latitude): undecided.

    Parameters
    ----------
    mag_ds : xarray.Dataset
        MAG1B: ``time`` (GPS s), ``mtq_current`` (time, torquer; mA, torquer names 1A .. 3B),
        optionally ``mag`` (time, axis; µT).
    start, stop : float
        The burst (GPS s), ``start`` a switch of the square wave.
    period_s : float
        Period of the square wave (s).

    Returns
    -------
    dict or None
        ``coil`` (X | Y | Z: the SRF axis of the dominant dipole), ``dipole_mA`` (the locked-in
        current per SRF axis), ``field_uT`` (the mean field, or None), ``torque_unit`` (m × B
        normalised, or None) and ``kind`` (roll | pitch | yaw, or None when undecided); None
        when MAG1B has no sample in the span.
    """
    t = np.asarray(mag_ds["time"].values, float)
    m = (t >= start) & (t < stop)
    if m.sum() < 4:
        return None
    cur = signed_axis_currents(mag_ds)[m]
    if cur.shape[1] != 3:
        return None
    s = square_wave_phase(t[m], start, period_s)
    dip = (s @ (cur - np.median(cur, axis=0))) / float(s @ s)
    coil = int(np.argmax(np.abs(dip)))
    out = {"coil": "XYZ"[coil], "dipole_mA": [float(v) for v in dip], "field_uT": None, "torque_unit": None,
           "kind": {0: "pitch", 2: "pitch"}.get(coil)}
    if "mag" in mag_ds:
        b = np.nanmean(np.asarray(mag_ds["mag"].values, float)[m], axis=0)
        tau = np.cross(dip, b)
        if np.all(np.isfinite(b)) and np.linalg.norm(tau) > 0:
            out.update(field_uT=[float(v) for v in b], torque_unit=[float(v) for v in tau / np.linalg.norm(tau)],
                       kind=KINDS_SRF[int(np.argmax(np.abs(tau)))])
    return out


def label_kinds(windows: pd.DataFrame, manoeuvres=None, mag_ds=None, bursts=None, period_s: float = 12.0,
                tolerance_s: float = 300.0) -> pd.DataFrame:
    """The kind of each window: the commanded torquer's, else the log's, else the response's.

    A window that overlaps a MAG1B torquer burst by more than a period takes the kind of the
    torque the currents commanded (:func:`torquer_command`; ``kind_from`` mag1b); otherwise, or
    when the currents leave it undecided (a Y coil without a field), the kind of the SCE
    manoeuvre whose start is within ``tolerance_s`` (:func:`pair_by_start`; ``kind_from``
    sce); otherwise it keeps the response's kind (``kind_from`` acc). ``response_axis`` always
    stays the response's: at low latitude the yaw torquer's small roll torque, from the
    vertical field, can move the satellite more about X than about Z (I_xx several times
    smaller than I_zz).

    Parameters
    ----------
    windows : pandas.DataFrame
        The windows (:data:`COLUMNS`).
    manoeuvres : list of dict, optional
        The event's SCE manoeuvres (``kind``, ``start_gps``).
    mag_ds : xarray.Dataset, optional
        MAG1B (:func:`torquer_command`).
    bursts : list of tuple of float, optional
        The MAG1B bursts (:func:`mag1b_bursts`).
    period_s : float, optional
        Period of the square wave (s); default 12.
    tolerance_s : float, optional
        Largest start difference of a window and an SCE manoeuvre (s); default 300.

    Returns
    -------
    pandas.DataFrame
        A copy of ``windows`` with ``kind`` and ``kind_from`` set.
    """
    out = windows.copy()
    if not len(out):
        return out
    done = np.zeros(len(out), bool)
    if mag_ds is not None and bursts:
        for p in compare_with_mag1b(out, bursts, period_s)["matched"]:
            cmd = torquer_command(mag_ds, p["mag1b_start"], p["mag1b_stop"], period_s)
            if cmd and cmd["kind"]:
                out.loc[out.index[p["window"]], ["kind", "kind_from"]] = [cmd["kind"], "mag1b"]
                done[p["window"]] = True
    mans = [m for m in (manoeuvres or []) if m.get("kind") in KINDS_SRF]
    if mans:
        pairs = pair_by_start(out["start"].to_numpy(float), [m.get("start_gps") for m in mans], tolerance_s)
        for i, j in pairs.items():
            if not done[i]:
                out.loc[out.index[i], ["kind", "kind_from"]] = [mans[j]["kind"], "sce"]
    return out


#: the SCE states manoeuvre times in minutes (UTC): a logged start is searched over ± this plus a period
LOG_RESOLUTION_S = 60.0


def _finite_time(v) -> float | None:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


def untimed_in_order(manoeuvres, burst_starts, claimed) -> dict[int, int]:
    """The bursts of the log's untimed manoeuvres ("??:??"), placed by the list's order.

    A run of consecutive untimed entries of the log's list lies between the timed entries before
    and after it (or the list's ends); the MAG1B bursts that no timed entry claimed and that start
    in that interval are theirs, in order, where their numbers agree. Where they do not, the
    assignment is ambiguous and nothing is paired (the entries stay the log's, without a time).

    Parameters
    ----------
    manoeuvres : list of dict
        The log's manoeuvres in the list's order (``start_gps`` None or NaN where untimed).
    burst_starts : sequence of float
        The MAG1B bursts' starts (GPS s).
    claimed : set of int
        The bursts already paired with a timed entry.

    Returns
    -------
    dict of int to int
        Position of an untimed entry in ``manoeuvres`` -> position of its burst.
    """
    times = [_finite_time(m.get("start_gps")) for m in manoeuvres]
    free = sorted((float(b), i) for i, b in enumerate(burst_starts) if i not in claimed)
    out, j = {}, 0
    while j < len(times):
        if times[j] is not None:
            j += 1
            continue
        k = j
        while k < len(times) and times[k] is None:
            k += 1
        lo = next((times[q] for q in range(j - 1, -1, -1) if times[q] is not None), -np.inf)
        hi = next((times[q] for q in range(k, len(times)) if times[q] is not None), np.inf)
        inside = [i for b, i in free if lo < b < hi]
        if len(inside) == k - j:
            out.update(zip(range(j, k), inside))
        j = k
    return out


def named_manoeuvres(manoeuvres=None, bursts=None, tolerance_s: float = 300.0) -> list[dict]:
    """Every sub-manoeuvre a record names: each MAG1B torquer burst, then each SCE manoeuvre no burst accounts for.

    A logged manoeuvre whose start is within ``tolerance_s`` of a burst's (:func:`pair_by_start`)
    is that burst's: one record, timed by the burst, with the log's kind and line beside it.

    Parameters
    ----------
    manoeuvres : list of dict, optional
        The event's SCE manoeuvres (``kind``, ``start_gps`` (None or NaN where the log gives no
        time, "??:??"), ``line``).
    bursts : list of tuple of float, optional
        The MAG1B torquer bursts (:func:`mag1b_bursts`: (start, stop) GPS s).
    tolerance_s : float, optional
        Largest start difference of a burst and a logged manoeuvre that are one (s); default 300.

    Returns
    -------
    list of dict
        ``source`` (mag1b | sce), ``kind`` (the log's; None where it names none), ``start_gps``,
        ``stop_gps`` (the burst's; for the log the start, or None, and None), ``sce_line``,
        ``sce_start_gps`` (the log's, where it names it); timed records first, by start.
    """
    bursts = [(float(a), float(b)) for a, b in (bursts or [])]
    mans = list(manoeuvres or [])
    timed = [j for j, m in enumerate(mans) if _finite_time(m.get("start_gps")) is not None]
    pairs = pair_by_start([b[0] for b in bursts], [float(mans[j]["start_gps"]) for j in timed], tolerance_s)
    burst_of = {timed[k]: i for i, k in pairs.items()}           # log entry -> burst
    burst_of.update(untimed_in_order(mans, [b[0] for b in bursts], set(pairs)))
    log_of = {i: j for j, i in burst_of.items()}
    out, used = [], set()
    for i, (b0, b1) in enumerate(bursts):
        rec = {"source": "mag1b", "kind": None, "start_gps": b0, "stop_gps": b1, "sce_line": None,
               "sce_start_gps": None}
        if i in log_of:
            j = log_of[i]
            used.add(j)
            rec.update(kind=mans[j].get("kind"), sce_line=mans[j].get("line"),
                       sce_start_gps=_finite_time(mans[j].get("start_gps")))
        out.append(rec)
    for j, m in enumerate(mans):
        if j not in used:
            t0 = _finite_time(m.get("start_gps"))
            out.append({"source": "sce", "kind": m.get("kind"), "start_gps": t0, "stop_gps": None,
                        "sce_line": m.get("line"), "sce_start_gps": t0})
    return sorted(out, key=lambda r: (r["start_gps"] is None, r["start_gps"] or 0.0))


def longest_coverage_s(t, lo: float, hi: float, fs_hz: float) -> float:
    """The longest stretch of [lo, hi) that the samples cover without a gap (s).

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (s), sorted.
    lo, hi : float
        The span (s).
    fs_hz : float
        Sampling rate (Hz): a step over 1.5 samples is a gap.

    Returns
    -------
    float
        The length (s) of the longest run of samples in the span; 0 when it holds none.
    """
    t = np.asarray(t, float)
    tt = t[(t >= lo) & (t < hi)]
    if tt.size < 2:
        return 0.0
    cut = np.flatnonzero(np.diff(tt) > 1.5 / fs_hz)
    starts = np.concatenate([[0], cut + 1])
    stops = np.concatenate([cut, [tt.size - 1]])
    return float(np.max(tt[stops] - tt[starts]) + 1.0 / fs_hz)


class _KnownEpochSearch:
    """The ACC searched where a record names a manoeuvre (:mod:`cmoffset.estimator.known_epochs`).

    Holds the band-passed ω̇ of the event and, per lock-in length, its lock-in means and their
    Rayleigh scales over the whole event."""

    def __init__(self, t, ang, bp, segs, snr, sigma_env, fs, period, duration, min_duration, false_alarm,
                 af_to_srf):
        self.t, self.ang, self.bp, self.segs, self.snr = t, ang, bp, segs, snr
        self.fs, self.period, self.duration, self.min_duration = fs, period, duration, min_duration
        self.alpha, self.af_to_srf = float(false_alarm), af_to_srf
        self.var_sample = sigma_env ** 2 * (2 * period * fs) / 2.0
        self._cache = {}

    def _means(self, length: float):
        key = round(length * 2.0) / 2.0
        if key not in self._cache:
            z = np.full(self.bp.shape, np.nan, complex)
            for sg in self.segs:
                if sg.stop - sg.start > length * self.fs:
                    z[sg] = lockin_mean(self.bp[sg], self.t[sg], 1.0 / self.period, self.fs, key)
            good = np.all(np.isfinite(z), axis=1)
            sigma = ke.rayleigh_scale(np.abs(z[good])) if good.sum() > 10 * self.fs * self.period else None
            self._cache[key] = (z, sigma)
        return self._cache[key]

    def _row(self, st: float, sp: float, found_by: str) -> dict:
        lo = st - 2 * self.period
        tt, xx = local_cubic_detrend(self.t, self.ang, lo, sp + 2 * self.period)
        ax = int(np.argmax(square_wave_fit_statistic(tt, xx, st, sp, self.period, 1.0 / self.var_sample)))
        kind = kind_of_af_axis(AXES[ax], self.af_to_srf)
        inwin = (self.t >= st) & (self.t < sp)
        score = float(np.median(self.snr[inwin, ax])) if inwin.any() else float("nan")
        return {"kind": kind, "response_axis": kind, "axis": AXES[ax], "start": float(st), "stop": float(sp),
                "score": score, "kind_from": "acc", "found_by": found_by}

    def at_burst(self, b0: float, b1: float):
        """A MAG1B burst: one trial at its span; the half-cycles from the currents, the phase from the ACC."""
        L = b1 - b0
        if longest_coverage_s(self.t, b0, b1, self.fs) < self.min_duration:
            return None, {"cause": "data gap"}
        z, sigma = self._means(L)
        if sigma is None:
            return None, {"cause": "data gap"}
        m = (self.t >= b0) & (self.t < b1) & np.all(np.isfinite(self.bp), axis=1)
        zb = np.mean(self.bp[m] * np.exp(-2j * np.pi * (self.t[m] - b0) / self.period)[:, None], axis=0)
        snr = float(np.sqrt(ke.known_epoch_statistic(zb[None, :], sigma)[0]))
        gamma = ke.known_epoch_threshold(self.alpha, 3, 1.0)
        info = {"snr": snr, "threshold": gamma}
        if not snr > gamma:
            return None, {**info, "cause": "not found in the ACC"}
        half = self.period / 2
        tt, xx = local_cubic_detrend(self.t, self.ang, b0 - self.period, b1 + self.period)
        inner = (tt >= b0 + self.period) & (tt < b1 - self.period)
        # the 2 Hz currents time the switches to half a sample (0.25 s): the ACC's phase within it
        t0 = square_wave_switch_phase(tt[inner], xx[inner], b0 + np.arange(-0.25, 0.2501, 0.02), self.period)
        n = max(1, int(round(L / half)))
        return self._row(t0, t0 + n * half, "mag1b"), info

    def at_log_time(self, t_log: float):
        """A logged start: the largest Z over the log's minute ± a period, then the edges from the ACC."""
        L = self.duration
        reach = LOG_RESOLUTION_S + self.period
        if longest_coverage_s(self.t, t_log - reach, t_log + reach + L, self.fs) < self.min_duration:
            return None, {"cause": "data gap"}
        z, sigma = self._means(L)
        if sigma is None:
            return None, {"cause": "data gap"}
        Z = ke.known_epoch_statistic(z, sigma)
        tau, zmax = ke.search_known_epoch(self.t, Z, t_log - reach, t_log + reach, L)
        gamma = ke.known_epoch_threshold(self.alpha, 3, ke.independent_trials(2 * reach, L))
        if not np.isfinite(zmax):
            return None, {"cause": "data gap"}
        info = {"snr": float(np.sqrt(zmax)), "threshold": gamma}
        if not info["snr"] > gamma:
            return None, {**info, "cause": "not found in the ACC"}
        # the edges: the phase from the matched filter over the detected span's interior, then the
        # start of the known length that fits best within the log's minute ± a period
        half = self.period / 2
        tt, xx = local_cubic_detrend(self.t, self.ang, t_log - reach - self.period, t_log + reach + L + self.period)
        inner = (tt >= tau + self.period) & (tt < tau + L - self.period)
        t0 = square_wave_switch_phase(tt[inner], xx[inner], tau + np.arange(0.0, half, 0.02), self.period,
                                      circular=True)
        st, sp, _ = known_length_burst(tt, xx, t0, t_log - reach, t_log + reach, int(round(L / half)), self.period,
                                       1.0 / self.var_sample)
        if not np.isfinite(st):
            return None, {**info, "cause": "data gap"}
        return self._row(st, sp, "sce"), info


def manoeuvre_outcomes(named: list[dict], windows: pd.DataFrame, searched: list[dict], period_s: float,
                       tolerance_s: float) -> list[dict]:
    """What became of each named manoeuvre: the window that holds it, or why there is none.

    A MAG1B burst is the window's that overlaps it by more than a period (the largest overlap); a
    logged start the window's whose start is within ``tolerance_s`` (:func:`pair_by_start`, each
    window once); a logged manoeuvre without a time a window no record accounts for, of its kind
    first. One without a window keeps the cause its search found (``searched``): "data gap" (the
    ACC1A does not cover the manoeuvre for ``windows.min_duration_s``) or "not found in the ACC"
    (the one-trial statistic below its threshold, or no time to search at).

    Parameters
    ----------
    named : list of dict
        :func:`named_manoeuvres`.
    windows : pandas.DataFrame
        The event's windows (:data:`COLUMNS`).
    searched : list of dict
        Per named manoeuvre, what its search gave (``cause``, ``snr``, ``threshold``; empty when
        it was found or not searched).
    period_s : float
        Period of the square wave (s).
    tolerance_s : float
        Largest start difference of a window and a logged manoeuvre (s).

    Returns
    -------
    list of dict
        Per named manoeuvre: its fields, ``window`` (position in ``windows``) and ``window_start``
        (GPS s), or None for both and ``cause``; ``snr`` and ``threshold`` of its search where
        it was searched.
    """
    starts = windows["start"].to_numpy(float) if len(windows) else np.zeros(0)
    stops = windows["stop"].to_numpy(float) if len(windows) else np.zeros(0)
    taken: dict[int, int] = {}
    for i, r in enumerate(named):
        if r["source"] == "mag1b":
            ov = np.minimum(stops, r["stop_gps"]) - np.maximum(starts, r["start_gps"])
            ok = [(o, j) for j, o in enumerate(ov) if o > period_s and j not in taken.values()]
            if ok:
                taken[i] = max(ok)[1]
    logged = [i for i, r in enumerate(named) if r["source"] == "sce" and r["start_gps"] is not None]
    free = [j for j in range(starts.size) if j not in taken.values()]
    pairs = pair_by_start([named[i]["start_gps"] for i in logged], starts[free], tolerance_s)
    for k, f in pairs.items():
        taken[logged[k]] = free[f]
    for i, r in enumerate(named):
        if r["source"] == "sce" and r["start_gps"] is None:
            free = [j for j in range(starts.size) if j not in taken.values()]
            same = [j for j in free if str(windows["kind"].iloc[j]) == str(r.get("kind"))]
            if same or free:
                taken[i] = (same or free)[0]
    out = []
    for i, r in enumerate(named):
        rec = dict(r)
        info = searched[i] if i < len(searched) else {}
        rec.update({k: info[k] for k in ("snr", "threshold", "note") if k in info})
        if i in taken:
            rec.update(window=int(taken[i]), window_start=float(starts[taken[i]]), cause=None)
        else:
            rec.update(window=None, window_start=None, cause=info.get("cause") or "not found in the ACC")
        out.append(rec)
    return out


def detect_windows(acc_ds, brackets, cfg: dict, mag_ds=None, manoeuvres=None) -> pd.DataFrame:
    """Sub-manoeuvre windows from the ACC1A angular accelerations (module docstring, steps 1-4).

    Short gaps are bridged, the angular accelerations band-passed per segment (zero phase) and
    demodulated at 1/period; the candidates of each bracket are refined
    (:func:`refine_edges`) and rejected as transients when too short, not a square wave, or
    not steady (:func:`envelope_steadiness` < 1/2). Detections that overlap are one manoeuvre
    (:func:`merge_overlapping_windows`: no two windows share data); the kinds are then those of
    the commanded torquer, the log or the response (:func:`label_kinds`).

    Parameters
    ----------
    acc_ds : xarray.Dataset
        ACC1A (``ang_acc`` (time, axis) in AF, rad/s²; ``time`` GPS s; attrs ``sampling_hz``,
        ``gap_starts``, ``gap_stops``).
    brackets : pandas.DataFrame or sequence of (start, stop) or None
        The event's campaign spans (GPS s; the events index's ``brackets``, from
        :func:`cmoffset.io.sce.sce_events`); None = the whole dataset.
    cfg : dict
        The configuration (``windows``: period_s, duration_s, min_snr, min_duration_s;
        ``filters``; ``af_to_srf``; ``events.match_tolerance_s``).
    mag_ds : xarray.Dataset, optional
        MAG1B (``time``, ``mtq_current``, optionally ``mag``): its torquer bursts are compared
        with the windows (:func:`compare_with_mag1b`) and give the kinds (:func:`label_kinds`).
    manoeuvres : list of dict, optional
        The event's SCE manoeuvres (``kind``, ``start_gps``; the events index's ``manoeuvres``):
        the kinds where MAG1B does not give them.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`: kind (roll | pitch | yaw, the manoeuvre), response_axis (the
        rotation the ACC shows most), axis (AF axis of the dominant angular acceleration),
        start, stop (GPS s), score (median lock-in SNR, envelope / noise σ, in the window),
        kind_from and found_by, sorted by start; empty when there is too little data. attrs
        ``windows_per_bracket`` (list of int), ``merged`` (:func:`merge_overlapping_windows`)
        and, with ``mag_ds``, ``mag1b``.

    Raises
    ------
    ConfigError
        From :func:`cmoffset.estimator.filters.butterworth_cascade` or :func:`cmoffset.estimator.filters.detrend`,
        for an invalid ``filters`` section.
    """
    wc = with_defaults(cfg, "windows")
    period = float(wc["period_s"])
    duration = float(wc["duration_s"])
    min_snr = float(wc["min_snr"])
    tolerance = float(with_defaults(cfg, "events")["match_tolerance_s"])
    af_to_srf = cfg.get("af_to_srf")
    # sub-manoeuvres of any length from min_duration_s on (paper Table 1: 180 s; shorter and
    # longer ones must not vanish): the steady level is held over min_duration - 2 periods
    # (the lock-in average of a burst of length L is flat over L - 2T), still longer than
    # the envelope of a pulse or a filter transient (about one average, 2 T)
    min_duration = float(wc["min_duration_s"])
    fs = float(acc_ds.attrs.get("sampling_hz", 10.0))
    steady_n = max(1, int(round(max(min_duration - 2 * period, 2 * period) * fs)))
    lockin = _lockin_snr(acc_ds, cfg, period)
    if lockin is None:
        return pd.DataFrame(columns=COLUMNS)
    t, ang, snr, snr_max, dom, sigma, bp, segs = lockin
    # a sub-manoeuvre holds its 83 mHz amplitude for the whole duration; a thruster pulse or a
    # filter transient lasts about one lock-in average (2 periods). The grey opening over
    # half the duration (the largest level held for that long around each sample) keeps
    # the burst's plateau and flanks and removes the short spikes before any threshold
    steady = ndimage.grey_opening(snr_max, size=steady_n, mode="nearest")
    brs = _bracket_records(brackets) or [(t[0], t[-1])]
    min_piece = min(0.3 * duration, 0.9 * min_duration)
    rows = []
    for b0, b1 in brs:
        for a, b in _bracket_runs(t, steady, b0, b1, period, fs, min_snr):
            for p0, p1 in _split_at_axis_changes(dom, a, b, t, period, fs, min_piece):
                if (t[p1 - 1] - t[p0]) < min_piece:
                    continue
                ax = int(np.bincount(dom[p0:p1], minlength=3).argmax())
                rows += _refined_windows(t, ang, snr, snr_max, t[p0], t[p1 - 1], ax, period, duration,
                                         min_duration, min_snr, af_to_srf)
    bursts = None
    if mag_ds is not None:
        try:
            bursts = mag1b_bursts(mag_ds, brs, period, duration, min_snr, min_duration)
        except (KeyError, ValueError, IndexError) as exc:   # an optional record: say so, go on
            log.warning("MAG1B bursts not found: %s: %s", type(exc).__name__, exc)
    # where the log and the torquer currents say a manoeuvre is, the ACC is searched first, at
    # the threshold of one trial (known_epochs); the blind scan above stays: for events
    # without a record, and as the cross-check
    named = named_manoeuvres(manoeuvres, bursts, tolerance)
    for rec in named:
        if rec["source"] == "mag1b":
            cmd = torquer_command(mag_ds, rec["start_gps"], rec["stop_gps"], period)
            rec["coil"] = cmd["coil"] if cmd else None
            rec["kind"] = (cmd or {}).get("kind") or rec["kind"]
    searched = []
    if wc["search_records"] and named:
        search = _KnownEpochSearch(t, ang, bp, segs, snr, sigma, fs, period, duration, min_duration,
                                   float(wc["known_epoch_false_alarm"]), af_to_srf)
        for rec in named:
            if rec["source"] == "mag1b":
                row, info = search.at_burst(rec["start_gps"], rec["stop_gps"])
            elif rec["start_gps"] is not None:
                row, info = search.at_log_time(rec["start_gps"])
            else:
                row, info = None, {"cause": "not found in the ACC", "note": "the log gives no time"}
            searched.append(info)
            if row is not None:
                rows.append(row)
            log.info("%s %s at %s: %s", rec["source"], rec.get("kind") or "manoeuvre",
                     "?" if rec["start_gps"] is None else f"{rec['start_gps']:.1f}",
                     f"window {row['start']:.1f}-{row['stop']:.1f}" if row is not None else info.get("cause"))
    out = pd.DataFrame(rows, columns=COLUMNS)
    # one stretch, one window: the axis-change split and the leftovers of a refined run can
    # give two detections over one burst (the same data would count twice)
    # the per-sample noise variance in the band, from the envelope's: 2|z| of a mean over
    # N = 2 T fs samples has the Rayleigh scale σ_x √(2 / N)
    var_sample = sigma ** 2 * (2 * period * fs) / 2.0
    out, merges = merge_overlapping_windows(out, t, ang, period, duration, weights=1.0 / var_sample,
                                            af_to_srf=af_to_srf, snr=snr)
    out = label_kinds(out, manoeuvres, mag_ds, bursts, period, tolerance)
    out = out.sort_values("start").reset_index(drop=True) if len(out) else out
    out.attrs["merged"] = merges
    out.attrs["manoeuvres"] = manoeuvre_outcomes(named, out, searched, period, tolerance)
    _report_windows(out, brs, period, bursts, mag_ds)
    return out


def signed_axis_currents(mag_ds) -> np.ndarray:
    """The MAG1B torquer currents summed per SRF axis of their dipole (:data:`COIL_AXIS_SRF`).

    Flight MAG1B writes a torquer's current in two branches, the A branch ≥ 0 and the B branch ≤ 0:
    each alone is a square wave on a box of half its height; their sum is the signed current
    that makes the dipole.

    Parameters
    ----------
    mag_ds : xarray.Dataset
        MAG1B: ``mtq_current`` (time, torquer; mA), the ``torquer`` names 1A .. 3B.

    Returns
    -------
    ndarray, shape (time, 3)
        The signed current per SRF axis (mA); the columns as they are, when the torquers are not
        named.
    """
    cur = np.asarray(mag_ds["mtq_current"].values, float)
    names = [str(n) for n in mag_ds["torquer"].values] if "torquer" in mag_ds.coords else []
    if not names or any(n not in COIL_AXIS_SRF for n in names):
        return cur
    out = np.zeros((cur.shape[0], 3))
    for j, n in enumerate(names):
        out[:, COIL_AXIS_SRF[n]] += cur[:, j]
    return out


def mag1b_bursts(mag_ds, brackets, period_s: float, duration_s: float, min_snr: float,
                 min_duration_s: float) -> list[tuple[float, float]]:
    """The MTQ square-wave bursts in the MAG1B torquer currents (2 Hz in flight MAG1B; any rate).

    The currents carry the commanded square wave itself (the A and B branches of a torquer summed,
    :func:`signed_axis_currents`), so the same two steps as for the ACC serve: the lock-in envelope at 1/period (noise from its lower quartile, a Rayleigh
    variable) over ``min_snr`` and half its maximum within ± 4 periods, then the edges on the
    switching grid (:func:`refine_edges`, to within the 1 s sampling).

    Parameters
    ----------
    mag_ds : xarray.Dataset
        MAG1B: ``time`` (GPS s), ``mtq_current`` (time, torquer; mA).
    brackets : sequence of (start, stop)
        The event's campaign spans (GPS s); only bursts within ± one period of them count.
    period_s : float
        Period of the square wave (s).
    duration_s : float
        Nominal burst length (s).
    min_snr : float
        Detection threshold (envelope / noise σ).
    min_duration_s : float
        Shortest burst (s): a run shorter than half of it is not refined, a refined burst
        shorter than it less half a period is left out.

    Returns
    -------
    list of tuple of float
        (start, stop) of each burst (GPS s), sorted; empty for fewer than 10 periods of data.
    """
    t = np.asarray(mag_ds["time"].values, float)
    # one signed current per SRF axis: flight MAG1B writes each torquer's positive half-cycles in its
    # A branch and the negative ones in its B branch, each a square wave on a box of half its
    # height; their sum is the commanded wave itself (no box for the local trend to leave over)
    cur = signed_axis_currents(mag_ds)
    if t.size < 2 or t[-1] - t[0] < 10 * period_s:
        return []
    fs = 1.0 / float(np.median(np.diff(t)))
    cur = cur - np.median(cur, axis=0)
    env = lockin_envelope(cur, t, 1.0 / period_s, fs, 2 * period_s)
    sigma = np.quantile(env, 0.25, axis=0) / 0.7585
    # A torquer that is off most of the time reads exactly 0 mA outside its bursts (flight MAG1B
    # writes the unused torquers so; the simulator writes the commanded levels): its envelope has
    # no noise floor (q25 = 0, or float round-off). That is no reason to ignore it: a millionth of
    # its largest current stands for the floor, so its bursts count and the zeros do not.
    peak = np.max(np.abs(cur), axis=0)
    sigma = np.where(sigma > 1e-9 * peak, sigma, 1e-6 * peak)
    sigma = np.where(sigma > 0, sigma, np.inf)
    snr = np.sqrt(np.sum((env / sigma) ** 2, axis=1))
    local_max = ndimage.maximum_filter1d(snr, max(1, int(8 * period_s * fs)), mode="constant")
    det = (snr > np.maximum(min_snr, 0.5 * local_max))
    inb = np.zeros(t.size, bool)
    for b0, b1 in brackets:
        inb |= (t >= b0 - period_s) & (t <= b1 + period_s)
    det = ndimage.binary_closing(det, np.ones(max(1, int(period_s * fs)), bool)) & inb
    out = []
    for a, b in _runs(det):
        if t[b - 1] - t[a] < 0.5 * min_duration_s:
            continue
        st, sp, amp = refine_edges(t, cur, t[a], t[b - 1], period_s, search_s=min(60.0, duration_s / 3),
                                   duration_s=duration_s)
        if np.isfinite(amp) and sp - st >= min_duration_s - 0.5 * period_s:
            out.append((float(st), float(sp)))
    return sorted(set(out))


def compare_with_mag1b(windows: pd.DataFrame, bursts, period_s: float) -> dict:
    """ACC windows against the MAG1B bursts (logged; a warning when they disagree).

    A window and a burst are matched when they overlap by more than one period, each burst at
    most once, the largest overlap first.

    Parameters
    ----------
    windows : pandas.DataFrame
        The ACC windows (:func:`detect_windows`: start, stop in GPS s).
    bursts : list of tuple of float
        The MAG1B bursts (:func:`mag1b_bursts`: (start, stop) GPS s).
    period_s : float
        Period of the square wave (s).

    Returns
    -------
    dict
        ``n_windows``, ``n_mag1b``; ``matched``: list of {window, mag1b_start, mag1b_stop,
        d_start_s, d_stop_s} (ACC - MAG1B, s); ``acc_only``: the unmatched window positions;
        ``mag1b_only``: the unmatched bursts as [start, stop].
    """
    pairs, used = [], set()
    for i, w in windows.iterrows():
        best = None
        for j, (b0, b1) in enumerate(bursts):
            overlap = min(w["stop"], b1) - max(w["start"], b0)
            if overlap > period_s and j not in used and (best is None or overlap > best[1]):
                best = (j, overlap)
        if best is not None:
            used.add(best[0])
            b0, b1 = bursts[best[0]]
            pairs.append({"window": int(i), "mag1b_start": b0, "mag1b_stop": b1,
                          "d_start_s": float(w["start"] - b0), "d_stop_s": float(w["stop"] - b1)})
    res = {"n_windows": int(len(windows)), "n_mag1b": len(bursts), "matched": pairs,
           "acc_only": [int(i) for i in range(len(windows)) if i not in {p["window"] for p in pairs}],
           "mag1b_only": [list(b) for j, b in enumerate(bursts) if j not in used]}
    if pairs:
        ds = np.array([[p["d_start_s"], p["d_stop_s"]] for p in pairs])
        log.info("MAG1B: %d torquer burst(s), ACC: %d window(s), %d matched; ACC - MAG1B edges: "
                 "start %+.2f..%+.2f s, stop %+.2f..%+.2f s", len(bursts), len(windows), len(pairs),
                 ds[:, 0].min(), ds[:, 0].max(), ds[:, 1].min(), ds[:, 1].max())
    else:
        log.info("MAG1B: %d torquer burst(s), ACC: %d window(s), none matched", len(bursts), len(windows))
    if res["acc_only"] or res["mag1b_only"]:
        log.warning("MAG1B and ACC disagree: ACC windows without a torquer burst %s; torquer bursts "
                    "without an ACC window %s", res["acc_only"], res["mag1b_only"])
    return res
