"""Mission-level instrument calibration of the ACC angular channels.

Every event alone trusts the ACC angular channels as they come. Their errors repeat from
event to event: with the measured angular acceleration ω̇_ACC = K ω̇ (AF, K = diag(1 + s)
R(θ): per-axis scale errors s and a small misalignment θ), the offset solved from eq. 5 is
biased by about -(K - I) d (a 3 % scale error on ~100 µm: 3 µm, twice the per-event
Cramér–Rao bound), and no number of events averages it out. Here K is calibrated once per
satellite against the SCA1B attitude, which carries no ACC scale, and the ACC-only offsets
are solved again with ω̇ = K⁻¹ ω̇_ACC (method ``acc_cal``), their σ including K's.

Observation equation (per sub-manoeuvre w, AF):

    β_w = K y_w + n_β − K n_y                                        (cal-1)

β_w: the square-wave amplitude of the band-passed ACC ω̇ (:func:`acc_window_amplitudes`,
the same filtered square-wave basis as the SCA1B model); y_w: the square-wave amplitude of
the SCA1B attitude model of the same window (:func:`cmoffset.attitude.sca1b.fit_window_attitude`,
stored in estimate.json as ``sca1b.window_fits``), mapped SRF → AF. Both are noisy: y_w is
the errors-in-variables side. Windows enter only where the SCA1B amplitude has an in-band
SNR ≥ ``mission.min_sca_snr`` on its main axis, judged from the ACC amplitude
(|β|/σ_y, :func:`sca_snr_expected`) so that the selection does not bias y. Weights W_w = (C_β + K C_y Kᵀ)⁻¹
from the measured noise of both (ACC: sandwich over the in-window residual autocovariance;
SCA1B: the attitude fit's residual noise). The normal equations are corrected for the noise
in y (method of moments, E[y yᵀ] = ỹ ỹᵀ + C_y, :func:`angular_calibration_normal_equations`)
and combined with a weak prior K ~ I (``mission.ang_scale_prior_sigma``,
``mission.ang_misalign_prior_rad``), so that an entry the data do not inform stays at the
prior with the prior's σ; :func:`angular_calibration` reports which entries the data
determine (posterior variance below a quarter of the prior's).

The torquer-locked coupling a += C m(t) into the linear channels (:func:`coupling_adjustment`)
and the trims as an external scale check (:func:`trim_scale_check`) are here as well.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from cmoffset.estimator import filters as flt
from cmoffset.estimator import noise
from cmoffset.config import with_defaults
from cmoffset.frames import srf_from_af_matrix

log = logging.getLogger(__name__)

#: filtered.nc variable of the torquer dipole m(t) (A m², SRF; MAG1B torquer currents × gain)
#: passed through the event's cascade like the accelerations: the coupling's regressor
DIPOLE_VARIABLE = "mtq_dipole_filtered"


def mission_config(cfg: dict) -> dict:
    """The ``mission`` section, the schema's defaults for the keys it does not set.

    The defaults live in the config schema only (:func:`cmoffset.config.with_defaults`).

    Parameters
    ----------
    cfg : dict
        The configuration.

    Returns
    -------
    dict
        ``calibrate``, ``min_sca_snr``, ``ang_scale_prior_sigma``, ``ang_misalign_prior_rad``,
        ``determined_variance_ratio``, ``coupling``, ``coupling_prior_sigma``, ...
    """
    return with_defaults(cfg, "mission")


# ---------------------------------------------------------------------------------------
# per window: ACC and SCA1B square-wave amplitudes
# ---------------------------------------------------------------------------------------
def filtered_square_wave_basis(t, start: float, stop: float, period_s: float, sos, fs_hz: float,
                               zero_phase: bool = True, pad_s: float = 600.0) -> np.ndarray:
    """The two square-wave ω̇ shapes of a sub-manoeuvre band-passed by the cascade.

    The unit square wave and its linear amplitude drift
    (:func:`cmoffset.attitude.sca1b.square_wave_torque_basis`), filtered on a grid of its own
    (``fs_hz``, the window ± ``pad_s``, no detrending) and interpolated to ``t``: the shapes
    vanish outside the window, so any support that holds the cascade's impulse response
    (≈ 100 s at a 30 mHz high-pass) gives the response the event's filtering gives.

    Parameters
    ----------
    t : array_like, shape (n,)
        Output epochs (GPS s).
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period (s).
    sos : ndarray, shape (n_sections, 6)
        The Butterworth cascade (:func:`cmoffset.estimator.filters.butterworth_cascade`).
    fs_hz : float
        Sampling rate of the filtering grid (Hz), the ACC's.
    zero_phase : bool, optional
        Forward-backward filtering, as the event's.
    pad_s : float, optional
        Support of the filtering grid on each side of the window (s).

    Returns
    -------
    ndarray, shape (n, 2)
        The band-passed unit shapes (dimensionless).
    """
    from cmoffset.attitude.sca1b import square_wave_torque_basis

    tg = np.arange(start - pad_s, stop + pad_s, 1.0 / fs_hz)
    B = square_wave_torque_basis(tg, start, stop, period_s)
    Bf = flt.filter_segments(B, [slice(0, tg.size)], sos, "none", zero_phase)
    t = np.asarray(t, float)
    return np.column_stack([np.interp(t, tg, Bf[:, j]) for j in range(2)])


def acc_noise_autocovariance(omega_dot_f, outside, fs_hz: float, max_lag_s: float = 60.0) -> np.ndarray:
    """Autocovariance γ_a(τ) of the band-passed ACC ω̇ noise, per AF axis.

    From the samples ``outside`` every window's response (:func:`cmoffset.estimator.noise.residual_autocovariance`),
    τ = 0 .. ``max_lag_s``.

    Parameters
    ----------
    omega_dot_f : array_like, shape (n, 3)
        Band-passed ACC ω̇ (rad/s², AF); non-finite samples are left out.
    outside : array_like of bool, shape (n,)
        Samples away from every window's response.
    fs_hz : float
        Sampling rate (Hz).
    max_lag_s : float, optional
        Largest lag (s).

    Returns
    -------
    ndarray, shape (L + 1, 3)
        γ_a(τ) (rad²/s⁴), L = round(``max_lag_s`` fs).
    """
    wd = np.asarray(omega_dot_f, float)
    out = np.asarray(outside, bool) & np.all(np.isfinite(wd), axis=1)
    L = int(round(max_lag_s * fs_hz))
    return np.column_stack([noise.residual_autocovariance(np.where(out, wd[:, a], 0.0), out, L)
                            for a in range(3)])


def acc_window_amplitudes(omega_dot_f, valid, basis_f, gamma):
    """Square-wave amplitude β of the band-passed ACC ω̇ in one window, per AF axis, and its variance.

    Least squares ω̇_f,a(t) = β_a0 b0(t) + β_a1 b1(t) over the usable samples (``basis_f`` from
    :func:`filtered_square_wave_basis`). Var(β) = (XᵀX)⁻¹ M (XᵀX)⁻¹ with
    M = Σ_τ γ_a(τ) Σ_k X_k X_(k+τ)ᵀ and γ_a the noise autocovariance measured outside the windows
    (:func:`acc_noise_autocovariance`): the band-passed noise is correlated over ~1/(2 · 0.14 Hz).
    Not the in-window residuals: they hold the part of the true ω̇ that the two shapes do not
    describe (slowly turning field, gyroscopic and gravity-gradient torques), ~0.7 % of the
    signal, deterministic and orthogonal to the basis, which does not scatter β.

    Parameters
    ----------
    omega_dot_f : array_like, shape (n, 3)
        Band-passed ACC ω̇ of the window's samples (rad/s², AF).
    valid : array_like of bool, shape (n,)
        Usable samples (the others are set to zero).
    basis_f : array_like, shape (n, 2)
        The band-passed unit shapes at those samples.
    gamma : array_like, shape (L + 1, 3)
        Noise autocovariance per AF axis (rad²/s⁴), lags 0 .. L samples.

    Returns
    -------
    beta : ndarray, shape (3,)
        β0, the square-wave amplitude (rad/s², AF).
    var_beta : ndarray, shape (3,)
        Its variance (rad²/s⁴).
    """
    X = np.asarray(basis_f, float)
    wd = np.asarray(omega_dot_f, float)
    v = np.asarray(valid, bool)
    Xv = np.where(v[:, None], X, 0.0)
    XtX_inv = np.linalg.inv(Xv.T @ Xv)
    g = np.asarray(gamma, float)
    G = noise.lagged_gram(Xv, g.shape[0] - 1)
    beta, var = np.zeros(3), np.zeros(3)
    for a in range(3):
        coef = XtX_inv @ (Xv.T @ np.where(v, wd[:, a], 0.0))
        L = min(g.shape[0], G.shape[0])
        Gs = np.tensordot(g[1:L, a], G[1:L], axes=(0, 0))
        M = g[0, a] * G[0] + Gs + Gs.T
        C = XtX_inv @ M @ XtX_inv
        beta[a], var[a] = coef[0], C[0, 0]
    return beta, var


def sca_window_amplitudes_af(window_fit: dict, R) -> tuple[np.ndarray, np.ndarray]:
    """SCA1B square-wave amplitude of one window in AF, and its variance.

    y_AF = Rᵀ α_SRF, its variance (R²)ᵀ σ²_SRF (independent per SRF axis: the attitude fit is per
    axis). A ``None`` amplitude or σ becomes NaN.

    Parameters
    ----------
    window_fit : dict
        One entry of ``sca1b.window_fits`` of estimate.json: ``amp_srf_rad_s2``,
        ``sigma_amp_srf_rad_s2`` (3 values each, SRF).
    R : array_like, shape (3, 3)
        v_SRF = R v_AF (:func:`cmoffset.frames.srf_from_af_matrix`).

    Returns
    -------
    y : ndarray, shape (3,)
        Amplitude (rad/s², AF).
    var_y : ndarray, shape (3,)
        Its variance (rad²/s⁴).
    """
    a = np.array([np.nan if v is None else v for v in window_fit["amp_srf_rad_s2"]], float)
    s = np.array([np.nan if v is None else v for v in window_fit["sigma_amp_srf_rad_s2"]], float)
    R = np.asarray(R, float)
    return R.T @ a, (R.T**2) @ s**2


def window_amplitude_pairs(filtered, estimate: dict, cfg: dict) -> list[dict]:
    """(β_w, C_β, y_w, C_y) of every window of one event: the data of eq. cal-1.

    Only the windows that both the ACC solution (``acc.windows_used``) and the SCA1B attitude model
    (``sca1b.window_fits``) used, with at least 100 samples and a finite, positive SCA1B variance.
    The ACC noise autocovariance comes from the samples more than 90 s from every window, up to
    ``estimate.hac_lag_s``; the cascade is rebuilt from ``filters`` at 10 Hz.

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc (:func:`cmoffset.estimator.prepare.prepare_event`): ``ang_acc_filtered``,
        ``used``, ``window``, attrs ``windows_start`` / ``windows_stop``.
    estimate : dict
        Its estimate.json.
    cfg : dict
        The configuration (``filters``, ``estimate``, ``windows``, ``af_to_srf``).

    Returns
    -------
    list of dict
        Per window: ``event_id``, ``start`` (GPS s), ``kind``, ``beta_af`` (3,) and
        ``var_beta_af`` (3,) (rad/s², rad²/s⁴), ``y_af`` and ``var_y_af`` (SCA1B, AF), ``snr_sca``
        (max over the axes of |y|/σ_y, observed) and ``snr_sca_expected``
        (:func:`sca_snr_expected`, the selection's). Empty when the event has no SCA1B window fits or no
        ``ang_acc_filtered``.
    """
    sca = (estimate or {}).get("sca1b") or {}
    acc = (estimate or {}).get("acc") or {}
    fits = sca.get("window_fits") or []
    if not fits or "ang_acc_filtered" not in filtered:
        return []
    ec = with_defaults(cfg, "estimate")
    period = float(with_defaults(cfg, "windows")["period_s"])
    # the filter the event was prepared with (filtered.nc's attrs), not one rebuilt from cfg
    fs = float(filtered.attrs["sampling_hz"])
    sos = np.asarray(filtered.attrs["sos"], float).reshape(-1, 6)
    zp = bool(int(filtered.attrs["zero_phase"]))
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    t = np.asarray(filtered["time"].values, float)
    wd = np.asarray(filtered["ang_acc_filtered"].transpose("time", "axis").values, float)
    used = np.asarray(filtered["used"].values, bool)
    win = np.asarray(filtered["window"].values, int)
    starts = np.atleast_1d(np.asarray(filtered.attrs.get("windows_start", []), float))
    stops = np.atleast_1d(np.asarray(filtered.attrs.get("windows_stop", []), float))
    acc_starts = [float(w["start"]) for w in acc.get("windows_used", [])]
    # noise: samples at least ``response_s`` from every window (the cascade's response to
    # the square wave has decayed by then: its 30 mHz high-pass rings for ~1-2 cycles)
    response_s = 90.0
    outside = np.ones(t.size, bool)
    for a_, b_ in zip(starts, stops):
        outside &= (t < a_ - response_s) | (t > b_ + response_s)
    gamma = acc_noise_autocovariance(wd, outside, fs, float(ec["hac_lag_s"]))
    out = []
    for f in fits:
        i = np.flatnonzero(np.abs(starts - float(f["start"])) < 1e-3)
        if i.size != 1 or not any(abs(s - float(f["start"])) < 1e-3 for s in acc_starts):
            continue
        i = int(i[0])
        sel = np.flatnonzero(win == i)
        if sel.size < 100:
            continue
        sl = slice(sel[0], sel[-1] + 1)
        basis = filtered_square_wave_basis(t[sl], starts[i], stops[i], period, sos, fs, zp)
        beta, var_beta = acc_window_amplitudes(wd[sl], used[sl], basis, gamma)
        y, var_y = sca_window_amplitudes_af(f, R)
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(var_y)) and np.all(var_y > 0)):
            continue
        out.append({"event_id": estimate.get("event_id"), "start": starts[i], "kind": f.get("kind"),
                    "beta_af": beta, "var_beta_af": var_beta, "y_af": y, "var_y_af": var_y,
                    "snr_sca": float(np.max(np.abs(y) / np.sqrt(var_y))),
                    "snr_sca_expected": sca_snr_expected(beta, var_y)})
    return out


# ---------------------------------------------------------------------------------------
# the calibration matrix K
# ---------------------------------------------------------------------------------------
def angular_calibration_normal_equations(beta, var_beta, y, var_y, K_weights):
    """Normal equations of eq. cal-1 for k = vec(K), corrected for the noise of the regressor y.

    k is row-major: k[3a + b] = K_ab. With Y_w = I₃ ⊗ y_wᵀ (β_w = Y_w k) and
    W_w = (C_β + K C_y Kᵀ)⁻¹, YᵀWY = W ⊗ y yᵀ and YᵀWβ = (W β) ⊗ y. Since E[y yᵀ] = ỹ ỹᵀ + C_y,
    the corrected normal matrix Σ W ⊗ (y yᵀ − C_y) makes E[N_c k − b] = 0 at the true K (no
    errors-in-variables attenuation). C_β and C_y are diagonal.

    Parameters
    ----------
    beta : array_like, shape (n, 3)
        ACC square-wave amplitudes β_w (rad/s², AF), one row per window.
    var_beta : array_like, shape (n, 3)
        Their variances (rad²/s⁴).
    y : array_like, shape (n, 3)
        SCA1B square-wave amplitudes y_w (rad/s², AF).
    var_y : array_like, shape (n, 3)
        Their variances (rad²/s⁴).
    K_weights : array_like, shape (3, 3)
        The K of the weights W_w.

    Returns
    -------
    Nc : ndarray, shape (9, 9)
        The corrected normal matrix Σ W ⊗ (y yᵀ − C_y).
    b : ndarray, shape (9,)
        Σ (W β) ⊗ y.
    N : ndarray, shape (9, 9)
        The uncorrected matrix Σ W ⊗ y yᵀ (the information, for the covariance).
    """
    beta, var_beta = np.atleast_2d(beta), np.atleast_2d(var_beta)
    y, var_y = np.atleast_2d(y), np.atleast_2d(var_y)
    K = np.asarray(K_weights, float)
    n = y.shape[0]
    Cy = np.zeros((n, 3, 3))
    Cy[:, np.arange(3), np.arange(3)] = var_y
    Cr = np.einsum("ab,nbc,dc->nad", K, Cy, K)
    Cr[:, np.arange(3), np.arange(3)] += var_beta
    W = np.linalg.inv(Cr)
    yy = np.einsum("ni,nj->nij", y, y)
    N = np.einsum("nab,nij->aibj", W, yy).reshape(9, 9)
    Nc = np.einsum("nab,nij->aibj", W, yy - Cy).reshape(9, 9)
    b = np.einsum("nab,nb,ni->ai", W, beta, y).reshape(9)
    return Nc, b, N


def angular_calibration_prior(scale_sigma: float, misalign_sigma_rad: float):
    """The prior K ~ I of the angular calibration.

    Diagonal entries (1 + s) of sd ``scale_sigma``, off-diagonal entries (misalignment, rad) of sd
    ``misalign_sigma_rad``, all independent.

    Parameters
    ----------
    scale_sigma : float
        Prior sd of each angular scale (``mission.ang_scale_prior_sigma``).
    misalign_sigma_rad : float
        Prior sd of each off-diagonal entry (rad; ``mission.ang_misalign_prior_rad``).

    Returns
    -------
    k0 : ndarray, shape (9,)
        Prior mean vec(I), row-major.
    P0 : ndarray, shape (9, 9)
        Prior information, diag(1 / sd²).
    """
    k0 = np.eye(3).ravel()
    sd = np.where(np.eye(3, dtype=bool).ravel(), scale_sigma, misalign_sigma_rad)
    return k0, np.diag(1.0 / sd**2)


def calibration_fixing_undetermined(Nc, b, N, P0, k0, determined):
    """k and its covariance with the undetermined entries held at the prior mean.

    With F the undetermined and D the determined entries: k_D = A_DD⁻¹ (b_D + P0_DD k0_D −
    Nc_DF k0_F), A = Nc + P0, and k_F = k0_F (no correction there). The method-of-moments
    correction is unstable where a regressor's SNR is low (Nc_FF ≈ N_FF − Σ C_y ≈ 0: the estimate
    of such an entry is pulled by noise beyond its prior), so those entries are not estimated.
    Their error e_F = k0_F − k_F has the prior's covariance Σ_F and reaches k_D through
    G = A_DD⁻¹ Nc_DF: cov_DD = A_DD⁻¹ (N + P0)_DD A_DD⁻¹ + G Σ_F Gᵀ, cov_DF = −G Σ_F,
    cov_FF = Σ_F.

    Parameters
    ----------
    Nc : ndarray, shape (9, 9)
        Corrected normal matrix (:func:`angular_calibration_normal_equations`).
    b : ndarray, shape (9,)
        Right-hand side.
    N : ndarray, shape (9, 9)
        Uncorrected normal matrix (the information).
    P0 : ndarray, shape (9, 9)
        Prior information (diagonal; :func:`angular_calibration_prior`).
    k0 : ndarray, shape (9,)
        Prior mean.
    determined : array_like of bool, shape (9,)
        The entries the data determine.

    Returns
    -------
    k : ndarray, shape (9,)
        vec(K), row-major.
    cov : ndarray, shape (9, 9)
        Its covariance.
    """
    D = np.flatnonzero(determined)
    F = np.flatnonzero(~np.asarray(determined, bool))
    k = np.asarray(k0, float).copy()
    cov = np.zeros((k.size, k.size))
    SF = np.diag(1.0 / np.diag(P0)[F])
    cov[np.ix_(F, F)] = SF
    if D.size:
        A = (Nc + P0)[np.ix_(D, D)]
        Ai = np.linalg.inv(A)
        k[D] = Ai @ (b[D] + (P0 @ k0)[D] - Nc[np.ix_(D, F)] @ k0[F])
        G = Ai @ Nc[np.ix_(D, F)]
        cov[np.ix_(D, D)] = Ai @ (N + P0)[np.ix_(D, D)] @ Ai + G @ SF @ G.T
        cov[np.ix_(D, F)] = -G @ SF
        cov[np.ix_(F, D)] = (-G @ SF).T
    return k, cov


def sca_snr_expected(beta_af, var_y_af) -> float:
    """The SCA1B SNR a window would have without the SCA1B's own noise: max_a |β_a| / σ_y,a.

    The window selection of :func:`angular_calibration` uses it instead of the observed
    |y|/σ_y. Selecting on the noisy y itself keeps the windows whose noise happened to add to
    the amplitude (a truncated normal: the kept |y| are too large, K = β/y too small). β (the
    ACC amplitude, K ≈ I, SNR ~10³) is noise-free on that scale and independent of the SCA1B
    noise, so selecting on it does not bias y. Measured on windows of true SNR 4-25 around a
    threshold of 10 (tests/unit/mission/test_calibration_selection.py), the old rule's bias was small, about
    −0.1 % on the diagonal of K (1 standard error of 150 draws), against σ_K of 0.4-2 %; the
    rule is kept for being right by construction, not for a large effect.

    Parameters
    ----------
    beta_af : array_like, shape (3,)
        The window's ACC square-wave amplitudes (rad/s², AF).
    var_y_af : array_like, shape (3,)
        The variances of its SCA1B amplitudes (rad²/s⁴, AF).

    Returns
    -------
    float
        The expected SNR (dimensionless); 0 where a variance is not positive and finite.
    """
    b = np.abs(np.asarray(beta_af, float))
    v = np.asarray(var_y_af, float)
    ok = np.isfinite(v) & (v > 0) & np.isfinite(b)
    return float(np.max(b[ok] / np.sqrt(v[ok]))) if ok.any() else 0.0


def angular_calibration(pairs: list[dict], min_sca_snr: float = 10.0, scale_sigma: float = 0.05,
                        misalign_sigma_rad: float = 0.005, determined_ratio: float = 0.25,
                        n_iter: int = 5) -> dict:
    """The 3x3 angular calibration K of the ACC angular channels (AF) against SCA1B (eq. cal-1).

    Over all windows of a satellite's events. Windows whose expected SCA1B SNR
    (:func:`sca_snr_expected`, max |β_a|/σ_y,a) is below ``min_sca_snr`` are left out (their y
    would carry more noise than signal); the selection is on β, not on the noisy y, so that it
    does not bias the y it keeps. k̂ = (N_c + P0)⁻¹ (b + P0 k0), iterated ``n_iter`` times for the weights' dependence
    on K. The stated variances of β and y are then scaled by the a posteriori variance of unit
    weight max(1, χ²/dof) (as the paper's eq. 10) of the windows' residuals r_w = β_w − K y_w
    against C_β + K C_y Kᵀ (3 n_w − 9 degrees of freedom), which is reported as ``sigma0_sq`` =
    χ²/dof (below 1: the stated σ are conservative), and K is iterated again. Covariance
    (N_c + P0)⁻¹ (N + P0) (N_c + P0)⁻¹ (the sandwich of the corrected estimator; N_c ≈ N when the
    SNR is high). Entries whose posterior variance stays above ``determined_ratio`` times the
    prior's are then held at the prior (:func:`calibration_fixing_undetermined`).

    Parameters
    ----------
    pairs : list of dict
        :func:`window_amplitude_pairs` of every event.
    min_sca_snr : float, optional
        Smallest expected SCA1B SNR max_a |β_a|/σ_y,a of a window that enters
        (``mission.min_sca_snr``).
    scale_sigma : float, optional
        Prior sd of the angular scales (``mission.ang_scale_prior_sigma``).
    misalign_sigma_rad : float, optional
        Prior sd of the misalignments (rad; ``mission.ang_misalign_prior_rad``).
    determined_ratio : float, optional
        Posterior / prior variance below which an entry counts as determined
        (``mission.determined_variance_ratio``).
    n_iter : int, optional
        Iterations for the weights' dependence on K.

    Returns
    -------
    dict
        ``K`` (3, 3), ``cov_k`` (9, 9; row-major vec(K)), ``sigma_K`` (3, 3), ``determined``
        (3, 3 bool; the others are K = I there with the prior's σ), ``chi2``, ``dof``,
        ``sigma0_sq`` (χ²/dof), ``n_windows``, ``n_rejected``, ``min_sca_snr``,
        ``prior_scale_sigma``, ``prior_misalign_sigma_rad``, ``information_eigenvalues_rel_prior``
        (eigenvalues of the data information N in units of the prior information: > 1 means the
        data dominate), ``correlation`` (9, 9). Without windows: K = I with the prior covariance.
    """
    k0, P0 = angular_calibration_prior(scale_sigma, misalign_sigma_rad)
    keep = [p for p in pairs if p["snr_sca_expected"] >= min_sca_snr]
    out = {"n_windows": len(keep), "n_rejected": len(pairs) - len(keep), "min_sca_snr": float(min_sca_snr),
           "prior_scale_sigma": float(scale_sigma), "prior_misalign_sigma_rad": float(misalign_sigma_rad)}
    K = np.eye(3)
    if keep:
        beta = np.array([p["beta_af"] for p in keep])
        vb = np.array([p["var_beta_af"] for p in keep])
        y = np.array([p["y_af"] for p in keep])
        vy = np.array([p["var_y_af"] for p in keep])
        for _ in range(n_iter):
            Nc, b, N = angular_calibration_normal_equations(beta, vb, y, vy, K)
            k = np.linalg.solve(Nc + P0, b + P0 @ k0)
            K = k.reshape(3, 3)
        Nc, b, N = angular_calibration_normal_equations(beta, vb, y, vy, K)
        r = beta - y @ K.T
        Cr = np.einsum("ab,nb,cb->nac", K, vy, K) + np.einsum("na,ab->nab", vb, np.eye(3))
        chi2 = float(np.einsum("na,na->", r, np.linalg.solve(Cr, r[..., None])[..., 0]))
        dof = 3 * len(keep) - 9
        # a posteriori variance of unit weight (as eq. 10), applied only where it exceeds 1
        # (unmodelled scatter widens σ). Below 1 it is not applied: on the simulator σ0² ≈ 0.3
        # because the attitude fit's white-noise σ of the roll amplitudes counts long-period
        # star-camera error the 83 mHz amplitude is insensitive to, while the pitch amplitudes'
        # σ is about right (scaling all down made the pitch scale 3σ off); one factor for
        # all windows cannot tell them apart (a per-axis variance-component estimate could)
        s0 = max(1.0, chi2 / dof) if dof > 0 else 1.0
        for _ in range(n_iter):
            Nc, b, N = angular_calibration_normal_equations(beta, vb * s0, y, vy * s0, K)
            K = np.linalg.solve(Nc + P0, b + P0 @ k0).reshape(3, 3)
        A_inv = np.linalg.inv(Nc + P0)
        cov = A_inv @ (N + P0) @ A_inv
        det = np.diag(cov) < determined_ratio / np.diag(P0)
        k, cov = calibration_fixing_undetermined(Nc, b, N, P0, k0, det)
        K = k.reshape(3, 3)
        birge = chi2 / dof if dof > 0 else float("nan")
        s = np.sqrt(np.diag(P0))
        lam = np.linalg.eigvalsh((N / s[:, None]) / s[None, :])
    else:
        cov = np.linalg.inv(P0)
        det = np.zeros(9, bool)
        chi2, dof, birge, lam = float("nan"), 0, 1.0, np.zeros(9)
    sig = np.sqrt(np.diag(cov))
    out.update({"K": K, "cov_k": cov, "sigma_K": sig.reshape(3, 3),
                "determined": det.reshape(3, 3),
                "chi2": chi2, "dof": int(dof), "sigma0_sq": float(birge),
                "information_eigenvalues_rel_prior": lam,
                "correlation": cov / np.outer(sig, sig)})
    return out


# ---------------------------------------------------------------------------------------
# the calibrated ACC-only offsets (method acc_cal)
# ---------------------------------------------------------------------------------------
def _used_samples(filtered, estimate: dict) -> np.ndarray:
    """The samples of filtered.nc the event's ACC solution used (its windows, finite l and ω̇)."""
    acc = estimate["acc"]
    lin = np.asarray(filtered["lin_acc_filtered"].transpose("time", "axis").values, float)
    wd = np.asarray(filtered["ang_acc_filtered"].transpose("time", "axis").values, float)
    used = np.asarray(filtered["used"].values, bool)
    win = np.asarray(filtered["window"].values, int)
    starts = np.atleast_1d(np.asarray(filtered.attrs.get("windows_start", []), float))
    idx = [int(np.argmin(np.abs(starts - float(w["start"])))) for w in acc.get("windows_used", [])]
    return used & np.isin(win, idx) & np.all(np.isfinite(lin), axis=1) & np.all(np.isfinite(wd), axis=1)


def _event_design(filtered, estimate: dict):
    """(t, l (n, 3), ω̇ (n, 3), P (3,), det_idx) of the samples the ACC solution used."""
    acc = estimate["acc"]
    t = np.asarray(filtered["time"].values, float)
    lin = np.asarray(filtered["lin_acc_filtered"].transpose("time", "axis").values, float)
    wd = np.asarray(filtered["ang_acc_filtered"].transpose("time", "axis").values, float)
    sel = _used_samples(filtered, estimate)
    d_af = np.array([np.nan if v is None else v for v in acc["d_af_um"]], float)
    return t[sel], lin[sel], wd[sel], np.flatnonzero(np.isfinite(d_af))


def coupling_event_block(filtered, estimate: dict, K) -> dict | None:
    """One event's data of the joint coupling adjustment (:func:`coupling_adjustment`).

    The ω̇ part of the design of eq. 5 from the calibrated ω̇ (K⁻¹ ω̇_ACC), l, the filtered dipole
    m_f (SRF) and the window of each sample the ACC solution used.

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc, with :data:`DIPOLE_VARIABLE`.
    estimate : dict
        Its estimate.json (``acc``: ``d_af_um``, ``windows_used``).
    K : array_like, shape (3, 3)
        The angular calibration (:func:`angular_calibration`).

    Returns
    -------
    dict or None
        ``A`` (n, 3, 3; 1/s², AF), ``l`` (n, 3; m/s², AF), ``m_f`` (n, 3; A m², SRF), ``window``
        (n,), ``event_id``, ``fs_hz`` (the rate filtered.nc was prepared at); None where filtered.nc holds no dipole, the event has no ACC solution,
        or fewer than 10 samples are usable.
    """
    acc = (estimate or {}).get("acc") or {}
    if DIPOLE_VARIABLE not in filtered or acc.get("d_af_um") is None or not acc.get("windows_used"):
        return None
    sel = _used_samples(filtered, estimate)
    m_f = np.asarray(filtered[DIPOLE_VARIABLE].transpose("time", ...).values, float)
    sel &= np.all(np.isfinite(m_f), axis=1)
    if sel.sum() < 10:
        return None
    lin = np.asarray(filtered["lin_acc_filtered"].transpose("time", "axis").values, float)[sel]
    wd = np.asarray(filtered["ang_acc_filtered"].transpose("time", "axis").values, float)[sel]
    Kinv = np.linalg.inv(np.asarray(K, float))
    return {"A": angular_design_matrix(wd @ Kinv.T), "l": lin, "m_f": m_f[sel],
            "window": np.asarray(filtered["window"].values, int)[sel], "event_id": estimate.get("event_id"),
            "fs_hz": float(filtered.attrs["sampling_hz"])}


def coupling_solution_jacobian(omega_dot_f, m_f_srf, p_diag, det_idx, K, R) -> np.ndarray:
    """∂d/∂C of the calibrated solution (eq. cal-3).

    Removing a coupling Rᵀ C m_f(t) from l changes eq. 7 by

        Δd = −N⁻¹ Aᵀ P X_C vec(C),   X_C = ∂l/∂vec(C) (cal-2),   N = Aᵀ P A        (cal-3)

    (linear in C: exact), with A the ω̇ part of eq. 5 from K⁻¹ ω̇ (:func:`angular_design_matrix`).

    Parameters
    ----------
    omega_dot_f : array_like, shape (n, 3)
        Band-passed ACC ω̇ (rad/s², AF) of the used samples.
    m_f_srf : array_like, shape (n, 3)
        Band-passed torquer dipole (A m², SRF) at those samples.
    p_diag : array_like, shape (3,)
        Axis weights P (``estimate.weights_af``, eq. 8).
    det_idx : array_like of int
        The determined AF components of d.
    K : array_like, shape (3, 3)
        The angular calibration.
    R : array_like, shape (3, 3)
        v_SRF = R v_AF.

    Returns
    -------
    ndarray, shape (m, 9)
        ∂d/∂vec(C) (m per (m/s² per A m²)), C row-major, SRF; m = len(det_idx).
    """
    det = np.asarray(det_idx, int)
    Kinv = np.linalg.inv(np.asarray(K, float))
    A = angular_design_matrix(np.asarray(omega_dot_f, float) @ Kinv.T)[:, :, det]
    Pk = np.asarray(p_diag, float)
    N = np.einsum("kai,a,kaj->ij", A, Pk, A)
    X = coupling_design_rows(m_f_srf, R)
    return -np.linalg.solve(N, np.einsum("kai,a,kaj->ij", A, Pk, X))


def angular_design_matrix(omega_dot_af) -> np.ndarray:
    """The ω̇ part of eq. 5, A(ω̇) d = −ω̇ × d.

    The ω-quadratic terms are left out: with ω ≈ ω̇ T/4 inside a square wave of period T they are
    |ω|²/|ω̇| ≈ |ω̇| T²/16 ≈ 1.4e-5 · 9 ≈ 1e-4 of the ω̇ terms, and enter the calibration change
    ``d(K) − d(I)`` (a few µm) only at that relative level (< 1e-3 µm).

    Parameters
    ----------
    omega_dot_af : array_like, shape (n, 3)
        Angular acceleration (rad/s², AF).

    Returns
    -------
    ndarray, shape (n, 3, 3)
        A (1/s²): l (m/s²) = A d (m) per sample.
    """
    from cmoffset.estimator.kinematics import design_matrix

    wd = np.asarray(omega_dot_af, float)
    return design_matrix(None, wd, np.zeros((wd.shape[0], 6)))


def calibrated_solution_change(lin_f, omega_dot_f, p_diag, det_idx, K) -> np.ndarray:
    """d(K) − d(I): the change of eq. 7 when the ACC ω̇ is replaced by K⁻¹ ω̇.

    Both weighted least squares over the same samples, with the ω̇ part of eq. 5 only
    (:func:`angular_design_matrix`).

    Parameters
    ----------
    lin_f : array_like, shape (n, 3)
        Band-passed linear accelerations (m/s², AF) of the used samples.
    omega_dot_f : array_like, shape (n, 3)
        Band-passed ACC ω̇ (rad/s², AF) at those samples.
    p_diag : array_like, shape (3,)
        Axis weights P (eq. 8).
    det_idx : array_like of int
        The determined AF components.
    K : array_like, shape (3, 3)
        The angular calibration.

    Returns
    -------
    ndarray, shape (m,)
        d(K) − d(I) (m, AF), the determined components.
    """
    det = np.asarray(det_idx, int)
    Pk = np.asarray(p_diag, float)

    def wls(wd):
        A = angular_design_matrix(wd)[:, :, det]
        N = np.einsum("kai,a,kaj->ij", A, Pk, A)
        return np.linalg.solve(N, np.einsum("kai,a,ka->i", A, Pk, lin_f))

    Kinv = np.linalg.inv(np.asarray(K, float))
    return wls(omega_dot_f @ Kinv.T) - wls(omega_dot_f)


def calibration_jacobian(lin_f, omega_dot_f, p_diag, det_idx, K, step: float = 1e-5) -> np.ndarray:
    """∂d/∂k of the calibrated solution, by central differences.

    d is smooth in K: the second-order error is ~ step² |d| ≈ 1e-8 µm.

    Parameters
    ----------
    lin_f : array_like, shape (n, 3)
        Band-passed linear accelerations (m/s², AF).
    omega_dot_f : array_like, shape (n, 3)
        Band-passed ACC ω̇ (rad/s², AF).
    p_diag : array_like, shape (3,)
        Axis weights P (eq. 8).
    det_idx : array_like of int
        The determined AF components.
    K : array_like, shape (3, 3)
        The angular calibration at which the derivative is taken.
    step : float, optional
        Difference step in each entry of K.

    Returns
    -------
    ndarray, shape (m, 9)
        ∂d/∂K_ab (m per unit of K_ab), k row-major.
    """
    K = np.asarray(K, float)
    J = np.zeros((len(det_idx), 9))
    for j in range(9):
        E = np.zeros(9)
        E[j] = step
        dp = calibrated_solution_change(lin_f, omega_dot_f, p_diag, det_idx, K + E.reshape(3, 3))
        dm = calibrated_solution_change(lin_f, omega_dot_f, p_diag, det_idx, K - E.reshape(3, 3))
        J[:, j] = (dp - dm) / (2 * step)
    return J


def linear_scale_jacobian(lin_f, omega_dot_f, p_diag, det_idx, K, d_af_m) -> np.ndarray:
    """∂d/∂s_a for relative scale errors s_a of the linear axes a (AF).

    A linear scale error scales l_a: Δd = N⁻¹ Aᵀ P (e_a ⊙ A d) to first order, A from K⁻¹ ω̇.

    Parameters
    ----------
    lin_f : array_like, shape (n, 3)
        Band-passed linear accelerations (m/s², AF); not used (the fit A d stands for them).
    omega_dot_f : array_like, shape (n, 3)
        Band-passed ACC ω̇ (rad/s², AF).
    p_diag : array_like, shape (3,)
        Axis weights P (eq. 8).
    det_idx : array_like of int
        The determined AF components.
    K : array_like, shape (3, 3)
        The angular calibration.
    d_af_m : array_like, shape (3,)
        d (m, AF).

    Returns
    -------
    ndarray, shape (m, 3)
        ∂d/∂s_a (m).
    """
    det = np.asarray(det_idx, int)
    Kinv = np.linalg.inv(np.asarray(K, float))
    A = angular_design_matrix(omega_dot_f @ Kinv.T)[:, :, det]
    Pk = np.asarray(p_diag, float)
    N = np.einsum("kai,a,kaj->ij", A, Pk, A)
    fit = np.einsum("kaj,j->ka", A, np.asarray(d_af_m, float)[det])
    J = np.zeros((det.size, 3))
    for a in range(3):
        dl = np.zeros_like(fit)
        dl[:, a] = fit[:, a]
        J[:, a] = np.linalg.solve(N, np.einsum("kai,a,ka->i", A, Pk, dl))
    return J


def calibrated_offset(filtered, estimate: dict, calibration: dict, cfg: dict, coupling: dict | None = None) -> dict:
    """The ``acc_cal`` solution of one event.

    The ACC-only offset with the angular channels calibrated by K and, with ``coupling``
    (:func:`coupling_adjustment` over the satellite's events), the torquer-locked coupling removed
    (eq. cal-3), and its covariance

        C = C_noise + σ_lin² J_s J_sᵀ + J_K C_K J_Kᵀ + J_C C_C J_Cᵀ      (SRF, µm²)

    C_noise: the event's residual-correlation-aware noise covariance (estimate.json
    ``cov_srf_um2``; K changes it by |K − I| ≲ 3 %), σ_lin = ``estimate.scale_factor_sigma`` (the
    linear channels' scale errors, which SCA1B cannot calibrate), J_K C_K J_Kᵀ the calibration's
    own uncertainty. d_cal = d_acc + [d(K) − d(I)] keeps everything the event's solution did
    (pulses, gaps, nuisance regressors) and changes only the angular scale.

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc.
    estimate : dict
        Its estimate.json (``acc``: ``d_af_um``, ``d_srf_um``, ``cov_srf_um2``, ``windows_used``).
    calibration : dict
        :func:`angular_calibration`: ``K``, ``cov_k``.
    cfg : dict
        The configuration (``estimate``, ``af_to_srf``).
    coupling : dict, optional
        :func:`coupling_adjustment` (``C``, ``cov``); used where filtered.nc holds the dipole.

    Returns
    -------
    dict
        ``d_srf_um``, ``sigma_srf_um``, ``cov_srf_um2``, ``shift_srf_um`` (d(K) − d(I)),
        ``sigma_calibration_srf_um``, ``sigma_coupling_srf_um``, ``coupling_shift_srf_um``,
        ``n_windows``, ``status`` (the ACC solution's); only ``d_srf_um``, ``sigma_srf_um`` (NaN)
        and ``status`` when the event has no usable ACC solution.
    """
    acc = (estimate or {}).get("acc") or {}
    nan3 = [float("nan")] * 3
    if acc.get("d_af_um") is None or not acc.get("windows_used") or "ang_acc_filtered" not in filtered:
        return {"d_srf_um": nan3, "sigma_srf_um": nan3, "status": acc.get("status", "missing") or "missing"}
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    p_diag = np.asarray(with_defaults(cfg, "estimate")["weights_af"], float)
    sf = float(with_defaults(cfg, "estimate")["scale_factor_sigma"])
    t, lin, wd, det = _event_design(filtered, estimate)
    if det.size == 0 or t.size < 10:
        return {"d_srf_um": nan3, "sigma_srf_um": nan3, "status": acc.get("status", "failed")}
    K = np.asarray(calibration["K"], float)
    d_af = np.array([np.nan if v is None else v for v in acc["d_af_um"]], float) * 1e-6
    shift = np.zeros(3)
    shift[det] = calibrated_solution_change(lin, wd, p_diag, det, K)
    d_cal_af = d_af + shift
    JK = np.zeros((3, 9))
    JK[det] = calibration_jacobian(lin, wd, p_diag, det, K)
    Js = np.zeros((3, 3))
    Js[det] = linear_scale_jacobian(lin, wd, p_diag, det, K, np.nan_to_num(d_cal_af))
    C_noise = np.array([[np.nan if v is None else v for v in row] for row in acc["cov_srf_um2"]], float)
    C_K = R @ (JK @ np.asarray(calibration["cov_k"], float) @ JK.T) @ R.T * 1e12
    C_s = R @ (sf**2 * Js @ Js.T) @ R.T * 1e12
    C_C = np.zeros((3, 3))
    shift_c = np.zeros(3)
    if coupling is not None and DIPOLE_VARIABLE in filtered:
        sel = _used_samples(filtered, estimate)
        m_f = np.asarray(filtered[DIPOLE_VARIABLE].transpose("time", ...).values, float)[sel]
        JC = np.zeros((3, 9))
        JC[det] = coupling_solution_jacobian(wd, m_f, p_diag, det, K, R)
        shift_c = JC @ np.asarray(coupling["C"], float).ravel()
        cov_c = np.asarray(coupling["cov"], float)[-9:, -9:]
        C_C = R @ (JC @ cov_c @ JC.T) @ R.T * 1e12
        d_cal_af = d_cal_af + shift_c
    C = C_noise + C_K + C_s + C_C
    d_srf = R @ d_cal_af * 1e6
    d_srf[~np.isfinite(np.array([np.nan if v is None else v for v in acc["d_srf_um"]], float))] = np.nan
    return {"d_srf_um": d_srf.tolist(), "sigma_srf_um": np.sqrt(np.diag(C)).tolist(),
            "sigma_calibration_srf_um": np.sqrt(np.diag(C_K)).tolist(),
            "sigma_coupling_srf_um": np.sqrt(np.diag(C_C)).tolist(),
            "coupling_shift_srf_um": (R @ shift_c * 1e6).tolist(),
            "cov_srf_um2": C.tolist(), "shift_srf_um": (R @ shift * 1e6).tolist(),
            "n_windows": len(acc.get("windows_used", [])), "status": acc.get("status", "ok")}


def calibrate_mission(events: list[tuple], cfg: dict) -> dict:
    """K from every event's windows, then ``acc_cal`` per event.

    An event whose window pairs fail (ValueError, LinAlgError) is logged and left out of K.

    Parameters
    ----------
    events : list of tuple
        (filtered dataset, estimate dict) per event of one satellite.
    cfg : dict
        The configuration (``mission``, ``estimate``, ``filters``, ``windows``, ``af_to_srf``).

    Returns
    -------
    dict
        ``calibration`` (:func:`angular_calibration`), ``pairs`` (the window data,
        :func:`window_amplitude_pairs`), ``solutions`` (event_id -> :func:`calibrated_offset`),
        ``coupling`` (:func:`mission_coupling`, or None when ``mission.coupling`` is off).
    """
    mc = mission_config(cfg)
    pairs = []
    for filtered, est in events:
        try:
            pairs += window_amplitude_pairs(filtered, est, cfg)
        except (ValueError, np.linalg.LinAlgError) as exc:   # one bad event must not stop the mission
            log.warning("event %s: no calibration pairs (%s)", (est or {}).get("event_id"), exc)
    cal = angular_calibration(pairs, float(mc["min_sca_snr"]), float(mc["ang_scale_prior_sigma"]),
                              float(mc["ang_misalign_prior_rad"]), float(mc["determined_variance_ratio"]))
    coupling = mission_coupling(events, cal, cfg) if bool(mc["coupling"]) else None
    sols = {}
    for filtered, est in events:
        if est is None:
            continue
        sols[est.get("event_id")] = calibrated_offset(filtered, est, cal, cfg, coupling)
    log.info("angular calibration K from %d windows (%d below the SCA1B SNR): diag %s, chi2/dof %.2f",
             cal["n_windows"], cal["n_rejected"], np.round(np.diag(cal["K"]), 4), cal["chi2"] / max(cal["dof"], 1))
    return {"calibration": cal, "pairs": pairs, "solutions": sols, "coupling": coupling}


def mission_coupling(events: list[tuple], calibration: dict, cfg: dict) -> dict | None:
    """The torquer-locked coupling C of one satellite, jointly with its events' offsets.

    :func:`coupling_adjustment` (prior sd ``mission.coupling_prior_sigma``) over the events whose
    filtered.nc holds the filtered dipole (:func:`coupling_event_block`); within one event C m(t)
    has the shape of −ω̇ × d, so at least two such events are needed.

    Parameters
    ----------
    events : list of tuple
        (filtered dataset, estimate dict) per event of one satellite.
    calibration : dict
        :func:`angular_calibration` (``K``).
    cfg : dict
        The configuration (``mission``, ``estimate``, ``af_to_srf``).

    Returns
    -------
    dict or None
        :func:`coupling_adjustment`'s result plus ``event_ids``; None (and a log line saying why)
        with fewer than two events holding the dipole.

    Raises
    ------
    ValueError
        When the events' filtered.nc were prepared at different sampling rates.
    """
    mc = mission_config(cfg)
    blocks = [b for b in (coupling_event_block(f, e, calibration["K"]) for f, e in events if e is not None)
              if b is not None]
    if len(blocks) < 2:
        log.info("coupling: %d event(s) with the filtered dipole (%s) in filtered.nc: not estimated",
                 len(blocks), DIPOLE_VARIABLE)
        return None
    est = with_defaults(cfg, "estimate")
    rates = {b["fs_hz"] for b in blocks}
    if len(rates) != 1:
        raise ValueError(f"coupling: the events were prepared at different rates {sorted(rates)} Hz "
                         "(one joint adjustment needs one rate)")
    res = coupling_adjustment(blocks, est["weights_af"], srf_from_af_matrix(cfg.get("af_to_srf")),
                              prior_sigma=float(mc["coupling_prior_sigma"]),
                              determined_ratio=float(mc["determined_variance_ratio"]),
                              hac_lag_s=float(est["hac_lag_s"]), fs_hz=rates.pop(), taper=str(est["hac_taper"]))
    res["event_ids"] = [b["event_id"] for b in blocks]
    log.info("coupling C (SRF, m/s² per A m²) from %d events: %s; determined %s; Schur eigenvalues / prior %s",
             len(blocks), np.array2string(res["C"], precision=2), res["determined"].ravel().astype(int),
             np.array2string(res["schur_eigenvalues_rel_prior"], precision=2))
    return res


def calibration_table(cal: dict):
    """The nine entries of K with σ and whether the data determine them (calibration.csv).

    Parameters
    ----------
    cal : dict
        :func:`angular_calibration`: ``K``, ``sigma_K``, ``determined``.

    Returns
    -------
    pandas.DataFrame
        One row per entry: ``row_af``, ``col_af``, ``K``, ``sigma``, ``determined``.
    """
    import pandas as pd

    rows = []
    for a in range(3):
        for b in range(3):
            rows.append({"row_af": "xyz"[a], "col_af": "xyz"[b], "K": float(cal["K"][a, b]),
                         "sigma": float(cal["sigma_K"][a, b]), "determined": bool(cal["determined"][a, b])})
    return pd.DataFrame(rows)


def with_mag1b_dipole(filtered, inputs_json, cfg: dict):
    """filtered.nc with the coupling's regressor from the event's MAG1B files.

    The MAG1B files are those listed in the event's inputs.json by the fetch step (their bytes
    verified, like the ACC1A the preparation read); :func:`filtered_dipole` over the span of
    filtered.nc. Unchanged, with a log line, where the event has no MAG1B (it is optional input).

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc.
    inputs_json : str or Path
        The event's inputs.json (a missing file counts as no MAG1B).
    cfg : dict
        The configuration (``windows``, ``filters``).

    Returns
    -------
    xarray.Dataset
        ``filtered`` with :data:`DIPOLE_VARIABLE`, or ``filtered`` itself.

    Raises
    ------
    cmoffset.errors.Level1ChangedError
        If a recorded MAG1B file is missing or its bytes differ from those recorded at fetch
        (:func:`cmoffset.workflow.provenance.verified_inputs`).
    """
    import json
    from pathlib import Path

    from cmoffset.io import read_mag1b_files
    from cmoffset.identity import verified_inputs

    doc = json.loads(Path(inputs_json).read_text()) if Path(inputs_json).is_file() else {}
    # the bytes the fetch step recorded, or an error naming the file (as for ACC1A and SCA1B)
    paths = verified_inputs(doc, "MAG1B") if (doc.get("files") or {}).get("MAG1B") else []
    if not paths:
        log.info("%s: no MAG1B: the coupling has no regressor for this event", inputs_json)
        return filtered
    t = filtered["time"].values
    mag = read_mag1b_files(paths, float(t[0]), float(t[-1]))
    return filtered_dipole(filtered, mag, cfg)


def acc_cal_rows(index, results_dir, cm, cfg: dict):
    """cm_offsets.csv rows of method ``acc_cal`` for every event of ``index``, per satellite.

    From each event's filtered.nc and estimate.json under ``results_dir``/events/<id>/ (events
    without them or without an ACC solution are skipped; the dipole is added from MAG1B where
    ``mission.coupling`` asks for it and filtered.nc lacks it), :func:`calibrate_mission` per
    satellite. Nothing is done when ``mission.calibrate`` is off.

    Parameters
    ----------
    index : pandas.DataFrame
        events.csv (``event_id``, ``satellite``).
    results_dir : str or Path
        Root of the run's results.
    cm : pandas.DataFrame
        cm_offsets.csv rows (the ``acc`` rows are the template of the ``acc_cal`` ones).
    cfg : dict
        The configuration.

    Returns
    -------
    cm : pandas.DataFrame
        ``cm`` with the ``acc_cal`` rows added, in event order and acc, acc_cal, sca1b, jpl
        within an event.
    info : dict
        {satellite: :func:`calibrate_mission` result without the per-window data}.
    """
    import json
    from pathlib import Path

    import pandas as pd
    import xarray as xr

    if not bool(mission_config(cfg)["calibrate"]):
        return cm, {}
    rows, info = [], {}
    for sat, sub in index.groupby(index["satellite"].astype(str)):
        events = []
        for eid in sub["event_id"]:
            d = Path(results_dir) / "events" / str(eid)
            est = json.loads((d / "estimate.json").read_text()) if (d / "estimate.json").is_file() else None
            if est is None or not (d / "filtered.nc").is_file() or (est.get("acc") or {}).get("d_af_um") is None:
                continue
            with xr.open_dataset(d / "filtered.nc", engine="h5netcdf") as ds:
                ds = ds.load()
            if bool(mission_config(cfg)["coupling"]) and DIPOLE_VARIABLE not in ds:
                ds = with_mag1b_dipole(ds, d / "inputs.json", cfg)
            events.append((ds, est))
        if not events:
            continue
        res = calibrate_mission(events, cfg)
        info[sat] = {"calibration": res["calibration"], "solutions": res["solutions"], "coupling": res["coupling"]}
        for _, r in cm[(cm["method"] == "acc") & (cm["satellite"].astype(str) == sat)].iterrows():
            s = res["solutions"].get(r["event_id"])
            if s is None:
                continue
            d, sg = s["d_srf_um"], s["sigma_srf_um"]
            rows.append({**r.to_dict(), "method": "acc_cal", "x_um": d[0], "y_um": d[1], "z_um": d[2],
                         "sigma_x_um": sg[0], "sigma_y_um": sg[1], "sigma_z_um": sg[2],
                         "n_windows": s.get("n_windows", r["n_windows"]), "status": s.get("status", "ok")})
    if not rows:
        return cm, info
    out = pd.concat([cm, pd.DataFrame(rows, columns=cm.columns)], ignore_index=True)
    order = {"acc": 0, "acc_cal": 1, "sca1b": 2, "jpl": 3}
    out["_k"] = out["method"].map(order).fillna(9)
    out["_e"] = out["event_id"].map({e: i for i, e in enumerate(cm["event_id"].drop_duplicates())})
    return out.sort_values(["_e", "_k"], kind="stable").drop(columns=["_k", "_e"]).reset_index(drop=True), info


def acc_cal_comparison(cm, cfg: dict, with_truth: bool = False):
    """comparison.csv rows of the calibrated solution, per satellite.

    The pairs acc_cal−sca1b, acc_cal−jpl (before ``paper.jpl_before`` and all) and, on simulated
    data, acc_cal−truth (:func:`cmoffset.mission.aggregate.rms_difference`); the paper's RMS beside them
    for GRACE-FO C only.

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets.csv rows, with the ``acc_cal`` ones.
    cfg : dict
        The configuration (``paper``).
    with_truth : bool, optional
        Also compare with the ``truth`` rows (simulated data).

    Returns
    -------
    pandas.DataFrame
        ``satellite``, ``pair``, ``subset``, ``axis``, ``rms_um``, ``mean_um``, ``n_events``,
        ``paper_rms_um``; empty when ``cm`` has no ``acc_cal`` rows.
    """
    import pandas as pd

    from cmoffset.mission.aggregate import rms_difference
    from cmoffset.timeutil import utc_to_gps

    paper = with_defaults(cfg, "paper")
    before = utc_to_gps(str(paper["jpl_before"]))
    pairs = [("acc_cal-sca1b", "sca1b", None, "all", paper.get("rms_acc_sca1b_um")),
             ("acc_cal-jpl", "jpl", before, f"before {paper['jpl_before']}", paper.get("rms_acc_jpl_um")),
             ("acc_cal-jpl", "jpl", None, "all", None)]
    if with_truth:
        pairs.append(("acc_cal-truth", "truth", None, "all", None))
    rows = []
    if not (cm["method"] == "acc_cal").any():
        return pd.DataFrame(rows)
    for sat in sorted(cm["satellite"].astype(str).unique()):     # never C and D in one RMS
        one = cm[cm["satellite"].astype(str) == sat]
        for name, b, cut, subset, ref in pairs:
            ref = ref if sat == "C" else None                     # the paper's RMS are C's
            for i, r in enumerate(rms_difference(one, "acc_cal", b, cut)):
                rows.append({"satellite": sat, "pair": name, "subset": subset, **r,
                             "paper_rms_um": (ref[i] if ref else np.nan)})
    return pd.DataFrame(rows)


def calibration_summary_lines(info: dict, trims_check: dict | None = None) -> list[str]:
    """Report lines on the mission calibration.

    K per satellite with σ, which entries the data determine, σ0², the torquer coupling's
    identifiability, and the trims' estimated/commanded ratios (1 + s_lin − s_ang).

    Parameters
    ----------
    info : dict
        {satellite: {``calibration``, ``coupling``, ...}} (:func:`acc_cal_rows`).
    trims_check : dict, optional
        {satellite: per-axis summary of :func:`trim_scale_check`}.

    Returns
    -------
    list of str
        One sentence per line.
    """
    lines = []
    for sat, i in info.items():
        c = i["calibration"]
        dg = np.diag(c["K"])
        sd = np.diag(c["sigma_K"])
        det = np.diag(c["determined"])
        parts = [f"{a} {v:.4f} ± {s:.4f}{'' if d else ' (prior)'}" for a, v, s, d in zip("xyz", dg, sd, det)]
        lines.append(f"GRACE-FO {sat}: angular calibration K (AF, diagonal) from {c['n_windows']} windows "
                     f"({c['n_rejected']} below SCA1B SNR {c['min_sca_snr']:g}): " + ", ".join(parts)
                     + f"; σ0² = {c['sigma0_sq']:.2f} ({c['dof']} dof).")
        cp = i.get("coupling")
        if cp is not None:
            det_n = int(np.sum(cp["determined"]))
            lam = np.clip(np.asarray(cp["schur_eigenvalues_rel_prior"], float), 0.0, None)   # rounding: >= 0
            lines.append(f"GRACE-FO {sat}: torquer coupling C (SRF) from {len(cp['event_ids'])} events: {det_n} of 9 "
                         f"entries identifiable (information after the offsets / prior: {lam.min():.2g}–{lam.max():.2g}; "
                         f"max |correlation| with an offset {np.max(cp['max_abs_correlation_with_offsets']):.2f}); "
                         "the others held at 0 with the prior's σ, which acc_cal's σ includes.")
    for sat, per_axis in (trims_check or {}).items():
        for ax, r in per_axis.items():
            lines.append(f"GRACE-FO {sat}: trims on SRF {ax}: estimated/commanded jump {r['ratio']:.3f} ± "
                         f"{r['sigma']:.3f} ({r['n_trims']} trims; 1 + s_lin − s_ang to first order).")
    return lines


# ---------------------------------------------------------------------------------------
# torquer-locked coupling into the linear channels, jointly with the per-event offsets
# ---------------------------------------------------------------------------------------
#: MAG1B torquer coils -> the SRF axis of their dipole (torquer 1 X, 2 Y, 3 Z; A and B coils
#: of one torquer along the same axis). Assumed: not confirmed against flight documentation.
TORQUER_AXIS_SRF = {"1A": 0, "1B": 0, "2A": 1, "2B": 1, "3A": 2, "3B": 2}
#: A m² of dipole per mA of torquer current (assumed, as the simulator's MAG1B writer)
MTQ_GAIN_AM2_PER_MA = 0.25


def square_wave(t, start: float, stop: float, period_s: float) -> np.ndarray:
    """The unit square wave of a sub-manoeuvre at times ``t``.

    +1 in the first half period after ``start``, alternating every T/2, 0 outside [start, stop).

    Parameters
    ----------
    t : array_like, shape (n,)
        Epochs (GPS s).
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period T (s).

    Returns
    -------
    ndarray, shape (n,)
        s(t) in {−1, 0, +1}.
    """
    t = np.asarray(t, float)
    k = np.floor((t - start) / (0.5 * period_s))
    return np.where((t >= start) & (t < stop), np.where(k % 2 == 0, 1.0, -1.0), 0.0)


def window_dipoles_srf(mag_ds, windows, period_s: float, gain_Am2_per_mA: float = MTQ_GAIN_AM2_PER_MA) -> np.ndarray:
    """The dipole amplitude vector of each sub-manoeuvre from the MAG1B torquer currents.

    The currents (1 Hz) locked in against the window's square wave, whose edges come from the ACC
    (windows.csv, ±0.1 s):

        m_w = gain Σ_k I(t_k) s_w(t_k) / Σ_k s_w(t_k)²,   per SRF axis (coils summed)    (cal-4)

    A MAG1B sample within δ of a switch has the other sign when the ACC edge is off by δ: the
    amplitude is then low by 2δ/(T/2), 3 % at δ = 0.1 s. The coils map to SRF axes by
    :data:`TORQUER_AXIS_SRF` (assumed); a window without MAG1B samples gets zero.

    Parameters
    ----------
    mag_ds : xarray.Dataset
        MAG1B (:func:`cmoffset.io.read_mag1b`): ``time``, ``mtq_current`` (time, torquer; mA),
        ``torquer`` names 1A .. 3B.
    windows : sequence of (float, float)
        (start, stop) of each window (GPS s).
    period_s : float
        Square-wave period (s).
    gain_Am2_per_mA : float, optional
        Dipole per torquer current (A m² per mA; assumed).

    Returns
    -------
    ndarray, shape (n_windows, 3)
        m_w (A m², SRF).
    """
    t = np.asarray(mag_ds["time"].values, float)
    cur = np.asarray(mag_ds["mtq_current"].values, float)
    names = [str(n) for n in mag_ds["torquer"].values]
    cur_srf = np.zeros((t.size, 3))
    for j, n in enumerate(names):
        cur_srf[:, TORQUER_AXIS_SRF[n]] += cur[:, j]
    out = np.zeros((len(windows), 3))
    for i, (start, stop) in enumerate(windows):
        s = square_wave(t, start, stop, period_s)
        if np.sum(s * s) > 0:
            out[i] = gain_Am2_per_mA * (s @ cur_srf) / np.sum(s * s)
    return out


def filtered_dipole(filtered, mag_ds, cfg: dict, gain_Am2_per_mA: float = MTQ_GAIN_AM2_PER_MA):
    """The coupling's regressor for filtered.nc (:data:`DIPOLE_VARIABLE`).

    m(t) = Σ_w m_w s_w(t) (cal-4; edges from the ACC windows, axis, sign and amplitude from the
    MAG1B torquer currents, :func:`window_dipoles_srf`), detrended and band-passed segment by
    segment by the event's own cascade (attrs ``sos``, ``zero_phase``), exactly as the
    accelerations were.

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc (``time``, ``segment``, attrs ``windows_start``, ``windows_stop``,
        ``sos``, ``zero_phase``).
    mag_ds : xarray.Dataset
        MAG1B over the event (:func:`cmoffset.io.read_mag1b_files`).
    cfg : dict
        The configuration (``windows.period_s``, ``filters.detrend``).
    gain_Am2_per_mA : float, optional
        Dipole per torquer current (A m² per mA; assumed).

    Returns
    -------
    xarray.Dataset
        ``filtered`` with :data:`DIPOLE_VARIABLE` (time, axis_srf; A m², SRF) added.
    """
    t = np.asarray(filtered["time"].values, float)
    starts = np.atleast_1d(np.asarray(filtered.attrs["windows_start"], float))
    stops = np.atleast_1d(np.asarray(filtered.attrs["windows_stop"], float))
    period = float(with_defaults(cfg, "windows")["period_s"])
    amps = window_dipoles_srf(mag_ds, list(zip(starts, stops)), period, gain_Am2_per_mA)
    m = np.zeros((t.size, 3))
    for (a, b), mw in zip(zip(starts, stops), amps):
        m += square_wave(t, a, b, period)[:, None] * mw[None, :]
    seg = np.asarray(filtered["segment"].values, int)
    segments = [slice(int(np.flatnonzero(seg == k)[0]), int(np.flatnonzero(seg == k)[-1]) + 1)
                for k in np.unique(seg[seg >= 0])]
    sos = np.asarray(filtered.attrs["sos"], float).reshape(-1, 6)
    detrend = str(with_defaults(cfg, "filters")["detrend"])
    m_f = flt.filter_segments(m, segments, sos, detrend, bool(int(filtered.attrs.get("zero_phase", 1))))
    return filtered.assign({DIPOLE_VARIABLE: (("time", "axis_srf"), m_f,
                                              {"units": "A m2", "long_name": "band-passed torquer dipole (SRF), "
                                               "MAG1B currents on the ACC square wave", "frame": "SRF"})})


def coupling_design_rows(m_f_srf, R) -> np.ndarray:
    """Columns of the coupling term in the AF linear channels (eq. cal-2).

        l_AF = Rᵀ C m(t)   ⇒   ∂l_a/∂C_ij = R_ia m_j(t)                          (cal-2)

    Parameters
    ----------
    m_f_srf : array_like, shape (n, 3)
        The torquer dipole (A m², SRF; MAG1B currents × torquer gain) passed through the same
        cascade as the accelerations.
    R : array_like, shape (3, 3)
        v_SRF = R v_AF.

    Returns
    -------
    ndarray, shape (n, 3, 9)
        ∂l_a/∂vec(C) (A m²), C (m/s² per A m², SRF) row-major.
    """
    m = np.asarray(m_f_srf, float)
    R = np.asarray(R, float)
    return np.einsum("ia,kj->kaij", R, m).reshape(m.shape[0], 3, 9)


def coupling_adjustment(events: list[dict], p_diag, R, prior_sigma: float = 1e-11,
                        determined_ratio: float = 0.25, hac_lag_s: float = 60.0, fs_hz: float = 10.0,
                        taper: str = "parzen") -> dict:
    """Per-event offsets d_e and one coupling matrix C, jointly (eq. 5 + cal-2).

        l_e(t) = A_e(t) d_e + Rᵀ C m_e(t)

    Within one window C m has the shape of −ω̇ × d; C is separable only because ω̇ = I⁻¹ (m × B)
    turns with B from window to window while the coupling follows m. N and b carry the relative
    weights P only; a first solve with C held at 0 by a stiff ridge gives the offsets' sandwich
    covariance, whose ratio κ to the weights' inverse (the noise variance per unit weight,
    band-pass correlation included) puts N, b in information units in which the prior is added.
    Identifiability: the Schur complement S = N_CC − Σ_e N_Ce N_ee⁻¹ N_eC (the information on C
    left after the offsets), its eigenvalues in units of the prior information 1/``prior_sigma``²,
    and the correlations of C with the offsets. Every entry carries the prior C ~ N(0,
    prior_sigma²); an entry counts as estimated where its posterior variance is below
    ``determined_ratio`` times the prior's, else it is flagged (and stays near 0 with about the
    prior's σ). Covariance: sandwich (N + P0)⁻¹ (M + P0) (N + P0)⁻¹ with M from each window's
    residual autocovariance up to ``hac_lag_s`` (:func:`cmoffset.estimator.noise.sandwich_meat`).

    Parameters
    ----------
    events : list of dict
        Per event (:func:`coupling_event_block`): ``A`` (n, 3, 3; 1/s², AF, calibrated ω̇), ``l``
        (n, 3; m/s², AF), ``m_f`` (n, 3; A m², SRF, :func:`coupling_design_rows`), ``window`` (n,)
        int (samples of one window share the residual autocovariance).
    p_diag : array_like, shape (3,)
        Axis weights P (``estimate.weights_af``, eq. 8).
    R : array_like, shape (3, 3)
        v_SRF = R v_AF.
    prior_sigma : float, optional
        Prior sd of each entry of C (m/s² per A m²).
    determined_ratio : float, optional
        Posterior / prior variance below which an entry counts as estimated.
    hac_lag_s : float, optional
        Largest lag of the residual autocovariance (s).
    fs_hz : float, optional
        Sampling rate (Hz).
    taper : str, optional
        Lag window of the sandwich (:data:`cmoffset.estimator.noise.TAPERS`).

    Returns
    -------
    dict
        ``C`` (3, 3; m/s² per A m², SRF), ``sigma_C`` (3, 3), ``determined`` (3, 3 bool),
        ``d_af_m`` (E, 3) and ``sigma_d_af_m`` (E, 3) (m, AF), ``cov`` (p, p; p = 3 E + 9, the
        offsets first), ``kappa_m2_s4`` (κ), ``schur_eigenvalues_rel_prior`` (9,),
        ``max_abs_correlation_with_offsets`` (3, 3).
    """
    E = len(events)
    p = 3 * E + 9
    Pk = np.asarray(p_diag, float)
    N = np.zeros((p, p))
    b = np.zeros(p)
    cols = []
    # each event's rows touch only its own three offsets and the nine coupling entries: the
    # design is kept as those 12 columns (idx) and scattered into N, b and the meat; the other
    # columns are exact zeros and contribute nothing (the result is unchanged, the cost of the
    # sandwich falls by (p / 12)^2)
    for e, ev in enumerate(events):
        idx = np.r_[3 * e:3 * e + 3, 3 * E:p]
        X = np.concatenate([np.asarray(ev["A"], float), coupling_design_rows(ev["m_f"], R)], axis=2)
        N[np.ix_(idx, idx)] += np.einsum("kai,a,kaj->ij", X, Pk, X)
        b[idx] += np.einsum("kai,a,ka->i", X, Pk, ev["l"])
        cols.append((idx, X))
    P0 = np.zeros((p, p))
    P0[3 * E:, 3 * E:] = np.eye(9) / prior_sigma**2
    lag = int(round(hac_lag_s * fs_hz))

    def meat(x):
        M = np.zeros((p, p))
        for ev, (idx, X) in zip(events, cols):
            e_res = ev["l"] - np.einsum("kaj,j->ka", X, x[idx])
            B = X * Pk[None, :, None]
            for w in np.unique(ev["window"]):
                sel = ev["window"] == w
                M[np.ix_(idx, idx)] += noise.sandwich_meat(B[sel], e_res[sel], np.ones(int(sel.sum()), bool), lag,
                                                           taper)
        return M

    # N and b carry the relative weights P only: put them in physical units. A first solve
    # with C held at 0 by a stiff ridge gives the offsets' sandwich covariance; the factor κ
    # relating it to the weights' inverse, (N/κ)⁻¹ ≈ N⁻¹ M N⁻¹ (κ: the noise variance per
    # unit weight, band-pass correlation included), turns N, b into information units in
    # which the prior P0 can be added (eq. 9 with σ0² replaced by the sandwich's κ).
    ridge = np.zeros((p, p))
    ridge[3 * E:, 3 * E:] = np.eye(9) * 1e6 * np.max(np.abs(np.diag(N)))
    N0inv = np.linalg.inv(N + ridge)
    x0 = N0inv @ b
    C0 = N0inv @ meat(x0) @ N0inv
    dd = np.arange(3 * E)
    kappa = float(np.mean(np.diag(C0)[dd] / np.diag(N0inv)[dd]))
    Nf, bf = N / kappa, b / kappa
    Ninv = np.linalg.inv(Nf + P0)
    x = Ninv @ bf
    cov = Ninv @ (meat(x) / kappa**2 + P0) @ Ninv
    N = Nf
    # identifiability of C after the offsets: the Schur complement of the data information
    Ndd, NdC, NCC = N[:3 * E, :3 * E], N[:3 * E, 3 * E:], N[3 * E:, 3 * E:]
    S = NCC - NdC.T @ np.linalg.solve(Ndd, NdC)
    lam = np.linalg.eigvalsh(0.5 * (S + S.T) * prior_sigma**2)
    sig = np.sqrt(np.diag(cov))
    corr = cov / np.outer(sig, sig)
    cd = np.abs(corr[3 * E:, :3 * E]).max(axis=1)
    return {"C": x[3 * E:].reshape(3, 3), "sigma_C": sig[3 * E:].reshape(3, 3),
            "determined": (np.diag(cov)[3 * E:] < determined_ratio * prior_sigma**2).reshape(3, 3),
            "d_af_m": x[:3 * E].reshape(E, 3), "sigma_d_af_m": sig[:3 * E].reshape(E, 3), "cov": cov,
            "kappa_m2_s4": kappa,
            "schur_eigenvalues_rel_prior": lam, "max_abs_correlation_with_offsets": cd.reshape(3, 3)}


# ---------------------------------------------------------------------------------------
# trims as an external check of s_lin / s_ang
# ---------------------------------------------------------------------------------------
def trim_scale_ratio(estimated_um, sigma_um, commanded_um) -> tuple[float, float]:
    """Ratio of an estimated jump to the commanded trim, and its σ.

    1 + s_lin − s_ang to first order (d ∝ (1 + s_lin)/(1 + s_ang)), if the trim moved the CoM by
    exactly the commanded amount. σ = σ_jump / |commanded| (the commanded amount taken as exact).

    Parameters
    ----------
    estimated_um : float
        Estimated jump across the trim (µm).
    sigma_um : float
        Its σ (µm).
    commanded_um : float
        Commanded trim (µm).

    Returns
    -------
    ratio : float
        estimated / commanded; NaN when the commanded amount is zero or not finite.
    sigma : float
        Its σ; NaN likewise.
    """
    c = float(commanded_um)
    if not math.isfinite(c) or c == 0.0:
        return float("nan"), float("nan")
    return float(estimated_um) / c, float(sigma_um) / abs(c)


def trim_scale_check(trims_tab) -> tuple:
    """The trims as an external scale check of the calibrated solution.

    Per trim (trims.csv rows of :func:`cmoffset.mission.aggregate.trims_table`): the ratio
    estimated/commanded and its σ (:func:`trim_scale_ratio`), and their inverse-variance weighted
    mean per axis (a scale check that owes nothing to SCA1B).

    Parameters
    ----------
    trims_tab : pandas.DataFrame or None
        trims.csv rows: ``axis``, ``estimated_um``, ``sigma_um``, ``commanded_interval_um``.

    Returns
    -------
    table : pandas.DataFrame
        ``trims_tab`` with ``ratio`` and ``ratio_sigma`` (empty when there are no trims).
    summary : dict
        {axis: {``ratio``, ``sigma``, ``n_trims``}} over the trims with a finite, positive σ.
    """
    import pandas as pd

    df = trims_tab.copy() if trims_tab is not None and len(trims_tab) else pd.DataFrame()
    if df.empty:
        return df, {}
    rs = [trim_scale_ratio(e, s, c) for e, s, c in zip(df["estimated_um"], df["sigma_um"], df["commanded_interval_um"])]
    df["ratio"] = [r for r, _ in rs]
    df["ratio_sigma"] = [s for _, s in rs]
    summary = {}
    for ax, g in df.groupby("axis"):
        ok = np.isfinite(g["ratio"]) & np.isfinite(g["ratio_sigma"]) & (g["ratio_sigma"] > 0)
        if ok.any():
            w = 1.0 / g.loc[ok, "ratio_sigma"] ** 2
            summary[ax] = {"ratio": float(np.sum(w * g.loc[ok, "ratio"]) / np.sum(w)),
                           "sigma": float(1.0 / np.sqrt(np.sum(w))), "n_trims": int(ok.sum())}
    return df, summary
