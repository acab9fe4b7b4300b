"""The torquer-locked coupling a += Rᵀ C m(t) into the linear channels, jointly with the
per-event offsets (eq. cal-2).

One event's data (:func:`coupling_event_block`), the coupling's design rows
(:func:`coupling_design_rows`) and the joint adjustment over a satellite's events
(:func:`coupling_adjustment`).
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.estimator import noise
from cmoffset.mission.dipole import DIPOLE_VARIABLE
from cmoffset.mission.event_design import angular_design_matrix, used_samples

log = logging.getLogger(__name__)


def coupling_event_block(filtered, estimate: dict, K) -> dict | None:
    """One event's data of the joint coupling adjustment (:func:`coupling_adjustment`).

    The ω̇ part of the design of eq. 5 from the calibrated ω̇ (K⁻¹ ω̇_ACC), l, the filtered dipole
    m_f (SRF) and the window of each sample the ACC solution used.

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc, with :data:`cmoffset.mission.dipole.DIPOLE_VARIABLE`.
    estimate : dict
        Its estimate.json (``acc``: ``d_af_um``, ``windows_used``).
    K : array_like, shape (3, 3)
        The angular calibration (:func:`cmoffset.mission.angular_scale.angular_calibration`).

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
    sel = used_samples(filtered, estimate)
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


def coupling_solution_jacobian(omega_dot_f, m_f_srf, p_diag, det_idx, K, R) -> np.ndarray:
    """∂d/∂C of the calibrated solution (eq. cal-3).

    Removing a coupling Rᵀ C m_f(t) from l changes eq. 7 by

        Δd = −N⁻¹ Aᵀ P X_C vec(C),   X_C = ∂l/∂vec(C) (cal-2),   N = Aᵀ P A        (cal-3)

    (linear in C: exact), with A the ω̇ part of eq. 5 from K⁻¹ ω̇
    (:func:`cmoffset.mission.event_design.angular_design_matrix`).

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
