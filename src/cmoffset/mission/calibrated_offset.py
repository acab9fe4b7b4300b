"""The calibrated ACC-only offset of one event (method ``acc_cal``).

d_cal = d_acc + [d(K) − d(I)] (:func:`calibrated_solution_change`), the coupling removed where
one is given (:func:`cmoffset.mission.coupling.coupling_solution_jacobian`), and its covariance
with the calibration's,
the linear scales' and the coupling's shares (:func:`calibration_jacobian`,
:func:`linear_scale_jacobian`; :func:`calibrated_offset`).
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.config import with_defaults
from cmoffset.frames import srf_from_af_matrix
from cmoffset.mission.coupling import coupling_solution_jacobian
from cmoffset.mission.dipole import DIPOLE_VARIABLE
from cmoffset.mission.event_design import angular_design_matrix, used_samples

log = logging.getLogger(__name__)


def _event_design(filtered, estimate: dict):
    """(t, l (n, 3), ω̇ (n, 3), P (3,), det_idx) of the samples the ACC solution used."""
    acc = estimate["acc"]
    t = np.asarray(filtered["time"].values, float)
    lin = np.asarray(filtered["lin_acc_filtered"].transpose("time", "axis").values, float)
    wd = np.asarray(filtered["ang_acc_filtered"].transpose("time", "axis").values, float)
    sel = used_samples(filtered, estimate)
    d_af = np.array([np.nan if v is None else v for v in acc["d_af_um"]], float)
    return t[sel], lin[sel], wd[sel], np.flatnonzero(np.isfinite(d_af))


def calibrated_solution_change(lin_f, omega_dot_f, p_diag, det_idx, K) -> np.ndarray:
    """d(K) − d(I): the change of eq. 7 when the ACC ω̇ is replaced by K⁻¹ ω̇.

    Both weighted least squares over the same samples, with the ω̇ part of eq. 5 only
    (:func:`cmoffset.mission.event_design.angular_design_matrix`).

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


def linear_scale_jacobian(omega_dot_f, p_diag, det_idx, K, d_af_m) -> np.ndarray:
    """∂d/∂s_a for relative scale errors s_a of the linear axes a (AF).

    A linear scale error scales l_a: Δd = N⁻¹ Aᵀ P (e_a ⊙ A d) to first order, A from K⁻¹ ω̇; the
    fit A d stands for l_a, so the linear accelerations themselves are not needed.

    Parameters
    ----------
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
    (:func:`cmoffset.mission.coupling.coupling_adjustment` over the satellite's events), the
    torquer-locked coupling removed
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
        :func:`cmoffset.mission.angular_scale.angular_calibration`: ``K``, ``cov_k``.
    cfg : dict
        The configuration (``estimate``, ``af_to_srf``).
    coupling : dict, optional
        :func:`cmoffset.mission.coupling.coupling_adjustment` (``C``, ``cov``); used where
        filtered.nc holds the dipole.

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
    Js[det] = linear_scale_jacobian(wd, p_diag, det, K, np.nan_to_num(d_cal_af))
    C_noise = np.array([[np.nan if v is None else v for v in row] for row in acc["cov_srf_um2"]], float)
    C_K = R @ (JK @ np.asarray(calibration["cov_k"], float) @ JK.T) @ R.T * 1e12
    C_s = R @ (sf**2 * Js @ Js.T) @ R.T * 1e12
    C_C = np.zeros((3, 3))
    shift_c = np.zeros(3)
    if coupling is not None and DIPOLE_VARIABLE in filtered:
        sel = used_samples(filtered, estimate)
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
