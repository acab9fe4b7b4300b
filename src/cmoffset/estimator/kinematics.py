"""Kinematics of the calibration manoeuvre: the design matrix of eq. 5 and the ω terms.

Layer 1 of the estimator (imports only numpy and :mod:`cmoffset.estimator.filters`' detrend): the linear
acceleration a manoeuvre causes at an offset d from the CoM is
``l = -ω̇ × d - ω × (ω × d) = A(ω, ω̇) d`` (eq. 5); the SCA1B body rates of eq. 6 are in
:mod:`cmoffset.attitude.quaternions`, which builds on the quaternion algebra there.
"""

from __future__ import annotations

import math

import numpy as np

from cmoffset.estimator import filters as flt

_PAIRS = {(0, 0): 0, (1, 1): 1, (2, 2): 2, (0, 1): 3, (0, 2): 4, (1, 2): 5}
#: names of the six products in the order of :func:`omega_products`
PRODUCTS = ("xx", "yy", "zz", "xy", "xz", "yz")
ORBITAL_RATE_RAD_S = 2 * math.pi / 5650.0  # ~ GRACE-FO at ~490 km


def angular_rate(omega_dot_filtered, fs_hz: float, detrend_kind: str = "linear") -> np.ndarray:
    """ω from the band-passed ω̇ (time, 3) of one contiguous segment.

    Trapezoidal running integral (relative error (π f Δt)²/3 ≈ 2e-4 at 83 mHz, 10 Hz), then
    detrended: the band-passed ω̇ has no power below ~30 mHz, so the integration constant
    and any drift are not part of the manoeuvre signal (ω zero-mean within the band). The
    ACC's ω̇ carries no orbital rate (``estimate.orbital_rate_srf_y_rad_s`` adds it).

    Parameters
    ----------
    omega_dot_filtered : array_like, (time, 3)
        Band-passed angular acceleration (rad/s²) of one contiguous segment.
    fs_hz : float
        Sampling rate (Hz).
    detrend_kind : {"linear", "constant", "none"}
        Trend removed after the integration.

    Returns
    -------
    numpy.ndarray, (time, 3)
        ω (rad/s).
    """
    wd = np.asarray(omega_dot_filtered, float)
    dt = 1.0 / fs_hz
    w = np.zeros_like(wd)
    if wd.shape[0] > 1:
        w[1:] = np.cumsum(0.5 * (wd[1:] + wd[:-1]) * dt, axis=0)
    return flt.detrend(w, detrend_kind, axis=0)


def omega_products(omega) -> np.ndarray:
    """The six products ω_i ω_j of eq. 5's centripetal term.

    Parameters
    ----------
    omega : array_like, (time, 3)
        Angular rate (rad/s).

    Returns
    -------
    numpy.ndarray, (time, 6)
        ω_i ω_j (rad²/s²) in the order xx, yy, zz, xy, xz, yz (:data:`PRODUCTS`).
    """
    w = np.asarray(omega, float)
    return np.column_stack([w[:, i] * w[:, j] for (i, j) in _PAIRS])


def design_matrix(omega, omega_dot, products=None) -> np.ndarray:
    """Design matrix A of eq. 5 per sample, (time, 3, 3), with l = A d = -ω̇×d - ω×(ω×d).

    ``omega``, ``omega_dot``: (time, 3) in one frame. ``products`` (time, 6; xx, yy, zz, xy,
    xz, yz) replaces ω_i ω_j when given — the band-passed products, so that the columns of A
    are the filtered regressors.

    Parameters
    ----------
    omega : array_like, (time, 3) or None
        Angular rate (rad/s); may be None when ``products`` is given.
    omega_dot : array_like, (time, 3)
        Angular acceleration (rad/s²), in the same frame.
    products : array_like, (time, 6), optional
        ω_i ω_j to use in place of those of ``omega``.

    Returns
    -------
    numpy.ndarray, (time, 3, 3)
        A (1/s²): l (m/s²) = A d (m) per sample.
    """
    wd = np.atleast_2d(np.asarray(omega_dot, float))
    W = omega_products(np.atleast_2d(omega)) if products is None else np.atleast_2d(np.asarray(products, float))
    xx, yy, zz, xy, xz, yz = (W[:, i] for i in range(6))
    dx, dy, dz = wd[:, 0], wd[:, 1], wd[:, 2]
    A = np.empty((wd.shape[0], 3, 3))
    A[:, 0, 0] = yy + zz
    A[:, 0, 1] = dz - xy
    A[:, 0, 2] = -(xz + dy)
    A[:, 1, 0] = -(xy + dz)
    A[:, 1, 1] = xx + zz
    A[:, 1, 2] = dx - yz
    A[:, 2, 0] = dy - xz
    A[:, 2, 1] = -(yz + dx)
    A[:, 2, 2] = xx + yy
    return A
