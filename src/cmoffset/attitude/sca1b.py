"""Attitude-based angular rates and accelerations from SCA1B (paper section 2.2, eq. 6).

Convention (docs/formats.md): q = (w, x, y, z), Hamilton, scalar first; R(q) maps SRF vectors
to inertial ones, v_inertial = R(q) v_SRF, so the body rate in SRF follows from
[ω×] = R(q)ᵀ dR(q)/dt. Between two epochs the attitude increment (eq. 6) is
Q_1^0 = q(t0)* ∘ q(t1) (R(q1) = R(q0) R(Q_1^0)), its rotation vector Δθ, and ω = Δθ / Δt at
the mid-epoch. ω is interpolated (cubic spline) to the ACC's 10 Hz epochs and
differentiated (the spline's derivative) to ω̇, rotated SRF -> AF, time-aligned to the ACC
by cross-correlating the band-passed ω̇, and then goes through the same filter and
estimator as the ACC solution (with the ACC linear accelerations).
"""

from __future__ import annotations

import logging

import numpy as np
import xarray as xr
from scipy.interpolate import CubicSpline

from cmoffset.estimator import filters as flt
from cmoffset.estimator import noise
from cmoffset.config import with_defaults
from cmoffset.frames import AXES, srf_from_af_matrix
from cmoffset.jsonable import finite as _f
from cmoffset.jsonable import finite_list as _fl
from cmoffset.estimator.kinematics import angular_rate, design_matrix, omega_products
from cmoffset.estimator.prepare import (
    estimate_config,
    noise_runs,
    prepared_view,
    select_windows,
    window_records,
)
from cmoffset.estimator.solution import raise_to_bound, solve

log = logging.getLogger(__name__)


def quat_multiply(p, q) -> np.ndarray:
    """Hamilton product p ∘ q of scalar-first quaternions.

    With R(q) the matrix of :func:`quat_to_matrix`, R(p ∘ q) = R(p) R(q).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), scalar first; the leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)
        p ∘ q, scalar first (not renormalised).
    """
    p = np.asarray(p, float)
    q = np.asarray(q, float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack([pw * qw - px * qx - py * qy - pz * qz,
                     pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw], axis=-1)


def quat_conjugate(q) -> np.ndarray:
    """Conjugate q* = (w, -x, -y, -z) of scalar-first quaternions.

    For a unit quaternion the conjugate is the inverse rotation: R(q*) = R(q)ᵀ.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), scalar first.

    Returns
    -------
    ndarray, shape (..., 4)
        q*, scalar first.
    """
    q = np.asarray(q, float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix R(q) of scalar-first quaternions, with v_inertial = R(q) v_SRF.

    The quaternions are normalised first (docs/formats.md: Hamilton, scalar first, SRF -> inertial).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), scalar first, not necessarily of unit norm.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        R(q).
    """
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def rotation_vector(q) -> np.ndarray:
    """Rotation vector Δθ of unit quaternion(s): the shortest rotation, |Δθ| ≤ π.

    q is normalised and taken with w ≥ 0 (q and -q are the same rotation); then
    Δθ = 2 atan2(|v|, w) v / |v| with v the vector part, and Δθ = 2 v where |v| ≤ 1e-12
    (the small-angle limit).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions (w, x, y, z), scalar first.

    Returns
    -------
    ndarray, shape (..., 3)
        Δθ (rad), in the frame of the vector part (for the increment q(t0)* ∘ q(t1): SRF at t0).
    """
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(s, q[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(s > 1e-12, ang / s, 2.0)
    return v * k


def body_rate(time, quat):
    """Body rate in SRF from consecutive quaternions (eq. 6).

    Per pair of epochs the attitude increment Q_1^0 = q(t0)* ∘ q(t1) (R(q1) = R(q0) R(Q_1^0)), its
    rotation vector Δθ (:func:`rotation_vector`), and ω = Δθ / Δt at the mid-epoch: the SRF body
    rate of [ω×] = R(q)ᵀ dR(q)/dt.

    Parameters
    ----------
    time : array_like, shape (n,)
        Epochs (GPS s), strictly increasing (a repeated epoch divides by Δt = 0).
    quat : array_like, shape (n, 4)
        Unit quaternions (w, x, y, z), SRF -> inertial, at ``time``.

    Returns
    -------
    t_mid : ndarray, shape (n - 1,)
        Mid-epochs (t_k + t_(k+1)) / 2 (GPS s).
    omega : ndarray, shape (n - 1, 3)
        ω (rad/s) in SRF at ``t_mid``.
    """
    t = np.asarray(time, float)
    q = np.asarray(quat, float)
    dq = quat_multiply(quat_conjugate(q[:-1]), q[1:])
    dt = np.diff(t)
    return 0.5 * (t[1:] + t[:-1]), rotation_vector(dq) / dt[:, None]


def sca_quaternions(sca_ds):
    """Epochs and quaternions of an SCA1B dataset, in time order, repeated epochs dropped.

    Parameters
    ----------
    sca_ds : xarray.Dataset
        SCA1B (:func:`cmoffset.io.read_sca1b`): ``time`` and ``quat`` (time, q); with a ``q``
        coordinate the components are taken by name (w, x, y, z), otherwise in stored order.

    Returns
    -------
    t : ndarray, shape (n,)
        Epochs (GPS s), strictly increasing (the first of each repeated epoch kept).
    q : ndarray, shape (n, 4)
        Quaternions (w, x, y, z), scalar first, SRF -> inertial.
    """
    ds = sca_ds.transpose("time", "q") if "q" in sca_ds.dims else sca_ds
    t = np.asarray(ds["time"].values, float)
    q = np.asarray(ds["quat"].sel(q=["w", "x", "y", "z"]).values if "q" in ds.coords else ds["quat"].values, float)
    order = np.argsort(t)
    t, q = t[order], q[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    return t[keep], q[keep]


def rates_at(time_out, sca_ds):
    """ω and ω̇ in SRF at ``time_out`` from an SCA1B dataset.

    The mid-epoch rates of :func:`body_rate` (eq. 6) are interpolated by a cubic spline, and ω̇ is
    the spline's derivative. Epochs outside the span of the mid-epoch rates (half an SCA1B sample
    inside the SCA1B span) get NaN.

    Parameters
    ----------
    time_out : array_like, shape (m,)
        Output epochs (GPS s), e.g. the ACC's 10 Hz epochs.
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`sca_quaternions`).

    Returns
    -------
    omega : ndarray, shape (m, 3)
        ω (rad/s), SRF.
    omega_dot : ndarray, shape (m, 3)
        ω̇ (rad/s²), SRF.
    """
    t, q = sca_quaternions(sca_ds)
    tm, w = body_rate(t, q)
    cs = CubicSpline(tm, w, axis=0)
    to = np.asarray(time_out, float)
    inside = (to >= tm[0]) & (to <= tm[-1])
    om = np.full((to.size, 3), np.nan)
    omd = np.full((to.size, 3), np.nan)
    om[inside] = cs(to[inside])
    omd[inside] = cs(to[inside], 1)
    return om, omd


def time_lag(x, y, fs_hz: float, max_lag_s: float = 5.0) -> float:
    """Lag τ maximising Σ x(t) y(t + τ): y is x delayed by τ.

    The cross-correlation (by FFT, zero padded) of each column pair is summed over the columns, its
    maximum is searched over integer lags within ±round(``max_lag_s`` fs) samples and refined by a
    parabola through its neighbours (not at the limits of the search). NaN counts as zero.

    Parameters
    ----------
    x, y : array_like, shape (n,) or (n, k)
        Two series on the same epochs (e.g. the band-passed ACC and SCA1B ω̇, rad/s²).
    fs_hz : float
        Sampling rate (Hz).
    max_lag_s : float, optional
        Search range ± (s).

    Returns
    -------
    float
        τ (s); positive when y lags x.
    """
    x = np.nan_to_num(np.asarray(x, float))
    y = np.nan_to_num(np.asarray(y, float))
    if x.ndim == 1:
        x, y = x[:, None], y[:, None]
    n = x.shape[0]
    L = int(round(max_lag_s * fs_hz))
    nfft = int(2 ** np.ceil(np.log2(2 * n)))
    X = np.fft.rfft(x, nfft, axis=0)
    Y = np.fft.rfft(y, nfft, axis=0)
    cc = np.fft.irfft(np.conj(X) * Y, nfft, axis=0).sum(axis=1)
    lags = np.concatenate([np.arange(0, L + 1), np.arange(-L, 0)])
    vals = np.concatenate([cc[: L + 1], cc[nfft - L:]])
    i = int(np.argmax(vals))
    k = lags[i]
    if -L < k < L:
        c0, cm, cp = cc[k % nfft], cc[(k - 1) % nfft], cc[(k + 1) % nfft]
        den = cm - 2 * c0 + cp
        frac = 0.5 * (cm - cp) / den if den != 0 else 0.0
    else:
        frac = 0.0
    return float((k + frac) / fs_hz)


def sca1b_rates_af(sca_ds, time_acc, cfg: dict, lag_s: float = 0.0):
    """SCA1B ω and ω̇ in AF at the ACC epochs, the SCA1B time scale shifted by ``lag_s``.

    :func:`rates_at` at SCA time = ACC time - ``lag_s``, rotated SRF -> AF (v_AF = Rᵀ v_SRF,
    R of ``af_to_srf``).

    Parameters
    ----------
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    time_acc : array_like, shape (n,)
        ACC epochs (GPS s).
    cfg : dict
        The configuration (``af_to_srf``, docs/frames.md).
    lag_s : float, optional
        Time-tag offset (s) subtracted from ``time_acc`` before the SCA1B rates are evaluated.

    Returns
    -------
    omega : ndarray, shape (n, 3)
        ω (rad/s), AF; NaN outside the SCA1B span.
    omega_dot : ndarray, shape (n, 3)
        ω̇ (rad/s²), AF; NaN outside the SCA1B span.
    """
    om, omd = rates_at(np.asarray(time_acc, float) - lag_s, sca_ds)
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    return om @ R, omd @ R  # v_AF = Rᵀ v_SRF, row-wise


def _filtered_sca(prep, sca_ds, cfg, lag_s):
    fc = flt.filter_config(cfg)
    om, omd = sca1b_rates_af(sca_ds, prep["time"], cfg, lag_s)
    ok = np.all(np.isfinite(omd), axis=1)
    omd0 = np.where(ok[:, None], omd, 0.0)
    om0 = np.where(ok[:, None], om, 0.0)
    wd_f = flt.filter_segments(omd0, prep["segments"], prep["sos"], fc["detrend"], prep["zero_phase"])
    pr_f = flt.filter_segments(omega_products(om0), prep["segments"], prep["sos"], fc["detrend"], prep["zero_phase"])
    return wd_f, pr_f, ok


def differencing_gain(f_hz, dt_s: float = 1.0) -> np.ndarray:
    """Amplitude gain of a rate formed from attitude differences over Δt at the mid-epoch (eq. 6).

    sinc(f Δt) = sin(π f Δt) / (π f Δt): 1 - 1.1 % at 83 mHz and Δt = 1 s.

    Parameters
    ----------
    f_hz : float or array_like
        Frequency (Hz).
    dt_s : float, optional
        Differencing interval Δt (s), the SCA1B sampling (1 s).

    Returns
    -------
    ndarray
        The gain (dimensionless), shape of ``f_hz``.
    """
    return np.sinc(np.asarray(f_hz, float) * dt_s)


def sca1b_solution(prep: dict, sca_ds, windows, cfg: dict) -> dict:
    """The attitude-based solution (paper §2.2): SCA1B ω̇ with the ACC linear accelerations.

    ``sca1b.method`` chooses the estimator: ``parametric`` (default; :func:`parametric_solution`,
    unbiased with a noisy star camera) or ``differenced`` (:func:`differenced_solution`: the
    paper's eq. 6 rates differentiated, corrected for the 1 s differencing gain at the manoeuvre
    frequency; errors in variables make it shrink toward zero when the attitude noise is tens of
    µrad).

    Parameters
    ----------
    prep : dict
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`): time, lin_f (m/s², AF), masks,
        segments, fs, sos; optionally ``steps`` and ``noise_psd_fallback``.
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    windows : pandas.DataFrame or list of dict
        The sub-manoeuvres (kind, axis, start, stop in GPS s; :func:`cmoffset.estimator.windows.detect_windows`).
    cfg : dict
        The configuration (``sca1b``, ``estimate``, ``filters``, ``windows``, ``af_to_srf``).

    Returns
    -------
    dict
        The solution of :func:`cmoffset.estimator.solution.solve` (d in µm, AF and SRF, σ, covariance,
        status, ...) plus ``time_lag_s``, ``method`` and ``convention_check``, and the keys of the
        chosen method.
    """
    if str(sca_config(cfg)["method"]).lower() == "differenced":
        return differenced_solution(prep, sca_ds, windows, cfg)
    return parametric_solution(prep, sca_ds, windows, cfg)


def differenced_solution(prep: dict, sca_ds, windows, cfg: dict) -> dict:
    """SCA1B solution from the rates of 1 s quaternion differences (eq. 6).

    ω and ω̇ from :func:`rates_at` (splined to the ACC's 10 Hz epochs), time-aligned to the ACC by
    cross-correlation of the band-passed ω̇ over the windows (:func:`time_lag` within
    ± ``sca1b.max_lag_s``; zero lag when fewer than 100 samples are usable), filtered like the ACC,
    ω̇ divided by the differencing gain sinc(f0 Δt) at f0 = 1 / ``windows.period_s`` (the
    band-passed ω̇ is the fundamental to within the cascade's suppression of the 3rd harmonic)
    and the ω products by its square; SCA1B coverage gaps are masked with ± ``estimate.guard_s``
    around them; then :func:`cmoffset.estimator.solution.solve`.

    Parameters
    ----------
    prep : dict
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    windows : pandas.DataFrame or list of dict
        The sub-manoeuvres (:func:`cmoffset.estimator.prepare.window_records`).
    cfg : dict
        The configuration (``sca1b``, ``estimate``, ``filters``, ``windows``, ``af_to_srf``).

    Returns
    -------
    dict
        The solution of :func:`cmoffset.estimator.solution.solve` plus ``time_lag_s`` (s, SCA1B behind ACC),
        ``method`` ("differenced"), ``differencing_gain`` and ``convention_check``
        (:func:`convention_check`).
    """
    recs = window_records(windows)
    fs = prep["fs"]
    t = prep["time"]
    max_lag = float(sca_config(cfg)["max_lag_s"])
    period = float(with_defaults(cfg, "windows")["period_s"])
    dt_sca = float(np.median(np.diff(np.asarray(sca_ds["time"].values, float))))
    gain = float(differencing_gain(1.0 / period, dt_sca))
    wd0, _, ok0 = _filtered_sca(prep, sca_ds, cfg, 0.0)
    inwin = np.zeros(t.size, bool)
    for w in recs:
        inwin |= (t >= w["start"]) & (t < w["stop"])
    sel = inwin & ok0 & ~prep["bad"]
    lag = time_lag(prep["omega_dot_f"][sel], wd0[sel], fs, max_lag) if sel.sum() > 100 else 0.0
    # y(t) = x(t - lag): SCA ω̇ lags the ACC's by `lag`; shift the SCA series back
    wd_f, pr_f, ok = _filtered_sca(prep, sca_ds, cfg, -lag)
    wd_f, pr_f = wd_f / gain, pr_f / gain**2
    guard = float(estimate_config(cfg)["guard_s"])
    # SCA1B coverage gaps: mask them and the filter transients around them
    bad = prep["bad"] | ~ok
    if (~ok).any():
        from scipy import ndimage

        bad = bad | ndimage.binary_dilation(~ok, np.ones(2 * int(guard * fs) + 1, bool))
    prep2 = dict(prep, bad=bad)
    sol = solve(prep2, prep["lin_f"], wd_f, pr_f, recs, cfg)
    sol.pop("_nuisance_fit_f", None)
    sol["time_lag_s"] = float(lag)
    sol["method"] = "differenced"
    sol["differencing_gain"] = gain
    sol["convention_check"] = convention_check(prep2, wd_f, None, recs, cfg)
    log.info("SCA1B vs ACC time lag %.3f s", lag)
    return sol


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


def parametric_solution(prep: dict, sca_ds, windows, cfg: dict) -> dict:
    """SCA1B solution from a per-window square-wave attitude model (:func:`parametric_model`).

    Uses the SCA1B attitude, the window timing (windows.csv) and the ACC linear accelerations;
    never the ACC angular channels (those enter only the convention check). Steps: the SCA1B
    time-tag offset from the attitude (:func:`sca_time_lag`); per window the square-wave
    amplitudes α̂ and their covariance C_α (:func:`fit_window_attitude`; a window too short for
    the fit is dropped with its reason); the weighted least squares of
    :func:`cmoffset.estimator.solution.solve` with the model ω̇ band-passed like the ACC's (start values,
    identifiability, scale-factor budget); then d from the windows' square-wave amplitudes, each
    window weighted by its own attitude and linear noise, errors-in-variables corrected
    (:func:`amplitude_gls`, via :func:`eiv_correction`).

    Parameters
    ----------
    prep : dict
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    windows : pandas.DataFrame or list of dict
        The sub-manoeuvres (:func:`cmoffset.estimator.prepare.window_records`).
    cfg : dict
        The configuration (``sca1b``, ``estimate``, ``filters``, ``windows``, ``af_to_srf``).

    Returns
    -------
    dict
        The solution of :func:`cmoffset.estimator.solution.solve`, its d and σ replaced by the EIV-corrected
        ones (:func:`eiv_correction`; the least squares kept as ``d_uncorrected_srf_um``) when a
        noise PSD is available, plus ``time_lag_s`` (s), ``method`` ("parametric"),
        ``window_fits`` (per window: amplitude and drift in rad/s², SRF, their σ, σ_θ in rad,
        epochs), ``crb_srf_um`` (the joint ACC linear + SCA1B Cramér–Rao bound, :func:`joint_crb`;
        σ is raised to it where below it, ``sigma_raised_to_crb``, :func:`sigma_raised_to_joint_crb`),
        ``crb_linear_noise_srf_um`` (the bound if α were exact), ``convention_check``
        (:func:`convention_check`); ``windows_dropped`` includes the windows the SCA1B fit could not
        take. The ACC-only bound is the acc solution's ``crb_srf_um``.
    """
    recs = window_records(windows)
    fc = flt.filter_config(cfg)
    fs = prep["fs"]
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
    wd_f = flt.filter_segments(wd, prep["segments"], prep["sos"], fc["detrend"], prep["zero_phase"])
    om = np.zeros_like(wd_f)
    for seg in prep["segments"]:
        om[seg] = angular_rate(np.nan_to_num(wd_f[seg]), fs)
    pr_f = flt.filter_segments(omega_products(om), prep["segments"], prep["sos"], fc["detrend"], prep["zero_phase"])
    sol = solve(prep, prep["lin_f"], wd_f, pr_f, ok_recs, cfg)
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
        d_c, _ = eiv_correction(sol, prep, used, ok_recs, model, wd_f, pr_f, det, R, cfg)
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
    var_model = np.zeros((prep["time"].size, 3))
    for wi, f in enumerate(model["fits"]):
        Bf = np.nan_to_num(model["basis_f"][wi])
        for i in range(3):
            v = np.einsum("kj,jl,kl->k", Bf, f["cov"][i], Bf)
            var_model += v[:, None] * (R[i, :] ** 2)[None, :]
    sol["convention_check"] = convention_check(prep, wd_f, var_model, ok_recs, cfg)
    log.info("SCA1B time-tag offset %.3f s (from the attitude and the window timing)", lag)
    return sol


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
        Per window, :func:`fit_window_attitude` (``cov`` (3, 2, 2), SRF).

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
    usable samples on its two band-passed unit shapes ``basis_f`` (:func:`parametric_model`). The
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
        :func:`fit_window_attitude`: ``amp`` (3, 2) and ``cov`` (3, 2, 2), SRF.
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


def eiv_correction(sol, prep, used, recs, model, wd_f, pr_f, det, R, cfg):
    """The parametric SCA1B d and its σ: :func:`amplitude_gls` over the used windows.

    Per window (``used``, matched to ``recs`` / ``model`` by start time): the linear amplitudes
    (:func:`linear_amplitudes`, the ω×(ω×d) part of the model ω taken out at the least-squares d of
    ``sol``; ~1e-4 of the signal) and the attitude amplitudes (:func:`attitude_amplitudes_af`),
    under the noise PSD of the linear accelerations outside the windows (Welch,
    ``estimate.psd_nperseg``; ``prep["noise_psd_fallback"]`` when the data outside are too short).

    Parameters
    ----------
    sol : dict
        The time-domain least-squares solution (:func:`cmoffset.estimator.solution.solve`); updated in place.
    prep : dict
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
    used : list of tuple
        (record, slice, valid) of the windows in the solution (:func:`cmoffset.estimator.prepare.select_windows`).
    recs : list of dict
        The windows fitted by :func:`parametric_model`, in its order.
    model : dict
        :func:`parametric_model`: ``basis_f``, ``fits``.
    wd_f : ndarray, shape (time, 3)
        The band-passed model ω̇ (rad/s², AF); not used.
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
    fs = prep["fs"]
    idx = np.nonzero(det)[0]
    runs = noise_runs(prep, recs, float(ec["guard_s"]))
    f_psd, S_psd, _ = noise.psd_from_runs(prep["lin_f"], runs, fs, int(ec["psd_nperseg"]))
    if S_psd is None and prep.get("noise_psd_fallback") is not None:
        f_psd, S_psd = prep["noise_psd_fallback"]
    if S_psd is None:
        return None, None
    d_ls = np.nan_to_num(np.array([np.nan if v is None else v for v in sol["d_af_um"]], float) * 1e-6)
    q_lin = np.einsum("kaj,j->ka", design_matrix(None, np.zeros_like(pr_f[:, :3]), np.nan_to_num(pr_f)), d_ls)
    where = {w["start"]: k for k, w in enumerate(recs)}
    obs = []
    for w, sl, valid in used:
        k = where[w["start"]]
        c, E = linear_amplitudes(prep["lin_f"], model["basis_f"][k], sl, valid, (f_psd, S_psd), fs, q_lin)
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
    fs = prep["fs"]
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
        e = np.nan_to_num(prep["lin_f"][sl]) - np.einsum("kaj,j->ka", A, d)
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
    prep : dict
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
    used : list of tuple
        (record, slice, valid) of the windows in the solution (:func:`cmoffset.estimator.prepare.select_windows`).
    recs : list of dict
        The windows fitted by :func:`parametric_model`, in its order.
    model : dict
        :func:`parametric_model`: ``basis_f``, ``fits``.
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
    fs = prep["fs"]
    idx = np.nonzero(det)[0]
    runs = noise_runs(prep, recs, float(ec["guard_s"]))
    f_psd, S_psd, _ = noise.psd_from_runs(prep["lin_f"], runs, fs, int(ec["psd_nperseg"]))
    if S_psd is None and prep.get("noise_psd_fallback") is not None:
        f_psd, S_psd = prep["noise_psd_fallback"]
    if S_psd is None:
        return None
    gain_min = float(ec["crb_min_gain"])

    def band(f):
        g = np.abs(flt.cascade_response(prep["sos"], np.maximum(f, 1e-6), fs, zero_phase=True))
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


def sca1b_angular_acceleration_af(sca_ds, prepared, cfg: dict, times=None) -> xr.DataArray:
    """Band-passed SCA1B ω̇ in AF on the ACC epochs (time-aligned), filtered like the ACC's
    ω̇ — for comparisons such as the paper's Fig. 5.

    Parameters
    ----------
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    prepared : xarray.Dataset
        The prepared event (:func:`cmoffset.estimator.prepare.prepare_event`, filtered.nc): its time
        grid, segments and filter.
    cfg : dict
        The configuration (``filters``, ``af_to_srf``, ``sca1b.max_lag_s``).
    times : array_like, optional
        Output epochs (nearest samples).

    Returns
    -------
    xarray.DataArray
        (time, axis) in rad/s², attrs ``time_lag_s`` (SCA1B behind ACC).
    """
    prep = prepared_view(prepared)
    wd0, _, ok = _filtered_sca(prep, sca_ds, cfg, 0.0)
    sel = ok & ~prep["bad"]
    max_lag = float(sca_config(cfg)["max_lag_s"])
    lag = time_lag(prep["omega_dot_f"][sel], wd0[sel], prep["fs"], max_lag) if sel.sum() > 100 else 0.0
    wd_f, _, ok = _filtered_sca(prep, sca_ds, cfg, -lag)
    wd_f[~ok] = np.nan
    da = xr.DataArray(wd_f, dims=("time", "axis"), coords={"time": prep["time"], "axis": list(AXES)},
                      attrs={"units": "rad/s2", "frame": "AF", "time_lag_s": lag, "source": "SCA1B"})
    if times is not None:
        da = da.sel(time=np.asarray(times, float), method="nearest")
    return da


# ---------------------------------------------------------------------------------------
# parametric attitude model of a sub-manoeuvre (noisy star camera)
# ---------------------------------------------------------------------------------------
def integrated_body_rate(sca_ds):
    """Running integral θ of the body rate at the SCA1B epochs (eq. 6).

    θ_k = Σ_(j<k) Δθ_j with Δθ_j the rotation vector of q(t_j)* ∘ q(t_(j+1)), θ_0 = 0. The sum
    telescopes: an attitude error n_k at epoch k enters θ_k as n_k - n_0, so white attitude noise
    stays white in θ (no differencing, hence no 1 - sinc attenuation), and d²θ/dt² is the
    body-frame ω̇ that the accelerometer senses. The second-order terms of composing 1 s
    increments, ~ |ω_orb| |ω_man| Δt² / 2 ~ 2e-8 rad, are far below any star-camera noise.

    Parameters
    ----------
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`sca_quaternions`).

    Returns
    -------
    t : ndarray, shape (n,)
        SCA1B epochs (GPS s).
    theta : ndarray, shape (n, 3)
        θ (rad), SRF.
    """
    t, q = sca_quaternions(sca_ds)
    dq = quat_multiply(quat_conjugate(q[:-1]), q[1:])
    theta = np.zeros((t.size, 3))
    theta[1:] = np.cumsum(rotation_vector(dq), axis=0)
    return t, theta


def _ramp2(x):
    """∫∫ of the unit step at 0: max(x, 0)² / 2."""
    return 0.5 * np.maximum(x, 0.0) ** 2


def _ramp3(x, e_minus_tc):
    """∫∫ of (u - tc) H(u - e) at x = t - e: H(x) ((e - tc) x²/2 + x³/6)."""
    xp = np.maximum(x, 0.0)
    return e_minus_tc * xp**2 / 2.0 + xp**3 / 6.0


def square_wave_edges(start: float, stop: float, period_s: float) -> np.ndarray:
    """Switching epochs of the MTQ square wave: start + k T/2, k = 0 .. n.

    n = round((stop - start) / (T/2)), at least 1, so the last edge is the half-period closest
    to ``stop``.

    Parameters
    ----------
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period T (s).

    Returns
    -------
    ndarray, shape (n + 1,)
        Edge epochs (GPS s).
    """
    half = 0.5 * period_s
    n = max(int(round((stop - start) / half)), 1)
    return start + half * np.arange(n + 1)


def square_wave_torque_basis(t, start: float, stop: float, period_s: float) -> np.ndarray:
    """The two ω̇ shapes of a sub-manoeuvre at epochs ``t``.

    The unit square wave s(t) (+1 in the first half-cycle, zero outside the edges
    [start, last edge) of :func:`square_wave_edges`) and s(t) (t - tc) / (T_w/2), its linear
    amplitude drift (the field turns slowly along the orbit), tc the window centre and T_w the
    window length between the first and last edge.

    Parameters
    ----------
    t : array_like, shape (n,)
        Epochs (GPS s).
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period (s).

    Returns
    -------
    ndarray, shape (n, 2)
        s(t) and its drift shape (dimensionless; times an amplitude in rad/s² gives ω̇).
    """
    t = np.asarray(t, float)
    e = square_wave_edges(start, stop, period_s)
    k = np.searchsorted(e, t, side="right") - 1
    inside = (k >= 0) & (k < e.size - 1)
    s = np.where(inside, np.where(k % 2 == 0, 1.0, -1.0), 0.0)
    tc = 0.5 * (e[0] + e[-1])
    half_w = 0.5 * (e[-1] - e[0])
    return np.column_stack([s, s * (t - tc) / half_w])


def square_wave_attitude_basis(t, start: float, stop: float, period_s: float) -> np.ndarray:
    """Exact double time integrals (from ``start``) of :func:`square_wave_torque_basis`.

    The attitude angle that each ω̇ shape produces, zero before ``start`` and continued past
    the last edge with the rate the square wave leaves.

    Parameters
    ----------
    t : array_like, shape (n,)
        Epochs (GPS s).
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period (s).

    Returns
    -------
    ndarray, shape (n, 2)
        B0, B1 (rad per rad/s², i.e. s²).
    """
    t = np.asarray(t, float)
    e = square_wave_edges(start, stop, period_s)
    tc = 0.5 * (e[0] + e[-1])
    half_w = 0.5 * (e[-1] - e[0])
    b0 = np.zeros(t.size)
    b1 = np.zeros(t.size)
    for k in range(e.size - 1):
        sgn = 1.0 if k % 2 == 0 else -1.0
        b0 += sgn * (_ramp2(t - e[k]) - _ramp2(t - e[k + 1]))
        b1 += sgn * (_ramp3(t - e[k], e[k] - tc) - _ramp3(t - e[k + 1], e[k + 1] - tc))
    return np.column_stack([b0, b1 / half_w])


def fit_window_attitude(t_sca, theta, start: float, stop: float, period_s: float, poly_degree: int = 3) -> dict:
    """Square-wave ω̇ amplitudes of one sub-manoeuvre fitted to the SCA1B attitude alone.

    Per SRF axis, least squares over the SCA1B epochs inside [start, stop] of
    θ(t) = α0 B0(t) + α1 B1(t) + polynomial(t) (degree ``poly_degree`` in the window's normalised
    time: the slow attitude motion, gravity-gradient and gyroscopic torques, the long-period
    star-camera error), with B0, B1 the double integrals of the square wave and of its linear
    drift (:func:`square_wave_attitude_basis`; edges from the window timing, period known).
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
        Integrated body rate θ (rad, SRF; :func:`integrated_body_rate`); epochs with a non-finite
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


def parametric_model(prep: dict, sca_ds, recs, cfg: dict, lag_s: float = 0.0) -> dict:
    """ω̇ of every sub-manoeuvre from the SCA1B attitude alone (square-wave model), and its basis.

    Per window: :func:`fit_window_attitude` (SRF) on the SCA1B epochs shifted onto the ACC's time
    scale (SCA time - ``lag_s`` = ACC time); the model ω̇ is α0 s(t) + α1 s(t) (t - tc)/(T_w/2)
    inside the window and zero outside, rotated to AF. Parameter (window, SRF axis i, shape j) has
    the filtered AF ω̇ basis_f[w][:, j] R[i, :].

    Parameters
    ----------
    prep : dict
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
    t = prep["time"]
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
        basis_f.append(flt.filter_segments(B, prep["segments"], prep["sos"], fc["detrend"], prep["zero_phase"]))
        wd[lo:hi] += (B[lo:hi] @ f["amp"].T) @ R  # SRF ω̇ (n, 3) -> AF: v_AF = v_SRF R
    return {"omega_dot_af": wd, "basis_f": basis_f, "fits": fits, "R": R}


def sca_config(cfg: dict) -> dict:
    """The ``sca1b`` section, the schema's defaults for the keys it does not set.

    The defaults live in the config schema only (:func:`cmoffset.config.with_defaults`).

    Parameters
    ----------
    cfg : dict
        The configuration.

    Returns
    -------
    dict
        ``enabled``, ``method``, ``max_lag_s``, ``poly_degree``, ``min_correlation``, ...
    """
    return with_defaults(cfg, "sca1b")


def convention_check(prep: dict, wd_sca_f, var_sca_noise, recs, cfg: dict) -> dict:
    """Frames and signs checked on the data: the ACC angular channels against SCA1B.

    Over the windows' usable samples, per AF axis a: the in-band gain g_a = Σ x y / Σ y² (ACC ω̇ x
    over SCA1B ω̇ y, both band-passed alike; 1 when scales and signs agree) and the correlation ρ_a;
    and the lag maximising the cross-correlation summed over the axes (± ``sca1b.max_lag_s``; a
    sign error moves it by half a period, 6 s, to the limit).

    A correlation can only reach 0.9 where both series' in-band SNR allow it: with noise variances
    N_x (ACC: the filtered ω̇ outside the windows) and N_y (SCA1B: ``var_sca_noise`` per sample,
    or, when None, the same estimate from the SCA1B series outside the windows) and signal
    variances S = var - N, the expected correlation is ρ_exp = sqrt(S_x/(S_x+N_x) · S_y/(S_y+N_y)).
    The estimate scatters (Fisher z) by 1/sqrt(ν - 3), ν = 2 T (∫g²)² / ∫g⁴ the independent
    in-band values in T seconds (g the zero-phase power gain of the cascade). An axis is checked
    when z(ρ_exp) - 3/sqrt(ν - 3) > z(``sca1b.min_correlation``). An axis fails when its gain is
    below -0.5 while ρ differs from zero (|z(ρ)| > 3/sqrt(ν - 3)): nearer the -1 of a sign error
    than the 0 of an axis the SCA1B does not see. A checked axis also fails when ρ is below
    ``sca1b.min_correlation`` and nearer, in z, to an unrelated axis (ρ = 0: an axis error) than
    to ρ_exp (z(ρ) < z(ρ_exp) / 2). Both spare what is no convention error. The SCA1B ω̇ here is
    the parametric square-wave model, whose shape errors (turning field, gyroscopic terms) the
    noise-only ρ_exp leaves out: the harsh simulated mission gave ρ = 0.90 at ρ_exp = 0.95 on a
    consistent event. On a weak axis of a star-camera-only SCA1B, the ACC's angular
    misalignment (~0.5 mrad) leaks a strong roll in: ρ = -0.36 at ρ_exp = 0.13 with a gain of
    -0.03 on a consistent event.

    Parameters
    ----------
    prep : dict
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`): ``omega_dot_f`` (the ACC's
        band-passed ω̇, rad/s², AF), masks, segments, sos, fs.
    wd_sca_f : ndarray, shape (time, 3)
        SCA1B ω̇ (rad/s², AF) band-passed like the ACC's, on the ACC epochs.
    var_sca_noise : ndarray, shape (time, 3) or None
        Noise variance ((rad/s²)²) of ``wd_sca_f`` per sample, or None to estimate it outside
        the windows.
    recs : list of dict
        The windows (:func:`cmoffset.estimator.prepare.window_records`).
    cfg : dict
        The configuration (``sca1b``, ``estimate``, ``af_to_srf``).

    Returns
    -------
    dict
        ``mismatch`` (list of reasons naming the axis; empty when the conventions agree),
        ``per_axis`` (axis_af, axis_srf, gain, correlation, expected_correlation, checked),
        ``max_lag_s``, ``min_correlation``, and either ``lag_s`` (s), ``lag_at_limit`` and
        ``independent_values`` (ν), or ``note`` when fewer than 100 samples are usable.
    """
    sc = sca_config(cfg)
    ec = estimate_config(cfg)
    fs = prep["fs"]
    t = prep["time"]
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    used, _, _ = select_windows(prep, recs, cfg)
    sel = np.zeros(t.size, bool)
    for w, sl, valid in used:
        sel[sl] |= valid
    sel &= np.all(np.isfinite(wd_sca_f), axis=1) & np.all(np.isfinite(prep["omega_dot_f"]), axis=1)
    out = {"max_lag_s": float(sc["max_lag_s"]), "min_correlation": float(sc["min_correlation"]),
           "per_axis": [], "mismatch": []}
    if sel.sum() < 100:
        out["mismatch"] = []
        out["note"] = "too few samples for the convention check"
        return out
    x = prep["omega_dot_f"][sel]
    y = wd_sca_f[sel]
    max_lag = float(sc["max_lag_s"])
    lag = time_lag(x, y, fs, max_lag)
    out["lag_s"] = lag
    at_limit = abs(lag) >= max_lag - 1.0 / fs
    out["lag_at_limit"] = bool(at_limit)
    if at_limit:
        out["mismatch"].append(f"ACC/SCA1B angular cross-correlation peaks at the search limit "
                               f"({lag:+.1f} s of ±{max_lag:g} s): a sign or axis error")
    runs = noise_runs(prep, recs, float(ec["guard_s"]))
    xs = np.concatenate([prep["omega_dot_f"][r] for r in runs]) if runs else np.zeros((0, 3))
    N_x = np.nanvar(xs, axis=0) if xs.shape[0] > 100 else np.full(3, np.nan)
    if var_sca_noise is None:
        ys = np.concatenate([wd_sca_f[r] for r in runs]) if runs else np.zeros((0, 3))
        N_y = np.nanvar(ys, axis=0) if ys.shape[0] > 100 else np.full(3, np.nan)
    else:
        N_y = np.mean(np.asarray(var_sca_noise)[sel], axis=0)
    f = np.linspace(1e-4, fs / 2, 20000)
    g = np.real(flt.cascade_response(prep["sos"], f, fs, zero_phase=True))
    T = sel.sum() / fs
    nu = 2.0 * T * np.trapezoid(g**2, f) ** 2 / np.trapezoid(g**4, f)
    sd_z = 1.0 / np.sqrt(max(nu - 3.0, 1.0))
    out["independent_values"] = float(nu)
    z_min = np.arctanh(float(sc["min_correlation"]))
    for a in range(3):
        sxy = float(np.sum(x[:, a] * y[:, a]))
        sxx = float(np.sum(x[:, a] ** 2))
        syy = float(np.sum(y[:, a] ** 2))
        gain = sxy / syy if syy > 0 else float("nan")
        rho = sxy / np.sqrt(sxx * syy) if sxx > 0 and syy > 0 else float("nan")
        vx, vy = sxx / x.shape[0], syy / y.shape[0]
        Sx, Sy = max(vx - N_x[a], 0.0), max(vy - N_y[a], 0.0)
        rho_exp = float(np.sqrt(Sx / max(vx, 1e-300) * Sy / max(vy, 1e-300))) if np.isfinite(N_x[a] + N_y[a]) else float("nan")
        checked = bool(np.isfinite(rho_exp) and np.arctanh(min(rho_exp, 1 - 1e-12)) - 3 * sd_z > z_min)
        srf = "XYZ"[int(np.argmax(np.abs(R[:, a])))]
        rec = {"axis_af": AXES[a], "axis_srf": srf, "gain": gain, "correlation": rho,
               "expected_correlation": rho_exp, "checked": checked}
        out["per_axis"].append(rec)
        verdict = axis_convention_verdict(gain, rho, rho_exp, checked, sd_z, float(sc["min_correlation"]))
        if verdict:
            out["mismatch"].append(f"AF {AXES[a]} (SRF {srf}): {verdict}")
    return out


def axis_convention_verdict(gain: float, rho: float, rho_exp: float, checked: bool, sd_z: float,
                            min_correlation: float) -> str | None:
    """One AF axis of :func:`convention_check`: a sign or axis error, or none.

    A sign error: gain < -0.5 (nearer the -1 of a flipped axis than the 0 of an axis the SCA1B
    does not see) while ρ differs from zero (|z(ρ)| > 3 sd_z). An axis error, on a checked axis
    only: ρ below ``min_correlation`` and nearer, in Fisher z, to an unrelated axis (ρ = 0) than
    to the SNR's expectation (z(ρ) < z(ρ_exp) / 2).

    Parameters
    ----------
    gain : float
        In-band ACC/SCA1B angular gain Σxy/Σy².
    rho : float
        Their in-band correlation (NaN: none).
    rho_exp : float
        The correlation the two series' SNR allows (NaN: unknown).
    checked : bool
        Whether the SNR lets the axis reach ``min_correlation`` (see :func:`convention_check`).
    sd_z : float
        Standard deviation of the Fisher z of ρ, 1/sqrt(ν - 3).
    min_correlation : float
        ``sca1b.min_correlation``.

    Returns
    -------
    str or None
        The reason (without the axis name), or None when the axis shows no convention error.
    """
    z_rho = np.arctanh(max(min(rho, 1 - 1e-12), -1 + 1e-12)) if np.isfinite(rho) else -np.inf
    if np.isfinite(rho) and gain < -0.5 and abs(z_rho) > 3 * sd_z:
        return f"negative ACC/SCA1B angular gain {gain:.2f} (correlation {rho:.2f})"
    if checked and not rho >= min_correlation and z_rho < 0.5 * np.arctanh(min(rho_exp, 1 - 1e-12)):
        return (f"in-band ACC/SCA1B correlation {rho:.2f} < {min_correlation:g} (expected {rho_exp:.2f} "
                f"from the SNR), nearer an unrelated axis (0) than that")
    return None
