"""Noise of the filtered accelerations: PSD outside the windows, residual autocovariance,
the residual-correlation-aware (sandwich / HAC) covariance and the Cramér–Rao bound.

Why: eq. 9 of the paper treats every 10 Hz sample as an independent observation, but after
the 30-166 mHz band-pass the noise is strongly correlated (about 2 x 0.14 Hz x T independent
values in T seconds instead of 10 T), so its formal sigma is too small by a factor of
several. The sandwich covariance

    C = N^-1 (sum_w sum_a sum_tau gamma_wa(tau) sum_k B_ka B_(k+tau)a^T) N^-1,   N = A^T P A,

with B_ka = (A_k^T P_k)[:, a] and gamma_wa the residual autocovariance of AF axis a in window
w (up to ``estimate.hac_lag_s``), accounts for it (windows are hours apart: independent).
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from cmoffset.estimator.kinematics import design_matrix

TAPERS = ("none", "bartlett", "parzen")


def lag_taper(n_lags: int, kind: str = "none") -> np.ndarray:
    """Weights w(τ), τ = 0 .. ``n_lags``, of the lag sum of the sandwich covariance.

    With x = τ / (n_lags + 1): ``bartlett`` 1 − x; ``parzen`` 1 − 6 x² + 6 x³ (x ≤ 1/2),
    2 (1 − x)³ (x > 1/2); ``none`` (or any other name) 1.

    Parameters
    ----------
    n_lags : int
        Largest lag (samples).
    kind : {"none", "bartlett", "parzen"}, optional
        The lag window (:data:`TAPERS`; case-insensitive).

    Returns
    -------
    ndarray, shape (n_lags + 1,)
        w(τ), w(0) = 1.
    """
    x = np.arange(n_lags + 1) / (n_lags + 1.0)
    kind = str(kind).lower()
    if kind == "bartlett":
        return 1.0 - x
    if kind == "parzen":
        return np.where(x <= 0.5, 1 - 6 * x**2 + 6 * x**3, 2 * (1 - x) ** 3)
    return np.ones(n_lags + 1)


def residual_autocovariance(e, valid, max_lag: int) -> np.ndarray:
    """Biased autocovariance γ(τ), τ = 0 .. ``max_lag``, of residuals with missing samples.

    Invalid samples are counted as missing: zeroed, and the sums normalised by the number of valid
    samples (not per lag), γ(τ) = Σ_k e_k e_(k+τ) / n_valid (by FFT, zero padded). The mean is
    not removed.

    Parameters
    ----------
    e : array_like, shape (time,)
        Residuals (e.g. m/s²).
    valid : array_like of bool, shape (time,)
        Usable samples.
    max_lag : int
        Largest lag (samples); at most time − 1 is returned.

    Returns
    -------
    ndarray, shape (L + 1,)
        γ(τ) (units of e squared), L = min(max_lag, time − 1).
    """
    e = np.where(valid, np.asarray(e, float), 0.0)
    n = max(int(np.count_nonzero(valid)), 1)
    m = e.size
    L = min(max_lag, m - 1)
    nfft = int(2 ** np.ceil(np.log2(2 * m)))
    F = np.fft.rfft(e, nfft)
    ac = np.fft.irfft(F * np.conj(F), nfft)[: L + 1] / n
    return ac


def lagged_gram(B, max_lag: int) -> np.ndarray:
    """Lagged Gram matrices G[τ] = Σ_k B_k B_(k+τ)ᵀ, τ = 0 .. ``max_lag``.

    Computed by FFT (zero padded, so the sums do not wrap).

    Parameters
    ----------
    B : array_like, shape (time, p)
        Rows B_k.
    max_lag : int
        Largest lag (samples); at most time − 1 is returned.

    Returns
    -------
    ndarray, shape (L + 1, p, p)
        G[τ], L = min(max_lag, time − 1); G[τ]_ij = Σ_k B_ki B_(k+τ)j.
    """
    B = np.asarray(B, float)
    m, p = B.shape
    L = min(max_lag, m - 1)
    nfft = int(2 ** np.ceil(np.log2(2 * m)))
    F = np.fft.rfft(B, nfft, axis=0)  # (f, p)
    # cross-correlation r_ij(tau) = sum_k B_ki B_(k+tau)j
    G = np.fft.irfft(np.conj(F)[:, :, None] * F[:, None, :], nfft, axis=0)[: L + 1]
    return G  # (L+1, p, p)


def sandwich_meat(B_axes, e_axes, valid, max_lag: int, taper: str = "none") -> np.ndarray:
    """The meat of the sandwich covariance for one window (module docstring).

    Σ_a Σ_τ w(τ) γ_a(τ) G_a(τ), the τ > 0 terms with their transposes: γ_a the residual
    autocovariance of AF axis a (:func:`residual_autocovariance`), G_a the lagged Gram matrices of
    B_ka (:func:`lagged_gram`), w the lag window (:func:`lag_taper`), τ up to
    min(``max_lag``, time − 1). Symmetrised.

    Parameters
    ----------
    B_axes : ndarray, shape (time, 3, p)
        B_ka = (A_kᵀ P_k)[:, a] per sample k and AF axis a.
    e_axes : ndarray, shape (time, 3)
        Residuals (m/s², AF).
    valid : ndarray of bool, shape (time,)
        Usable samples (the others enter as zero).
    max_lag : int
        Largest lag (samples), e.g. round(``estimate.hac_lag_s`` fs).
    taper : {"none", "bartlett", "parzen"}, optional
        Lag window (``estimate.hac_taper``).

    Returns
    -------
    ndarray, shape (p, p)
        The meat M (units of (B e)²); the covariance is N⁻¹ M N⁻¹ summed over windows.
    """
    m = B_axes.shape[0]
    L = min(max_lag, m - 1)
    w = lag_taper(L, taper)
    p = B_axes.shape[2]
    S = np.zeros((p, p))
    for a in range(B_axes.shape[1]):
        Ba = np.where(valid[:, None], B_axes[:, a, :], 0.0)
        g = residual_autocovariance(e_axes[:, a], valid, L) * w
        # Σ_τ g(τ) (G(τ) + G(τ)ᵀ) = Bᵀ (h ∗ B) with h the symmetric kernel h(±τ) = g(τ): each
        # column of B convolved once (zero outside the window, so nothing wraps), then one
        # product -- p convolutions in place of the p² lagged cross-correlations of lagged_gram
        h = np.concatenate([g[:0:-1], g])
        S += Ba.T @ signal.fftconvolve(Ba, h[:, None], mode="same", axes=0)
    return 0.5 * (S + S.T)


def welch_psd(x, fs_hz: float, nperseg: int):
    """One-sided PSD per column by Welch's method (Hann, 50 % overlap, mean removed per segment).

    Parameters
    ----------
    x : array_like, shape (time, n)
        Samples, along axis 0.
    fs_hz : float
        Sampling rate (Hz).
    nperseg : int
        Segment length (samples).

    Returns
    -------
    f : ndarray, shape (nperseg // 2 + 1,)
        Frequencies (Hz).
    S : ndarray, shape (nperseg // 2 + 1, n)
        PSD (units of x squared per Hz).
    """
    f, S = signal.welch(x, fs=fs_hz, nperseg=nperseg, axis=0, detrend="constant")
    return f, S


def psd_from_runs(x, runs, fs_hz: float, nperseg: int):
    """Welch PSD averaged over contiguous runs of ``x``.

    Each run contributes in proportion to its number of Welch segments, 1 + (n − nperseg) //
    (nperseg // 2); runs shorter than ``nperseg`` are skipped.

    Parameters
    ----------
    x : ndarray, shape (time, n)
        Samples (e.g. the band-passed linear accelerations, m/s², AF).
    runs : list of slice
        Contiguous stretches of good samples (:func:`cmoffset.estimator.prepare.noise_runs`).
    fs_hz : float
        Sampling rate (Hz).
    nperseg : int
        Welch segment length (samples; ``estimate.psd_nperseg``).

    Returns
    -------
    f : ndarray, shape (nperseg // 2 + 1,) or None
        Frequencies (Hz).
    S : ndarray, shape (nperseg // 2 + 1, n) or None
        One-sided PSD (units of x squared per Hz).
    n_segments : int
        Number of Welch segments averaged. (None, None, 0) when no run is long enough.
    """
    acc = None
    total = 0
    f = None
    for r in runs:
        n = r.stop - r.start
        if n < nperseg:
            continue
        nseg = 1 + (n - nperseg) // (nperseg // 2)
        f, S = welch_psd(x[r], fs_hz, nperseg)
        acc = S * nseg if acc is None else acc + S * nseg
        total += nseg
    if acc is None:
        return None, None, 0
    return f, acc / total, total


def whittle_fisher(A_win, valid, f_psd, S_psd, fs_hz: float, band_mask_fn) -> np.ndarray:
    """Whittle Fisher information of d for one window (the paper's model l = A d + noise).

    With the DFT Â(f_k) of the regressors and V_a(f_k) = n fs S_a(f_k) / 2,
    F = Σ_k Σ_a 2 Re(Â_kaᴴ Â_ka) / V_a(f_k) over the positive frequencies below Nyquist in the
    band (``band_mask_fn``); the PSD is interpolated linearly to the DFT bins. Symmetrised.

    Parameters
    ----------
    A_win : ndarray, shape (time, 3, p)
        Regressors of the window (1/s² for d in m), per AF axis.
    valid : ndarray of bool, shape (time,)
        Usable samples (the others are zeroed).
    f_psd : ndarray, shape (nf,)
        Frequencies of the PSD (Hz).
    S_psd : ndarray, shape (nf, 3)
        One-sided noise PSD per AF axis ((m/s²)²/Hz).
    fs_hz : float
        Sampling rate (Hz).
    band_mask_fn : callable
        ``band_mask_fn(f)`` -> bool array: the frequencies that count.

    Returns
    -------
    ndarray, shape (p, p)
        F (1/m² for the units above); F⁻¹ is the Cramér–Rao bound.
    """
    Aw = np.where(valid[:, None, None], A_win, 0.0)
    n = Aw.shape[0]
    Ah = np.fft.rfft(Aw, axis=0)  # (f, 3, p)
    fk = np.fft.rfftfreq(n, 1.0 / fs_hz)
    sel = band_mask_fn(fk) & (fk > 0) & (fk < fs_hz / 2)
    p = Aw.shape[2]
    F = np.zeros((p, p))
    for a in range(Aw.shape[1]):
        S = np.interp(fk[sel], f_psd, S_psd[:, a])
        V = n * fs_hz * S / 2.0
        Z = Ah[sel, a, :]
        F += 2.0 * np.real(np.einsum("ki,kj,k->ij", np.conj(Z), Z, 1.0 / V))
    return 0.5 * (F + F.T)


def whittle_score(X_win, e_win, valid, f_psd, S_psd, fs_hz: float, band_mask_fn) -> np.ndarray:
    """Whittle score (gradient of the log-likelihood) of a linear(ised) model for one window.

    Σ_k Σ_a 2 Re(X̂_kaᴴ ê_ka) / V_a(f_k), the companion of :func:`whittle_fisher` (same bins, same
    V_a). A Gauss-Newton step of the frequency-domain GLS is F⁻¹ times this.

    Parameters
    ----------
    X_win : ndarray, shape (time, 3, p)
        Regressors, per AF axis.
    e_win : ndarray, shape (time, 3)
        Residuals (m/s², AF).
    valid : ndarray of bool, shape (time,)
        Usable samples (the others are zeroed).
    f_psd : ndarray, shape (nf,)
        Frequencies of the PSD (Hz).
    S_psd : ndarray, shape (nf, 3)
        One-sided noise PSD per AF axis ((m/s²)²/Hz).
    fs_hz : float
        Sampling rate (Hz).
    band_mask_fn : callable
        ``band_mask_fn(f)`` -> bool array: the frequencies that count.

    Returns
    -------
    ndarray, shape (p,)
        The score.
    """
    Xw = np.where(valid[:, None, None], X_win, 0.0)
    ew = np.where(valid[:, None], e_win, 0.0)
    n = Xw.shape[0]
    Xh = np.fft.rfft(Xw, axis=0)
    eh = np.fft.rfft(ew, axis=0)
    fk = np.fft.rfftfreq(n, 1.0 / fs_hz)
    sel = band_mask_fn(fk) & (fk > 0) & (fk < fs_hz / 2)
    g = np.zeros(Xw.shape[2])
    for a in range(Xw.shape[1]):
        S = np.interp(fk[sel], f_psd, S_psd[:, a])
        V = n * fs_hz * S / 2.0
        g += 2.0 * np.real(np.einsum("ki,k,k->i", np.conj(Xh[sel, a, :]), eh[sel, a], 1.0 / V))
    return g


def regressor_noise_fisher(omega_dot_f, runs, valid, f_psd, S_psd, fs_hz: float, band_mask_fn,
                           design=None, max_stretches: int = 24):
    """Expected Whittle information that the noise of the ω̇ regressors alone gives a window.

    The information :func:`whittle_fisher` would find for a window of ``n`` = len(``valid``)
    samples from the ω̇ noise only — information that is not in the data. Measured, not modelled:
    stretches of the window's length of the band-passed ω̇ outside the windows (``runs``, finite
    samples only) are turned into design matrices (eq. 5, ``design``; products left out: ~1e-4 of
    the ω̇ terms) and passed through :func:`whittle_fisher` with the window's own ``valid`` mask,
    so that the DFT leakage of the window and of its masked samples into the band edges (where the
    noise PSD is small) counts alike. At most ``max_stretches`` stretches (each holds ~30
    independent in-band bins per axis, so 24 of them give the expectation to ~4 %).

    Parameters
    ----------
    omega_dot_f : array_like, shape (time, 3)
        Band-passed ACC ω̇ (rad/s², AF).
    runs : list of slice
        Stretches outside the windows (:func:`cmoffset.estimator.prepare.noise_runs`).
    valid : array_like of bool, shape (n,)
        The window's usable samples.
    f_psd : ndarray, shape (nf,)
        Frequencies of the PSD (Hz).
    S_psd : ndarray, shape (nf, 3)
        One-sided noise PSD of the linear accelerations per AF axis ((m/s²)²/Hz).
    fs_hz : float
        Sampling rate (Hz).
    band_mask_fn : callable
        ``band_mask_fn(f)`` -> bool array: the frequencies that count.
    design : callable, optional
        ``design(omega, omega_dot, products)`` -> (n, 3, p); default
        :func:`cmoffset.estimator.kinematics.design_matrix`.
    max_stretches : int, optional
        Largest number of stretches averaged.

    Returns
    -------
    ndarray, shape (p, p) or None
        The mean information, or None when no stretch is long enough.
    """
    n = int(np.asarray(valid).size)
    if design is None:
        design = design_matrix
    wd = np.asarray(omega_dot_f, float)
    acc, k = None, 0
    for r in runs:
        for i0 in range(r.start, r.stop - n + 1, n):
            x = wd[i0: i0 + n]
            if not np.all(np.isfinite(x)):
                continue
            A = design(None, x, np.zeros((n, 6)))
            F = whittle_fisher(A, valid, f_psd, S_psd, fs_hz, band_mask_fn)
            acc = F if acc is None else acc + F
            k += 1
            if k >= max_stretches:
                return acc / k
    return None if acc is None else acc / k
