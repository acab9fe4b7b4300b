"""Least squares of the CoM estimate (paper eq. 7-10) and the identifiability of its unknowns.

Layer 3 of the estimator: pure numpy on stacked per-sample blocks, A (time, 3, m), l (time, 3),
weights P (eq. 8). Nothing here knows about windows, filters or files.
"""

from __future__ import annotations

import numpy as np


def _weights(P, n: int) -> np.ndarray:
    P = np.asarray(P, float)
    if P.ndim == 1:
        P = np.diag(P)
    if P.ndim == 2:
        P = np.broadcast_to(P, (n, 3, 3))
    if P.shape != (n, 3, 3):
        raise ValueError(f"weights: shape {P.shape} (expected (3,), (3, 3) or ({n}, 3, 3))")
    return P


def normal_matrix(A, P) -> np.ndarray:
    """N = Aᵀ P A summed over the per-sample 3x3 blocks (eq. 7).

    Parameters
    ----------
    A : array_like, (time, 3, m)
        Design matrix blocks (eq. 5).
    P : array_like
        Weights: (3,) diagonal, (3, 3) or (time, 3, 3) (eq. 8).

    Returns
    -------
    numpy.ndarray, (m, m)

    Raises
    ------
    ValueError
        ``P`` of another shape.
    """
    A = np.asarray(A, float)
    return np.einsum("kai,kab,kbj->ij", A, _weights(P, A.shape[0]), A)


def weighted_least_squares(A, l, P):
    """d = (Aᵀ P A)⁻¹ Aᵀ P l (eq. 7) over stacked per-sample blocks.

    ``A`` (time, 3, m), ``l`` (time, 3), ``P`` diag weights (3,), a (3, 3) or per-sample
    (time, 3, 3) matrix (eq. 8). Returns (d (m,), N (m, m)).

    Parameters
    ----------
    A : array_like, (time, 3, m)
    l : array_like, (time, 3)
        Observations (m/s²).
    P : array_like
        Weights (eq. 8).

    Returns
    -------
    d : numpy.ndarray, (m,)
    N : numpy.ndarray, (m, m)
        The normal matrix.

    Raises
    ------
    ValueError
        ``P`` of another shape.
    numpy.linalg.LinAlgError
        A singular N (the data do not determine d: see :func:`identifiability`).
    """
    A = np.asarray(A, float)
    l = np.asarray(l, float)
    Pk = _weights(P, A.shape[0])
    N = np.einsum("kai,kab,kbj->ij", A, Pk, A)
    b = np.einsum("kai,kab,kb->i", A, Pk, l)
    return np.linalg.solve(N, b), N


def unit_weight_sigma(A, l, P, d) -> float:
    """σ0 = sqrt((l - A d)ᵀ P (l - A d) / (n - m)) (eq. 10), n observations, m unknowns.

    Parameters
    ----------
    A : array_like, (time, 3, m)
    l : array_like, (time, 3)
    P : array_like
    d : array_like, (m,)

    Returns
    -------
    float
        σ0 (the units of l).
    """
    A = np.asarray(A, float)
    e = np.asarray(l, float) - np.einsum("kaj,j->ka", A, d)
    Pk = _weights(P, A.shape[0])
    n = e.size
    m = A.shape[2]
    return float(np.sqrt(np.einsum("ka,kab,kb->", e, Pk, e) / max(n - m, 1)))


def covariance(N, sigma0: float) -> np.ndarray:
    """σ_d² = (Aᵀ P A)⁻¹ σ0² (eq. 9).

    Parameters
    ----------
    N : array_like, (m, m)
        Normal matrix.
    sigma0 : float
        Unit-weight σ (eq. 10).

    Returns
    -------
    numpy.ndarray, (m, m)
        The paper's covariance of d (treats every sample as independent).
    """
    return np.linalg.inv(N) * sigma0**2


def information_identifiability(F, max_sigma_m: float, F_noise=None):
    """Eigen-decomposition of the Fisher information F (1/m², Whittle, noise PSD outside the
    windows): (eigenvalues, eigenvectors, undetermined, noise_fraction).

    Along eigenvector v_k the data give σ_k = 1/sqrt(λ_k). ``F_noise``: the part of F that the
    regressors' own noise would produce (:func:`cmoffset.estimator.noise.regressor_noise_fisher`);
    r_k = v_kᵀ F_noise v_k / λ_k is the errors-in-variables attenuation of the estimate along
    v_k. A direction is undetermined when more than half of its information is regressor
    noise (r_k > 1/2: the estimate along it would be shrunk by more than half) or when the
    manoeuvre's own information leaves σ > ``max_sigma_m`` (``estimate.max_sigma_um``: the
    a priori knowledge of the CoM, which the trims keep within ~100 µm of the proof mass —
    data that know less add nothing); a component is undetermined when more than half of its
    unit vector lies in such directions. Information, not window kinds: a roll-only event
    leaves the roll axis undetermined because the data hold no manoeuvre information along
    it; a weak but real ω̇ about another axis determines it.

    Parameters
    ----------
    F : array_like, (m, m)
        Fisher information (1/m²).
    max_sigma_m : float
        σ above which a direction counts as undetermined (m).
    F_noise : array_like, (m, m), optional
        The regressors' own-noise share of F.

    Returns
    -------
    eigenvalues, eigenvectors, undetermined (bool per component), noise_fraction
    """
    F = 0.5 * (np.asarray(F, float) + np.asarray(F, float).T)
    lam, V = np.linalg.eigh(F)
    Fn = np.zeros_like(F) if F_noise is None else np.asarray(F_noise, float)
    noise_part = np.einsum("ik,ij,jk->k", V, Fn, V)
    r = noise_part / np.maximum(lam, 1e-300)
    signal = lam - noise_part
    null = (r > 0.5) | (signal < 1.0 / max_sigma_m**2)
    frac = (V[:, null] ** 2).sum(axis=1) if null.any() else np.zeros(F.shape[0])
    return lam, V, frac > 0.5, r


def identifiability(N, min_rel_eig: float = 1e-6):
    """Eigen-decomposition of the normal matrix: (eigenvalues, eigenvectors, undetermined).

    A direction is undetermined when its eigenvalue is below ``min_rel_eig`` times the
    largest; a component is undetermined when more than half of its unit vector lies in
    those directions. Never inverts N.

    Parameters
    ----------
    N : array_like, (m, m)
    min_rel_eig : float

    Returns
    -------
    eigenvalues, eigenvectors, undetermined (bool per component)
    """
    N = 0.5 * (np.asarray(N, float) + np.asarray(N, float).T)
    lam, V = np.linalg.eigh(N)
    lmax = lam.max() if lam.size and lam.max() > 0 else 1.0
    null = lam < min_rel_eig * lmax
    frac = (V[:, null] ** 2).sum(axis=1) if null.any() else np.zeros(N.shape[0])
    return lam, V, frac > 0.5


def huber_weights(e, scale, k):
    """Huber weights min(1, k / |e / scale|) of residuals ``e`` with robust ``scale``.

    Parameters
    ----------
    e : array_like
        Residuals.
    scale : array_like
        Robust scale, broadcast against ``e``.
    k : float
        Huber threshold in units of ``scale``.

    Returns
    -------
    numpy.ndarray
        Weights in (0, 1].
    """
    r = np.abs(e) / np.where(scale > 0, scale, np.inf)
    return np.where(r <= k, 1.0, k / np.maximum(r, 1e-300))
