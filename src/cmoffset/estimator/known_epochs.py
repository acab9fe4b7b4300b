"""Detection of a sub-manoeuvre where a record says it is: one trial, not a blind scan.

The operators' log (TN-01a_SCE: manoeuvre start times to the minute) and the MAG1B torquer
currents (the commanded square wave itself: its bursts time a manoeuvre to half a 2 Hz sample)
say where and how long a sub-manoeuvre is. There, the question is not "is there a burst
anywhere in the campaign?" but "is there a burst of period T and length L at this epoch?",
and the detection threshold follows from the false-alarm rate of that one question.

The statistic (one trial). Over the known span [τ, τ + L) the band-passed angular acceleration
of AF axis a is locked in at f0 = 1/T:

    z_a(τ) = (1/N) Σ_{t_k in [τ, τ+L)} x_a(t_k) exp(-2πi f0 t_k)                      (ke-1)

With noise alone (zero mean, stationary, its PSD smooth over the 1/L band around f0, N ≫ 1
samples, L ≫ T), z_a is a circular complex Gaussian: Re z_a and Im z_a independent, each of
variance σ_a². So |z_a| is a Rayleigh variable of scale σ_a, |z_a|²/σ_a² is χ² with 2 degrees
of freedom, and over the three AF axes (independent noise channels)

    Z(τ) = Σ_a |z_a(τ)|² / σ_a²  ~  χ²₆                                             (ke-2)

σ_a is taken from the data, not from a model: the Rayleigh scale of |z_a(τ)| over every start
τ of the event, from its lower quartile, q25 = σ √(-2 ln 0.75) = 0.7585 σ (the bursts fill a
few per cent of the event and raise only the upper quantiles). A false alarm at a known epoch
is Z > γ² with probability α:

    P(χ²₆ > γ²) = exp(-γ²/2) (1 + γ²/2 + γ⁴/8) = α                                   (ke-3)

α = 10⁻³ gives γ² = 22.46, γ = 4.74 (:func:`known_epoch_threshold`). Where the epoch is known
only to ±Δ (the log's minute, the match tolerance), the largest Z over the 2Δ of starts is
taken: z(τ) is a boxcar mean of length L, correlated as 1 - |Δτ|/L, so the search holds about
1 + 2Δ/L independent trials, each held at α / (1 + 2Δ/L) (union bound;
:func:`independent_trials`): Δ = 300 s, L = 180 s gives 4.3 trials and γ = 5.09.

The blind scan (:func:`cmoffset.estimator.windows.detect_windows`) asks the other question: over
a campaign of 8-12 h it compares a two-period (2T) average with ``windows.min_snr`` = 8 at
about one independent trial every 2T, i.e. about 1500 trials, against pulses, filter
transients and cross-coupled axes that a known span does not meet; hence its much higher
threshold. A burst steady over L holds its |z| while σ² falls as 1/N, so Z_L = Z_2T L / (2T):
a burst at the blind threshold (Z_2T = 8² = 64) has Z_L ≈ 480 over L = 180 s, far above γ²,
and one at a third of its SNR (√Z_2T ≈ 2.7, Z_2T ≈ 7) still has Z_L ≈ 53, over twice γ² = 22.5.

Layer: the estimator; imports only numpy and scipy.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage, stats

#: lower quartile of a Rayleigh variable over its scale: √(-2 ln 0.75)
RAYLEIGH_Q25 = float(np.sqrt(-2.0 * np.log(0.75)))


def lockin_mean(x, t, f0_hz: float, fs_hz: float, avg_s: float) -> np.ndarray:
    """The complex lock-in mean of eq. ke-1: a centred moving mean of x exp(-2πi f0 (t - t[0])).

    Parameters
    ----------
    x : array_like, shape (time, n)
        Data on a uniform grid (e.g. band-passed angular accelerations, rad/s²).
    t : array_like, shape (time,)
        Sample times (s).
    f0_hz : float
        Demodulation frequency (Hz; 1/period).
    fs_hz : float
        Sampling rate (Hz).
    avg_s : float
        Length of the moving mean (s), centred on each sample; the ends padded by the nearest
        value.

    Returns
    -------
    ndarray, shape (time, n), complex
        z at each sample (unit of ``x``): the mean over [t - avg_s/2, t + avg_s/2).

    Raises
    ------
    ValueError
        When ``x`` is not two-dimensional with one row per epoch of ``t``.
    """
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[0] != np.size(t):
        raise ValueError(f"lockin_mean: x has shape {x.shape}; expected (time, n) with time = {np.size(t)}")
    ph = np.exp(-2j * np.pi * f0_hz * (np.asarray(t) - t[0]))[:, None]
    z = x * ph
    n = max(1, int(round(avg_s * fs_hz)))
    zr = ndimage.uniform_filter1d(z.real, n, axis=0, mode="nearest")
    zi = ndimage.uniform_filter1d(z.imag, n, axis=0, mode="nearest")
    return zr + 1j * zi


def rayleigh_scale(magnitude) -> np.ndarray:
    """The scale σ of a Rayleigh variable from the lower quartile of its samples: q25 / 0.7585.

    Parameters
    ----------
    magnitude : array_like, shape (time, n)
        Samples of |z| (NaN ignored), mostly noise.

    Returns
    -------
    ndarray, shape (n,)
        σ per column (unit of ``magnitude``).
    """
    return np.nanquantile(np.asarray(magnitude, float), 0.25, axis=0) / RAYLEIGH_Q25


def independent_trials(search_s: float, length_s: float) -> float:
    """The number of independent starts in a search over ``search_s`` of a boxcar lock-in of length L.

    z(τ) of eq. ke-1 is correlated as 1 - |Δτ| / L: about one independent value per L, so
    1 + search_s / L trials (one at a known epoch).

    Parameters
    ----------
    search_s : float
        The span of starts searched (s; 0 for a known epoch).
    length_s : float
        The lock-in length L (s).

    Returns
    -------
    float
        The number of trials (≥ 1).
    """
    return 1.0 + max(0.0, float(search_s)) / max(float(length_s), 1e-9)


def known_epoch_threshold(false_alarm: float, n_axes: int = 3, n_trials: float = 1.0) -> float:
    """The SNR γ above which Z of eq. ke-2 is a detection at the false-alarm rate α (eq. ke-3).

    γ² = F⁻¹_{χ²(2 n_axes)}(1 - α / n_trials): the noise-only Z of ``n_axes`` axes is χ² with
    2 n_axes degrees of freedom; ``n_trials`` independent starts are held at α / n_trials each
    (:func:`independent_trials`).

    Parameters
    ----------
    false_alarm : float
        α, the probability that noise alone passes (0 < α < 1; ``windows.known_epoch_false_alarm``).
    n_axes : int, optional
        Axes summed in Z; default 3.
    n_trials : float, optional
        Independent starts searched; default 1 (a known epoch).

    Returns
    -------
    float
        γ = √(γ²), in the units of √Z (an amplitude SNR): 4.74 for α = 10⁻³, three axes, one trial.

    Raises
    ------
    ValueError
        When α is not in (0, 1) or ``n_trials`` < 1.
    """
    if not 0.0 < false_alarm < 1.0 or n_trials < 1.0:
        raise ValueError(f"known_epoch_threshold: false_alarm {false_alarm!r} (expected 0 < α < 1), "
                         f"n_trials {n_trials!r} (expected ≥ 1)")
    return float(np.sqrt(stats.chi2.isf(false_alarm / n_trials, 2 * n_axes)))


def known_epoch_statistic(z, sigma) -> np.ndarray:
    """Z = Σ_a |z_a|² / σ_a² (eq. ke-2), per sample.

    Parameters
    ----------
    z : array_like, shape (time, n), complex
        The lock-in means (:func:`lockin_mean`).
    sigma : array_like, shape (n,)
        Their Rayleigh scales (:func:`rayleigh_scale`), > 0.

    Returns
    -------
    ndarray, shape (time,)
        Z (dimensionless; χ²₆ for noise alone over three axes); NaN where any z is NaN.
    """
    z = np.asarray(z)
    return np.sum(np.abs(z) ** 2 / np.asarray(sigma, float) ** 2, axis=1)


def search_known_epoch(t, Z, lo: float, hi: float, length_s: float):
    """The start τ in [lo, hi] whose span [τ, τ + L) holds the largest Z.

    ``Z`` is of centred means (:func:`lockin_mean` over L): the span starting at τ is centred
    at τ + L/2.

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (s).
    Z : array_like, shape (time,)
        The statistic of :func:`known_epoch_statistic` for lock-in length ``length_s``.
    lo, hi : float
        The range of starts (s).
    length_s : float
        L (s).

    Returns
    -------
    start : float
        τ of the largest Z (s); NaN when no finite Z lies in the range.
    Z_max : float
        That Z; NaN likewise.
    """
    t = np.asarray(t, float)
    Z = np.asarray(Z, float)
    m = (t >= lo + length_s / 2) & (t <= hi + length_s / 2) & np.isfinite(Z)
    if not m.any():
        return float("nan"), float("nan")
    k = np.flatnonzero(m)[int(np.argmax(Z[m]))]
    return float(t[k] - length_s / 2), float(Z[k])
