"""The parametric SCA1B solution: a square-wave attitude model per sub-manoeuvre.

With a noisy star camera the differenced ω̇ is dominated by noise; instead each window's
attitude is fitted with the double integrals of the square-wave torque shapes
(:func:`fit_window_attitude`, shapes from :mod:`cmoffset.estimator.signal_model`), the SCA1B
time-tag offset found from the same fits (:func:`sca_time_lag`), the model ω̇ built at the ACC
epochs (:func:`parametric_model`) and the offset solved with the ACC linear accelerations,
errors-in-variables corrected (:func:`parametric_solution`, :mod:`cmoffset.attitude.eiv`).
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.estimator import filters as flt
from cmoffset.config import with_defaults
from cmoffset.frames import srf_from_af_matrix
from cmoffset.jsonable import finite_list as _fl
from cmoffset.estimator.kinematics import angular_rate, omega_products
from cmoffset.estimator.prepare import (
    PreparedEvent,
    select_windows,
)
from cmoffset.estimator.solution import solve
from cmoffset.estimator.signal_model import square_wave_attitude_basis, square_wave_torque_basis
from cmoffset.attitude.conventions import convention_check
from cmoffset.attitude.eiv import eiv_correction, joint_crb, sigma_raised_to_joint_crb
from cmoffset.attitude.quaternions import integrated_body_rate
from cmoffset.attitude.rates import sca_config

log = logging.getLogger(__name__)


def fit_window_attitude(t_sca, theta, start: float, stop: float, period_s: float, poly_degree: int = 3) -> dict:
    """Square-wave ω̇ amplitudes of one sub-manoeuvre fitted to the SCA1B attitude alone.

    Per SRF axis, least squares over the SCA1B epochs inside [start, stop] of
    θ(t) = α0 B0(t) + α1 B1(t) + polynomial(t) (degree ``poly_degree`` in the window's normalised
    time: the slow attitude motion, gravity-gradient and gyroscopic torques, the long-period
    star-camera error), with B0, B1 the double integrals of the square wave and of its linear
    drift (:func:`cmoffset.estimator.signal_model.square_wave_attitude_basis`; edges from the
    window timing, period known).
    Only the samples inside the window: the mean rate that the first half-cycle leaves (3 α0 s)
    would inform α0 far more than the oscillation, but only if the attitude motion across the
    window edges were polynomial — the attitude control resumes there (fitting ±60 s beyond the
    edges biased the simulated amplitudes by tens of per cent). The covariance assumes white
    residuals.

    Parameters
    ----------
    t_sca : array_like, shape (n,)
        SCA1B epochs (GPS s) on the time scale of ``start`` and ``stop``.
    theta : array_like, shape (n, 3)
        Integrated body rate θ (rad, SRF;
        :func:`cmoffset.attitude.quaternions.integrated_body_rate`); epochs with a non-finite
        component are left out.
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period (s).
    poly_degree : int, optional
        Degree of the polynomial.

    Returns
    -------
    dict
        ``amp`` (3, 2): α0, α1 per SRF axis (rad/s²); ``cov`` (3, 2, 2) their covariance
        ((rad/s²)²); ``sigma_theta_rad`` (3,) the residuals' rms (rad); ``n`` the epochs used;
        ``dof`` = n - (3 + ``poly_degree``).

    Raises
    ------
    ValueError
        If the window holds fewer than 6 + ``poly_degree`` usable SCA1B epochs.
    """
    t_sca = np.asarray(t_sca, float)
    sel = (t_sca >= start) & (t_sca <= stop) & np.all(np.isfinite(theta), axis=1)
    ts, th = t_sca[sel], np.asarray(theta, float)[sel]
    n = ts.size
    n_par = 2 + poly_degree + 1
    if n < n_par + 3:
        raise ValueError(f"{n} SCA1B epochs in the window {start:.1f}-{stop:.1f} (need at least {n_par + 3})")
    tc = 0.5 * (start + stop)
    u = (ts - tc) / (0.5 * (stop - start))
    X = np.column_stack([square_wave_attitude_basis(ts, start, stop, period_s),
                         np.vander(u, poly_degree + 1, increasing=True)])
    # scale the columns for conditioning, undo afterwards
    sc = np.sqrt(np.sum(X**2, axis=0))
    Xs = X / sc
    coef, *_ = np.linalg.lstsq(Xs, th, rcond=None)
    res = th - Xs @ coef
    dof = n - n_par
    s2 = np.sum(res**2, axis=0) / dof
    XtX_inv = np.linalg.inv(Xs.T @ Xs)[:2, :2] / np.outer(sc[:2], sc[:2])
    amp = (coef[:2] / sc[:2, None]).T  # (3 axes, 2)
    cov = s2[:, None, None] * XtX_inv[None, :, :]
    return {"amp": amp, "cov": cov, "sigma_theta_rad": np.sqrt(s2), "n": int(n), "dof": int(dof)}


def sca_time_lag(sca_ds, recs, cfg: dict, step_s: float = 0.05) -> float:
    """SCA1B time-tag offset τ from the attitude alone (SCA time = ACC time + τ).

    The shift of the SCA1B epochs that best fits the square-wave model (:func:`fit_window_attitude`)
    with the window timing (edges from windows.csv, i.e. ACC1A time): the score is the explained
    sum of squares of the square-wave part, α̂ᵀ C_α⁻¹ α̂, summed over windows and SRF axes (in
    units of each axis's noise); windows too short for a fit are left out. A 0.5 s grid over
    ± ``sca1b.max_lag_s`` (the score is smooth on the scale of the 6 s half-period), then
    ``step_s`` within ±0.5 s of its best, and a parabolic refinement where the best is not at
    the end of the fine grid.

    Parameters
    ----------
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    recs : list of dict
        The windows (:func:`cmoffset.estimator.prepare.window_records`): start, stop (GPS s, ACC time).
    cfg : dict
        The configuration (``sca1b.max_lag_s``, ``sca1b.poly_degree``, ``windows.period_s``).
    step_s : float, optional
        Step of the fine grid (s).

    Returns
    -------
    float
        τ (s).
    """
    sc = sca_config(cfg)
    period = float(with_defaults(cfg, "windows")["period_s"])
    L = float(sc["max_lag_s"])
    t_sca, theta = integrated_body_rate(sca_ds)

    def score(lag):
        s = 0.0
        for w in recs:
            try:
                f = fit_window_attitude(t_sca - lag, theta, w["start"], w["stop"], period, int(sc["poly_degree"]))
            except ValueError:
                continue
            # explained sum of squares of the square-wave part, per noise variance
            for i in range(3):
                s += f["amp"][i] @ np.linalg.solve(f["cov"][i], f["amp"][i])
        return s

    coarse = np.arange(-L, L + 1e-9, 0.5)
    best = float(coarse[int(np.argmax([score(x) for x in coarse]))])
    fine = np.arange(max(best - 0.5, -L), min(best + 0.5, L) + 1e-9, step_s)
    vals = np.array([score(x) for x in fine])
    i = int(np.argmax(vals))
    if 0 < i < fine.size - 1:
        c0, cm, cp = vals[i], vals[i - 1], vals[i + 1]
        den = cm - 2 * c0 + cp
        frac = 0.5 * (cm - cp) / den if den != 0 else 0.0
        return float(fine[i] + frac * step_s)
    return float(fine[i])


def parametric_model(prep: PreparedEvent, sca_ds, recs, cfg: dict, lag_s: float = 0.0) -> dict:
    """ω̇ of every sub-manoeuvre from the SCA1B attitude alone (square-wave model), and its basis.

    Per window: :func:`fit_window_attitude` (SRF) on the SCA1B epochs shifted onto the ACC's time
    scale (SCA time - ``lag_s`` = ACC time); the model ω̇ is α0 s(t) + α1 s(t) (t - tc)/(T_w/2)
    inside the window and zero outside, rotated to AF. Parameter (window, SRF axis i, shape j) has
    the filtered AF ω̇ basis_f[w][:, j] R[i, :].

    Parameters
    ----------
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`): time, segments, sos, zero_phase.
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    recs : list of dict
        The windows (:func:`cmoffset.estimator.prepare.window_records`).
    cfg : dict
        The configuration (``sca1b.poly_degree``, ``windows.period_s``, ``filters``, ``af_to_srf``).
    lag_s : float, optional
        SCA1B time-tag offset (s; :func:`sca_time_lag`).

    Returns
    -------
    dict
        ``omega_dot_af`` (time, 3): the model ω̇ (rad/s², AF) at the ACC epochs, unfiltered;
        ``basis_f``: per window the band-passed unit shapes (time, 2); ``fits``: per window
        :func:`fit_window_attitude`; ``R`` (3, 3): v_SRF = R v_AF.

    Raises
    ------
    ValueError
        If a window has too few SCA1B epochs for :func:`fit_window_attitude`.
    """
    fc = flt.filter_config(cfg)
    sc = sca_config(cfg)
    period = float(with_defaults(cfg, "windows")["period_s"])
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    t = prep.time
    t_sca, theta = integrated_body_rate(sca_ds)
    t_sca = t_sca - lag_s  # on the ACC's time scale
    wd = np.zeros((t.size, 3))
    basis_f, fits = [], []
    for w in recs:
        f = fit_window_attitude(t_sca, theta, w["start"], w["stop"], period, int(sc["poly_degree"]))
        fits.append(f)
        lo = int(np.searchsorted(t, w["start"], "left"))
        hi = int(np.searchsorted(t, w["stop"], "left"))
        B = np.zeros((t.size, 2))
        B[lo:hi] = square_wave_torque_basis(t[lo:hi], w["start"], w["stop"], period)
        basis_f.append(flt.filter_segments(B, prep.segments, prep.sos, fc["detrend"], prep.zero_phase))
        wd[lo:hi] += (B[lo:hi] @ f["amp"].T) @ R  # SRF ω̇ (n, 3) -> AF: v_AF = v_SRF R
    return {"omega_dot_af": wd, "basis_f": basis_f, "fits": fits, "R": R}


def parametric_solution(prep: PreparedEvent, sca_ds, windows, cfg: dict) -> dict:
    """SCA1B solution from a per-window square-wave attitude model (:func:`parametric_model`).

    Uses the SCA1B attitude, the window timing (windows.csv) and the ACC linear accelerations;
    never the ACC angular channels (those enter only the convention check). Steps: the SCA1B
    time-tag offset from the attitude (:func:`sca_time_lag`); per window the square-wave
    amplitudes α̂ and their covariance C_α (:func:`fit_window_attitude`; a window too short for
    the fit is dropped with its reason); the weighted least squares of
    :func:`cmoffset.estimator.solution.solve` with the model ω̇ band-passed like the ACC's (start values,
    identifiability, scale-factor budget); then d from the windows' square-wave amplitudes, each
    window weighted by its own attitude and linear noise, errors-in-variables corrected
    (:func:`cmoffset.attitude.eiv.amplitude_gls`, via :func:`cmoffset.attitude.eiv.eiv_correction`).

    Parameters
    ----------
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    windows : list of dict
        The sub-manoeuvres as records (:func:`cmoffset.estimator.prepare.window_records`).
    cfg : dict
        The configuration (``sca1b``, ``estimate``, ``filters``, ``windows``, ``af_to_srf``).

    Returns
    -------
    dict
        The solution of :func:`cmoffset.estimator.solution.solve`, its d and σ replaced by the EIV-corrected
        ones (:func:`cmoffset.attitude.eiv.eiv_correction`; the least squares kept as
        ``d_uncorrected_srf_um``) when a
        noise PSD is available, plus ``time_lag_s`` (s), ``method`` ("parametric"),
        ``window_fits`` (per window: amplitude and drift in rad/s², SRF, their σ, σ_θ in rad,
        epochs), ``crb_srf_um`` (the joint ACC linear + SCA1B Cramér–Rao bound,
        :func:`cmoffset.attitude.eiv.joint_crb`;
        σ is raised to it where below it, ``sigma_raised_to_crb``,
        :func:`cmoffset.attitude.eiv.sigma_raised_to_joint_crb`),
        ``crb_linear_noise_srf_um`` (the bound if α were exact), ``convention_check``
        (:func:`cmoffset.attitude.conventions.convention_check`); ``windows_dropped`` includes the
        windows the SCA1B fit could not
        take. The ACC-only bound is the acc solution's ``crb_srf_um``.
    """
    recs = windows
    fc = flt.filter_config(cfg)
    fs = prep.fs
    lag = sca_time_lag(sca_ds, recs, cfg)
    ok_recs, bad_recs = [], []
    t_sca, theta = integrated_body_rate(sca_ds)
    period = float(with_defaults(cfg, "windows")["period_s"])
    for w in recs:
        try:
            fit_window_attitude(t_sca - lag, theta, w["start"], w["stop"], period, int(sca_config(cfg)["poly_degree"]))
            ok_recs.append(w)
        except ValueError as exc:
            bad_recs.append({**w, "reason": f"SCA1B: {exc}"})
    model = parametric_model(prep, sca_ds, ok_recs, cfg, lag_s=lag)
    R = model["R"]
    wd = model["omega_dot_af"]
    wd_f = flt.filter_segments(wd, prep.segments, prep.sos, fc["detrend"], prep.zero_phase)
    om = np.zeros_like(wd_f)
    for seg in prep.segments:
        om[seg] = angular_rate(np.nan_to_num(wd_f[seg]), fs)
    pr_f = flt.filter_segments(omega_products(om), prep.segments, prep.sos, fc["detrend"], prep.zero_phase)
    sol = solve(prep, prep.lin_f, wd_f, pr_f, ok_recs, cfg)
    sol.pop("_nuisance_fit_f", None)
    sol["windows_dropped"] = sol.get("windows_dropped", []) + bad_recs
    sol["time_lag_s"] = float(lag)
    sol["method"] = "parametric"
    sol["window_fits"] = [{"start": w["start"], "kind": w["kind"],
                           "amp_srf_rad_s2": _fl(f["amp"][:, 0]), "sigma_amp_srf_rad_s2": _fl(np.sqrt(f["cov"][:, 0, 0])),
                           "drift_srf_rad_s2": _fl(f["amp"][:, 1]), "sigma_theta_srf_rad": _fl(f["sigma_theta_rad"]),
                           "n_epochs": f["n"]} for w, f in zip(ok_recs, model["fits"])]
    d_af = np.array([np.nan if v is None else v for v in sol["d_af_um"]], float) * 1e-6
    det = np.isfinite(d_af)
    used, _, _ = select_windows(prep, ok_recs, cfg)
    in_sol = {w["start"] for w in sol.get("windows_used", [])}
    used = [u for u in used if u[0]["start"] in in_sol]
    if det.any() and used:
        d_c, _ = eiv_correction(sol, prep, used=used, recs=ok_recs, model=model, pr_f=pr_f, det=det,
                                R=R, cfg=cfg)
        if d_c is None:  # the bound at the time-domain least squares
            d_c = np.nan_to_num(d_af)
            if sol.get("d_uncorrected_srf_um") is None:  # no noise PSD: the time-domain least squares stands
                sol["weighting"] = "time-domain least squares, not errors-in-variables corrected"
        cov_j = joint_crb(prep, used, ok_recs, model, pr_f, d_c, det, R, cfg)
        sol["crb_linear_noise_srf_um"] = sol.get("crb_srf_um")  # as if α were exact
        sol["crb_srf_um"] = [None, None, None]
        if cov_j is not None:
            idx = np.nonzero(det)[0]
            full = np.zeros((3, 3))
            full[np.ix_(idx, idx)] = cov_j
            cj = np.sqrt(np.diag(R @ full @ R.T)) * 1e6
            cj[~np.isfinite(np.array([np.nan if v is None else v for v in sol["d_srf_um"]], float))] = np.nan
            sol["crb_srf_um"] = _fl(cj)
            sigma_raised_to_joint_crb(sol)
    # noise of the model ω̇ per AF axis at the observations: Σ_i R_ia² Bf C_wi Bfᵀ
    var_model = np.zeros((prep.time.size, 3))
    for wi, f in enumerate(model["fits"]):
        Bf = np.nan_to_num(model["basis_f"][wi])
        for i in range(3):
            v = np.einsum("kj,jl,kl->k", Bf, f["cov"][i], Bf)
            var_model += v[:, None] * (R[i, :] ** 2)[None, :]
    sol["convention_check"] = convention_check(prep, wd_f, var_model, ok_recs, cfg)
    log.info("SCA1B time-tag offset %.3f s (from the attitude and the window timing)", lag)
    return sol
