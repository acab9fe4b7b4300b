"""Quaternion algebra and body rates from SCA1B (paper section 2.2, eq. 6).

Convention (docs/formats.md): q = (w, x, y, z), Hamilton, scalar first; R(q) maps SRF vectors
to inertial ones, v_inertial = R(q) v_SRF, so the body rate in SRF follows from
[ω×] = R(q)ᵀ dR(q)/dt. Between two epochs the attitude increment (eq. 6) is
Q_1^0 = q(t0)* ∘ q(t1) (R(q1) = R(q0) R(Q_1^0)), its rotation vector Δθ, and ω = Δθ / Δt at
the mid-epoch. ω is interpolated (cubic spline) to any epochs and differentiated (the spline's
derivative) to ω̇ (:func:`rates_at`); the attitude angle integrated from the increments
(:func:`integrated_body_rate`) is what the parametric model fits; :func:`time_lag` aligns two
band-passed series by cross-correlation.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.interpolate import CubicSpline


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
