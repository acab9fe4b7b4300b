"""The calibration matrix K of the ACC angular channels (AF) against SCA1B (eq. cal-1).

Errors-in-variables normal equations (:func:`angular_calibration_normal_equations`), the weak
prior K ~ I (:func:`angular_calibration_prior`), the entries the data do not determine held at
the prior (:func:`calibration_fixing_undetermined`), the window selection by the SCA1B SNR
expected from the ACC amplitude (:func:`sca_snr_expected`), the whole solution
(:func:`angular_calibration`) and K weighed against the ACC-only solution's scale budget
(:func:`budget_weighted_calibration`: eqs. cal-4, cal-5). See :mod:`cmoffset.mission.calibration` for the model.
"""

from __future__ import annotations

import logging

import numpy as np


log = logging.getLogger(__name__)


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
        :func:`cmoffset.mission.window_amplitudes.window_amplitude_pairs` of every event.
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


def budget_test(k_diag, var_diag, budget_sigma: float, false_alarm: float):
    """Is each measured angular scale consistent with the scale budget? (eq. cal-5)

    Under the budget the ACC-only solution assumes, K_aa − 1 ~ N(0, σ_b²); the measured K_aa
    adds its own error of variance C_aa, so

        z_a = (K_aa − 1) / √(C_aa + σ_b²)  ~  N(0, 1)                                (cal-5)

    and |z_a| > Φ⁻¹(1 − α/2) rejects the budget for axis a at the false-alarm rate α (the
    probability of rejecting it where it holds). A rejected axis keeps the measured K_aa: the
    instrument is outside the budget there and the data say so.

    Parameters
    ----------
    k_diag : array_like, shape (3,)
        The measured angular scales K_aa (dimensionless, AF).
    var_diag : array_like, shape (3,)
        Their variances C_aa.
    budget_sigma : float
        The scale budget σ_b (``estimate.scale_factor_sigma``, dimensionless).
    false_alarm : float
        α (``mission.budget_false_alarm``), per axis.

    Returns
    -------
    z : ndarray, shape (3,)
        The statistics z_a.
    p : ndarray, shape (3,)
        Their two-sided p-values 2 Φ(−|z_a|).
    within : ndarray of bool, shape (3,)
        True where the budget is not rejected.
    """
    from scipy.stats import norm

    z = (np.asarray(k_diag, float) - 1.0) / np.sqrt(np.asarray(var_diag, float) + float(budget_sigma) ** 2)
    p = 2.0 * norm.sf(np.abs(z))
    return z, p, np.abs(z) <= norm.isf(0.5 * float(false_alarm))


def budget_pseudo_variance(budget_sigma: float, prior_sigma: float) -> float:
    """The variance r of the pseudo-observation K_aa = 1 that turns the weak prior into the budget (eq. cal-4).

    K already holds the weak prior K_aa ~ N(1, σ_p²) (:func:`angular_calibration_prior`); an
    observation K_aa = 1 of variance r adds 1/r to the information, and 1/σ_p² + 1/r = 1/σ_b²
    makes the prior exactly the budget N(1, σ_b²):

        r = σ_b² σ_p² / (σ_p² − σ_b²)                                               (cal-4)

    Parameters
    ----------
    budget_sigma : float
        The scale budget σ_b (dimensionless).
    prior_sigma : float
        The weak prior's σ_p (``mission.ang_scale_prior_sigma``).

    Returns
    -------
    float
        r; ``inf`` where σ_b ≥ σ_p (the weak prior is already as tight: nothing to add).
    """
    sb2, sp2 = float(budget_sigma) ** 2, float(prior_sigma) ** 2
    return float("inf") if sb2 >= sp2 else sb2 * sp2 / (sp2 - sb2)


def condition_on_budget(k, cov, idx, r):
    """k and its covariance after the pseudo-observations k[idx] = 1 of variance r (eq. cal-4).

    The linear-Gaussian update in covariance form (the information form's k' = (C⁻¹ + Hᵀ R⁻¹ H)⁻¹
    (C⁻¹ k + Hᵀ R⁻¹ 1) without inverting C, which holds the near-prior entries the data do not
    inform): S = H C Hᵀ + R, G = C Hᵀ S⁻¹, k' = k + G (1 − H k), C' = C − G H C.

    Parameters
    ----------
    k : array_like, shape (9,)
        vec(K), row-major.
    cov : array_like, shape (9, 9)
        Its covariance.
    idx : array_like of int
        The entries observed (the diagonal entries 0, 4, 8 of the axes within the budget).
    r : float
        The pseudo-observation's variance (:func:`budget_pseudo_variance`).

    Returns
    -------
    k : ndarray, shape (9,)
        The conditioned vec(K).
    cov : ndarray, shape (9, 9)
        Its covariance (symmetrised).
    """
    k = np.asarray(k, float).copy()
    C = np.asarray(cov, float).copy()
    idx = np.asarray(idx, int)
    if idx.size == 0 or not np.isfinite(r):
        return k, C
    H = np.zeros((idx.size, k.size))
    H[np.arange(idx.size), idx] = 1.0
    S = H @ C @ H.T + float(r) * np.eye(idx.size)
    G = np.linalg.solve(S, H @ C).T
    k = k + G @ (1.0 - H @ k)
    C = C - G @ H @ C
    return k, 0.5 * (C + C.T)


def budget_weighted_calibration(cal: dict, budget_sigma: float, false_alarm: float = 0.01) -> dict:
    """K weighed against the scale budget by their information: what ``acc_cal`` uses.

    The ACC-only solution ``acc`` takes K = I and covers the angular scale errors by a budget
    σ_b = ``estimate.scale_factor_sigma`` per axis (its σ_scale). The measured K
    (:func:`angular_calibration`) is a second piece of information on the same scales. Both are
    combined as Gaussian information, the budget as the prior K_aa ~ N(1, σ_b²) in place of the
    calibration's weak prior (eq. cal-4, :func:`condition_on_budget`): the posterior mean and
    covariance (GLS; the Bayes estimator under the budget). Where K is measured with σ ≫ σ_b it
    tends to I with σ → σ_b (``acc_cal`` then is ``acc``, with the same scale σ); where σ ≪ σ_b
    to the measured K with its σ; in between it degrades smoothly, and its mean square error is
    below both of theirs where the budget holds. An axis whose measured scale contradicts the
    budget (eq. cal-5, :func:`budget_test`, at the false-alarm rate ``false_alarm``) keeps the
    measured K: the budget does not hold there, and the measured K is the instrument's. Entries
    off the diagonal (misalignments) are left as measured: the budget speaks of scales.

    Parameters
    ----------
    cal : dict
        :func:`angular_calibration` (``K``, ``cov_k``, ``prior_scale_sigma``).
    budget_sigma : float
        σ_b (``estimate.scale_factor_sigma``, dimensionless).
    false_alarm : float, optional
        α of eq. cal-5 per axis (``mission.budget_false_alarm``).

    Returns
    -------
    dict
        ``cal`` with ``K``, ``cov_k``, ``sigma_K`` and ``correlation`` those of the weighed K, the
        measured ones as ``K_measured``, ``cov_k_measured``, ``sigma_K_measured``, and
        ``weighting``: ``method`` ("scale_budget"), ``budget_sigma``, ``false_alarm``, ``z``,
        ``p`` (eq. cal-5 per AF axis), ``within_budget`` (bool per axis), ``measured_weight`` (per
        axis, C'_aa / C_aa: the weight of the measured scale in the weighed one, r / (C_aa + r),
        exact for one axis; near 0 where the budget decides, 1 where the measurement does).
    """
    K = np.asarray(cal["K"], float)
    C = np.asarray(cal["cov_k"], float)
    diag = np.array([0, 4, 8])
    z, p, within = budget_test(K.ravel()[diag], np.diag(C)[diag], budget_sigma, false_alarm)
    r = budget_pseudo_variance(budget_sigma, float(cal.get("prior_scale_sigma", np.inf)))
    k, cov = condition_on_budget(K.ravel(), C, diag[within], r)
    sig = np.sqrt(np.diag(cov))
    out = dict(cal)
    out.update({"K": k.reshape(3, 3), "cov_k": cov, "sigma_K": sig.reshape(3, 3),
                "correlation": cov / np.outer(sig, sig),
                "K_measured": K, "cov_k_measured": C, "sigma_K_measured": np.sqrt(np.diag(C)).reshape(3, 3),
                "weighting": {"method": "scale_budget", "budget_sigma": float(budget_sigma),
                              "false_alarm": float(false_alarm), "z": z, "p": p, "within_budget": within,
                              "measured_weight": np.diag(cov)[diag] / np.diag(C)[diag]}})
    return out
