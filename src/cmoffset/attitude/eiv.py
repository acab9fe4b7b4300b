"""The parametric SCA1B offset from the windows' square-wave amplitudes: errors in variables.

Per window, the linear accelerations' square-wave amplitudes c_j = d × a_j + ε
(:func:`linear_amplitudes`) and the attitude model's amplitudes a_j (:func:`attitude_amplitudes_af`,
noisy: the errors-in-variables side); d by generalised least squares with the attitude noise's
share taken out of the normal matrix (:func:`amplitude_gls`, applied to an event by
:func:`eiv_correction`); the joint ACC-linear + SCA1B Cramér–Rao bound (:func:`joint_crb`) and
σ raised to it where below (:func:`sigma_raised_to_joint_crb`).
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.estimator import filters as flt
from cmoffset.estimator import noise
from cmoffset.jsonable import finite as _f
from cmoffset.jsonable import finite_list as _fl
from cmoffset.estimator.kinematics import design_matrix
from cmoffset.estimator.prepare import (
    PreparedEvent,
    estimate_config,
    noise_runs,
)
from cmoffset.estimator.solution import raise_to_bound

log = logging.getLogger(__name__)


def sigma_raised_to_joint_crb(sol: dict) -> dict:
    """The SCA1B σ raised to its joint Cramér–Rao bound where below it (:func:`raise_to_bound`).

    No unbiased estimator scatters less than the bound. In a pooled noise Monte Carlo of the harsh
    simulated mission (24 events × 4 draws) the errors-in-variables σ sat above it in 95 draws
    (median 1.05 ×); the one below (0.3-0.6 ×) was the time-domain least squares then kept when
    the errors-in-variables normal matrix was not positive definite, which now gives no solution
    (:func:`eiv_correction`). The raise guards σ against what remains.

    Parameters
    ----------
    sol : dict
        The SCA1B solution with ``sigma_srf_um``, ``cov_srf_um2``, ``sigma_scale_srf_um`` and the
        joint bound ``crb_srf_um`` (µm, SRF); updated in place.

    Returns
    -------
    dict
        ``sol``, with σ, its covariance and ``sigma_total_srf_um`` (σ and the scale-factor σ in
        quadrature) raised where σ was below the bound, and ``sigma_raised_to_crb`` (per SRF axis,
        bool) saying where.
    """
    arr = lambda v: np.array([np.nan if x is None else x for x in v], float)  # noqa: E731
    sig = arr(sol["sigma_srf_um"])
    cov = np.array([arr(row) for row in sol["cov_srf_um2"]], float)
    cov_r, sig_r = raise_to_bound(cov, sig, arr(sol["crb_srf_um"]))
    raised = np.isfinite(sig) & (sig_r > sig)
    sig_sf = arr(sol["sigma_scale_srf_um"])
    sol["sigma_srf_um"] = _fl(sig_r)
    sol["cov_srf_um2"] = [[None if not np.isfinite(v) else float(v) for v in row] for row in cov_r]
    sol["sigma_total_srf_um"] = _fl(np.sqrt(sig_r**2 + sig_sf**2))
    sol["sigma_raised_to_crb"] = [bool(v) for v in raised]
    return sol


def amplitude_covariance(fits) -> np.ndarray:
    """Block-diagonal covariance C_α of every window's fitted square-wave amplitudes.

    Parameters
    ----------
    fits : list of dict
        Per window, :func:`cmoffset.attitude.parametric.fit_window_attitude` (``cov`` (3, 2, 2), SRF).

    Returns
    -------
    ndarray, shape (K, K)
        C_α ((rad/s²)²), K = 6 per window, in the order (window, SRF axis i, shape j).
    """
    K = 6 * len(fits)
    C = np.zeros((K, K))
    for wi, f in enumerate(fits):
        for i in range(3):
            k = 6 * wi + 2 * i
            C[k: k + 2, k: k + 2] = f["cov"][i]
    return C


def _cross_matrix(v) -> np.ndarray:
    """[v×] with [v×] d = v × d."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


# Levi-Civita symbol: (v × u)_a = ε_acb v_c u_b, i.e. [v×]_ab = ε_acb v_c
_LEVI_CIVITA = np.zeros((3, 3, 3))


for _a, _c, _b in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _LEVI_CIVITA[_a, _c, _b] = 1.0
    _LEVI_CIVITA[_a, _b, _c] = -1.0


def linear_amplitudes(lin_f, basis_f, sl, valid, psd, fs_hz: float, q_lin=None):
    """Square-wave amplitudes of the band-passed linear accelerations in one window, per AF axis.

    Least squares of ``lin_f`` (minus ``q_lin``, the ω×(ω×d) part, if given) over the window's
    usable samples on its two band-passed unit shapes ``basis_f``
    (:func:`cmoffset.attitude.parametric.parametric_model`). The
    covariance E of that least squares under the noise PSD outside the windows is
    G⁻¹ (Σ_k Re(B̂_kᴴ B̂_k) S_a(f_k) fs / n) G⁻¹ with G = BᵀB, the DFT form of Bᵀ Σ_a B for
    stationary noise of one-sided PSD S_a (axes independent; the k = 0 term left out).

    Parameters
    ----------
    lin_f : ndarray, shape (time, 3)
        Band-passed linear accelerations (m/s², AF) of the event.
    basis_f : ndarray, shape (time, 2)
        The window's band-passed unit shapes (square wave, its linear drift; dimensionless).
    sl : slice
        The window's samples (:func:`cmoffset.estimator.prepare.select_windows`).
    valid : ndarray of bool, shape (sl.stop - sl.start,)
        Usable samples of the window; the others are set to zero.
    psd : tuple of ndarray
        (f (Hz), S (f, 3)): one-sided PSD ((m/s²)²/Hz) of the band-passed linear accelerations
        outside the windows, per AF axis.
    fs_hz : float
        Sampling rate (Hz).
    q_lin : ndarray, shape (time, 3), optional
        The ω×(ω×d) part of the linear accelerations (m/s², AF) to take out first.

    Returns
    -------
    c : ndarray, shape (3, 2)
        Amplitudes (m/s² per unit shape), (AF axis, shape).
    E : ndarray, shape (6, 6)
        Their covariance ((m/s²)²), order (axis, shape).
    """
    B = np.where(valid[:, None], np.nan_to_num(basis_f[sl]), 0.0)
    l = np.nan_to_num(lin_f[sl] if q_lin is None else lin_f[sl] - q_lin[sl])
    l = np.where(valid[:, None], l, 0.0)
    G = B.T @ B
    c = np.linalg.solve(G, B.T @ l).T  # (3 axes, 2 shapes)
    n = B.shape[0]
    Bh = np.fft.rfft(B, axis=0)
    fk = np.fft.rfftfreq(n, 1.0 / fs_hz)
    f_psd, S_psd = psd
    G_inv = np.linalg.inv(G)
    E = np.zeros((6, 6))
    for a in range(3):
        S = np.interp(fk[1:], f_psd, S_psd[:, a])
        meat = np.real(np.einsum("ki,kj,k->ij", np.conj(Bh[1:]), Bh[1:], S)) * fs_hz / n
        E[2 * a: 2 * a + 2, 2 * a: 2 * a + 2] = G_inv @ meat @ G_inv
    return c, E


def attitude_amplitudes_af(fit, R):
    """A window's SCA1B square-wave amplitudes as AF vectors, and their covariance.

    Parameters
    ----------
    fit : dict
        :func:`cmoffset.attitude.parametric.fit_window_attitude`: ``amp`` (3, 2) and ``cov`` (3, 2, 2), SRF.
    R : ndarray, shape (3, 3)
        v_SRF = R v_AF (:func:`cmoffset.frames.srf_from_af_matrix`).

    Returns
    -------
    y : ndarray, shape (3, 2)
        Amplitudes (rad/s²), (AF axis, shape): v_AF = Rᵀ v_SRF per shape.
    C : ndarray, shape (6, 6)
        Their covariance ((rad/s²)²), order (AF axis, shape).
    """
    C_srf = np.zeros((6, 6))
    for i in range(3):
        C_srf[2 * i: 2 * i + 2, 2 * i: 2 * i + 2] = fit["cov"][i]
    T = np.kron(R.T, np.eye(2))  # v_AF = Rᵀ v_SRF, per shape
    return R.T @ fit["amp"], T @ C_srf @ T.T


def amplitude_gls(obs, idx, d0, n_iter: int = 20):
    """d from the per-window square-wave amplitudes, each window weighted by its own noise.

    The ω̇ part of eq. 5 for ω̇ = Σ_j a_j b_j(t) (a_j the AF amplitude vector of shape j) is
    l = Σ_j (d × a_j) b_j(t): the linear channels measure c_j = d × a_j + ε_j (ε: the ACC linear
    noise, covariance E), the attitude y_j = a_j + δ_j (covariance C, from the SCA1B fit alone).
    The residual r = c + [y_j×] d = ε - d × δ has covariance V(d) = E + (D ⊗ I) C (D ⊗ I)ᵀ,
    D = [d×]: a window's weight V⁻¹ follows its own attitude and linear noise, so the yaw noise of
    a weak pitch window no longer counts as much as the strong roll amplitude of a roll window
    (least squares in time weighs every window by the linear noise alone). Generalised least
    squares, iterated on V(d), with the errors-in-variables correction of the normal matrix,
    E[Yᵀ V⁻¹ Y] = Ȳᵀ V⁻¹ Ȳ + M, M_bf = Σ ε_acb ε_edf V⁻¹_(aj)(eJ) C_(cj)(dJ) (δ independent of ε:
    E[Yᵀ V⁻¹ c] = Ȳᵀ V⁻¹ c̄): d = -(Σ Yᵀ V⁻¹ Y - M)⁻¹ Σ Yᵀ V⁻¹ c. Covariance
    (Σ Yᵀ V⁻¹ Y - M)⁻¹, the inverse Fisher information of d in this model to first order.
    The iteration stops when d changes by less than rtol 1e-7 / atol 1e-11 m.

    Parameters
    ----------
    obs : list of dict
        Per window: ``c`` (3, 2) linear amplitudes (m/s², :func:`linear_amplitudes`), ``E`` (6, 6)
        their covariance, ``y`` (3, 2) attitude amplitudes (rad/s², :func:`attitude_amplitudes_af`),
        ``C`` (6, 6) theirs; AF, order (axis, shape).
    idx : array_like of int
        The determined AF components (the others held at zero).
    d0 : array_like, shape (3,)
        Start value of d (m, AF); NaN counts as zero.
    n_iter : int, optional
        Maximum number of GLS iterations.

    Returns
    -------
    d : ndarray, shape (3,)
        d (m, AF), zero outside ``idx``.
    cov : ndarray, shape (m, m)
        Its covariance (m²) over the components ``idx``.
    rel : float
        Size of the EIV correction: the largest |eigenvalue| of (Σ Yᵀ V⁻¹ Y)⁻¹ M.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the errors-in-variables corrected normal matrix is not positive definite (the attitude
        noise accounts for all the apparent information along a direction).
    """
    d = np.zeros(3)
    d[idx] = np.nan_to_num(np.asarray(d0, float))[idx]
    Hc = None
    for _ in range(n_iter):
        D = np.kron(_cross_matrix(d), np.eye(2))
        H = np.zeros((3, 3))
        b = np.zeros(3)
        M = np.zeros((3, 3))
        for o in obs:
            Wi = np.linalg.inv(o["E"] + D @ o["C"] @ D.T)
            Y = np.zeros((6, 3))
            for j in range(2):
                Y[j::2, :] = _cross_matrix(o["y"][:, j])
            H += Y.T @ Wi @ Y
            b += Y.T @ Wi @ o["c"].reshape(-1)
            M += np.einsum("acb,edf,ajeJ,cjdJ->bf", _LEVI_CIVITA, _LEVI_CIVITA,
                           Wi.reshape(3, 2, 3, 2), o["C"].reshape(3, 2, 3, 2))
        Hc = (H - M)[np.ix_(idx, idx)]
        if np.linalg.eigvalsh(0.5 * (Hc + Hc.T)).min() <= 0:
            # the attitude noise accounts for all the apparent information along a direction
            raise np.linalg.LinAlgError("errors-in-variables corrected normal matrix not positive definite")
        d_new = np.zeros(3)
        d_new[idx] = -np.linalg.solve(Hc, b[idx])
        done = np.allclose(d_new, d, rtol=1e-7, atol=1e-11)
        d = d_new
        if done:
            break
    rel = np.linalg.eigvalsh(np.linalg.solve(H[np.ix_(idx, idx)], M[np.ix_(idx, idx)]))
    return d, np.linalg.inv(Hc), float(np.max(np.abs(rel)))


def eiv_correction(sol: dict, prep: PreparedEvent, *, used, recs, model: dict, pr_f, det, R, cfg: dict):
    """The parametric SCA1B d and its σ: :func:`amplitude_gls` over the used windows.

    Per window (``used``, matched to ``recs`` / ``model`` by start time): the linear amplitudes
    (:func:`linear_amplitudes`, the ω×(ω×d) part of the model ω taken out at the least-squares d of
    ``sol``; ~1e-4 of the signal) and the attitude amplitudes (:func:`attitude_amplitudes_af`),
    under the noise PSD of the linear accelerations outside the windows (Welch,
    ``estimate.psd_nperseg``; ``prep.noise_psd_fallback`` when the data outside are too short).
    Everything after ``prep`` is keyword-only.

    Parameters
    ----------
    sol : dict
        The time-domain least-squares solution (:func:`cmoffset.estimator.solution.solve`); updated in place.
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
    used : list of tuple
        (record, slice, valid) of the windows in the solution (:func:`cmoffset.estimator.prepare.select_windows`).
    recs : list of dict
        The windows fitted by :func:`cmoffset.attitude.parametric.parametric_model`, in its order.
    model : dict
        :func:`cmoffset.attitude.parametric.parametric_model`: ``basis_f``, ``fits``.
    pr_f : ndarray, shape (time, 6)
        The band-passed ω products of the model (rad²/s²).
    det : ndarray of bool, shape (3,)
        The determined AF components.
    R : ndarray, shape (3, 3)
        v_SRF = R v_AF.
    cfg : dict
        The configuration (``estimate``).

    Returns
    -------
    d : ndarray, shape (3,) or None
        d (m, AF).
    cov : ndarray, shape (m, m) or None
        Its covariance (m², AF) over the determined components. Both None when there is no noise
        PSD (``sol`` is then untouched) or the corrected normal matrix is not positive definite
        (``sol`` then gets status ``underdetermined: x, y, z (SRF; errors in variables ...)``, d
        and σ None, the time-domain least squares kept as ``d_uncorrected_srf_um``). Otherwise
        ``sol`` gets d, σ and the covariance (µm, µm²) of the correction, the time-domain least
        squares kept as ``d_uncorrected_srf_um``, ``eiv_max_relative_correction`` and
        ``weighting``.
    """
    ec = estimate_config(cfg)
    fs = prep.fs
    idx = np.nonzero(det)[0]
    runs = noise_runs(prep, recs, float(ec["guard_s"]))
    f_psd, S_psd, _ = noise.psd_from_runs(prep.lin_f, runs, fs, int(ec["psd_nperseg"]))
    if S_psd is None and prep.noise_psd_fallback is not None:
        f_psd, S_psd = prep.noise_psd_fallback
    if S_psd is None:
        return None, None
    d_ls = np.nan_to_num(np.array([np.nan if v is None else v for v in sol["d_af_um"]], float) * 1e-6)
    q_lin = np.einsum("kaj,j->ka", design_matrix(None, np.zeros_like(pr_f[:, :3]), np.nan_to_num(pr_f)), d_ls)
    where = {w["start"]: k for k, w in enumerate(recs)}
    obs = []
    for w, sl, valid in used:
        k = where[w["start"]]
        c, E = linear_amplitudes(prep.lin_f, model["basis_f"][k], sl, valid, (f_psd, S_psd), fs, q_lin)
        y, C = attitude_amplitudes_af(model["fits"][k], R)
        obs.append({"c": c, "E": E, "y": y, "C": C})
    try:
        d, cov, rel = amplitude_gls(obs, idx, d_ls)
    except np.linalg.LinAlgError as exc:
        # H - M not positive definite: after the attitude noise's share is taken out no information
        # is left along a direction. The time-domain least squares would be shrunk toward zero
        # there, with a σ that holds the linear noise only (0.3-0.6 x the joint bound on the harsh
        # mission): no SCA1B solution from this event.
        log.warning("SCA1B amplitude least squares: %s; the SCA1B solution of this event is underdetermined "
                    "(its time-domain least squares kept as d_uncorrected_srf_um)", exc)
        none3 = [None, None, None]
        sol.update({"d_uncorrected_srf_um": sol["d_srf_um"], "d_srf_um": none3, "d_af_um": none3,
                    "sigma_srf_um": none3, "sigma_total_srf_um": none3, "sigma_af_um": none3,
                    "cov_srf_um2": [none3, none3, none3],
                    "status": "underdetermined: x, y, z (SRF; errors in variables: the star-camera noise "
                              "accounts for the apparent information)",
                    "weighting": "none: errors-in-variables normal matrix not positive definite"})
        return None, None

    full = np.zeros((3, 3))
    full[np.ix_(idx, idx)] = cov
    und = ~np.isfinite(np.array([np.nan if v is None else v for v in sol["d_srf_um"]], float))
    cov_srf = R @ full @ R.T
    cov_srf[und, :] = np.nan
    cov_srf[:, und] = np.nan
    sig = np.sqrt(np.diag(cov_srf)) * 1e6
    sig_sf = np.array([np.nan if v is None else v for v in sol["sigma_scale_srf_um"]], float)
    d_srf = R @ d
    d_srf[und] = np.nan
    d_af = d.copy()
    d_af[~det] = np.nan
    sol.update({
        "d_uncorrected_srf_um": sol["d_srf_um"], "d_srf_um": _fl(d_srf * 1e6), "d_af_um": _fl(d_af * 1e6),
        "sigma_srf_um": _fl(sig), "sigma_total_srf_um": _fl(np.sqrt(sig**2 + sig_sf**2)),
        "cov_srf_um2": [[None if not np.isfinite(v) else float(v) for v in row] for row in cov_srf * 1e12],
        "eiv_max_relative_correction": _f(rel), "weighting": "per-window amplitude noise (generalised least squares)",
    })
    return d, cov


def _joint_system(prep, used, recs, model, pr_f, d, alpha, R, idx, psd, band):
    """Whittle information F and score s of the band-passed linear accelerations in (d_idx, α)
    at (d, α): regressors [A(α), -(b_k r_i) × d], residuals l - A(α) d."""

    f_psd, S_psd = psd
    fs = prep.fs
    m = idx.size
    K = alpha.size
    F = np.zeros((m + K, m + K))
    sc = np.zeros(m + K)
    for w, sl, valid in used:
        n = sl.stop - sl.start
        shapes = [(wi, np.nan_to_num(model["basis_f"][wi][sl])) for wi in range(len(recs))]
        shapes = [(wi, B) for wi, B in shapes if np.any(B)]
        wd = np.zeros((n, 3))
        for wi, B in shapes:
            wd += (B @ alpha[6 * wi: 6 * wi + 6].reshape(3, 2).T) @ R
        A = design_matrix(None, wd, np.nan_to_num(pr_f[sl]))
        e = np.nan_to_num(prep.lin_f[sl]) - np.einsum("kaj,j->ka", A, d)
        X = np.zeros((n, 3, m + K))
        X[:, :, :m] = A[:, :, idx]
        for wi, B in shapes:
            for i in range(3):
                rxd = np.cross(R[i, :], d)
                for j in range(2):
                    X[:, :, m + 6 * wi + 2 * i + j] = -np.outer(B[:, j], rxd)
        F += noise.whittle_fisher(X, valid, f_psd, S_psd, fs, band)
        sc += noise.whittle_score(X, e, valid, f_psd, S_psd, fs, band)
    return F, sc


def joint_crb(prep, used, recs, model, pr_f, d_af, det, R, cfg):
    """Cramér–Rao bound of d from the ACC linear channels and the SCA1B attitude jointly.

    Under the square-wave attitude model, parameters (d, α): the Whittle information of the
    band-passed linear accelerations (noise PSD outside the windows; frequencies where the
    cascade's zero-phase gain ≥ ``estimate.crb_min_gain``) with regressors [A(α̂), -(b_k r_i) × d]
    at the solution, plus the attitude information C_α⁻¹ of the fits; the bound is the d block of
    the inverse. The linear channels know α × d far better than the attitude knows α, so the bound
    is well below the two-step σ; an estimator that reaches it must trust the square-wave shapes
    to the level of the linear-acceleration noise (~0.1 % of the signal), which a real
    sub-manoeuvre (turning field, gyroscopic terms: 0.2-2 % shape residuals on the simulated
    mission) does not honour, so the two-step EIV estimate is reported and this bound beside it.

    Parameters
    ----------
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
    used : list of tuple
        (record, slice, valid) of the windows in the solution (:func:`cmoffset.estimator.prepare.select_windows`).
    recs : list of dict
        The windows fitted by :func:`cmoffset.attitude.parametric.parametric_model`, in its order.
    model : dict
        :func:`cmoffset.attitude.parametric.parametric_model`: ``basis_f``, ``fits``.
    pr_f : ndarray, shape (time, 6)
        The band-passed ω products of the model (rad²/s²).
    d_af : array_like, shape (3,)
        d (m, AF) at which the information is evaluated; NaN counts as zero.
    det : ndarray of bool, shape (3,)
        The determined AF components.
    R : ndarray, shape (3, 3)
        v_SRF = R v_AF.
    cfg : dict
        The configuration (``estimate``).

    Returns
    -------
    ndarray, shape (m, m) or None
        The bound (m², AF covariance of the determined components), or None when there is no
        noise PSD or the information matrix is singular.
    """
    ec = estimate_config(cfg)
    fs = prep.fs
    idx = np.nonzero(det)[0]
    runs = noise_runs(prep, recs, float(ec["guard_s"]))
    f_psd, S_psd, _ = noise.psd_from_runs(prep.lin_f, runs, fs, int(ec["psd_nperseg"]))
    if S_psd is None and prep.noise_psd_fallback is not None:
        f_psd, S_psd = prep.noise_psd_fallback
    if S_psd is None:
        return None
    gain_min = float(ec["crb_min_gain"])

    def band(f):
        g = np.abs(flt.cascade_response(prep.sos, np.maximum(f, 1e-6), fs, zero_phase=True))
        return g >= gain_min

    alpha_hat = np.concatenate([f["amp"].ravel() for f in model["fits"]])
    d = np.nan_to_num(np.asarray(d_af, float))
    F, _ = _joint_system(prep, used, recs, model, pr_f, d, alpha_hat, R, idx, (f_psd, S_psd), band)
    m = idx.size
    F[m:, m:] += np.linalg.pinv(amplitude_covariance(model["fits"]))
    try:
        return np.linalg.inv(F)[:m, :m]
    except np.linalg.LinAlgError:
        return None
