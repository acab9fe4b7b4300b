"""Quaternions -> body rates (paper eq. 6), convention v_inertial = R(q) v_SRF."""

import numpy as np
import xarray as xr

from cmoffset.attitude.quaternions import (
    body_rate,
    quat_multiply,
    quat_to_matrix,
    rates_at,
    rotation_vector,
    time_lag,
)


def _exp(theta):
    """Quaternion of the rotation vector theta (..., 3)."""
    a = np.linalg.norm(theta, axis=-1, keepdims=True)
    k = np.where(a > 0, np.sin(a / 2) / np.where(a > 0, a, 1), 0.5)
    return np.concatenate([np.cos(a / 2), theta * k], axis=-1)


def test_hamilton_product_matches_matrix_product():
    rng = np.random.default_rng(0)
    p = rng.standard_normal(4); p /= np.linalg.norm(p)
    q = rng.standard_normal(4); q /= np.linalg.norm(q)
    assert np.allclose(quat_to_matrix(quat_multiply(p, q)), quat_to_matrix(p) @ quat_to_matrix(q), atol=1e-14)
    th = np.array([0.1, -0.2, 0.05])
    assert np.allclose(rotation_vector(_exp(th)), th, atol=1e-14)


def test_body_rate_is_R_transpose_dR_dt():
    # q(t) = q0 ∘ exp(w t): R(t) = R0 R(w t) so [w×] = Rᵀ dR/dt with w the SRF body rate
    w = np.array([1e-3, -2e-3, 5e-4])
    q0 = _exp(np.array([0.3, 0.2, -0.1]))
    t = np.arange(0.0, 20.0, 1.0)
    q = quat_multiply(q0, _exp(w * t[:, None]))
    tm, om = body_rate(t, q)
    assert np.allclose(om, w, rtol=1e-10, atol=0)
    R = quat_to_matrix(q)
    dR = (R[2:] - R[:-2]) / 2.0
    W = np.einsum("kji,kjl->kil", R[1:-1], dR)  # Rᵀ dR/dt
    # a central difference over ±1 s of R(w t) gives [w×] sin(|w|)/|w| exactly (about a fixed
    # axis): relative |w|²/6 = 8.8e-7 below w, the rest is rounding
    a = np.linalg.norm(w)
    assert np.allclose([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], (w * np.sin(a) / a)[:, None], rtol=1e-10, atol=0)


def test_rates_at_10hz_square_wave_manoeuvre_and_time_lag():
    # ω̇ a smooth 83 mHz sine about SRF X; 1 Hz quaternions; rates at 10 Hz
    a, f = 1e-5, 1 / 12.0
    t = np.arange(0.0, 600.0, 1.0)
    theta = np.zeros((t.size, 3))
    theta[:, 0] = -a / (2 * np.pi * f) ** 2 * np.sin(2 * np.pi * f * t)
    q = _exp(theta)
    ds = xr.Dataset({"quat": (("time", "q"), q)}, coords={"time": t, "q": ["w", "x", "y", "z"]})
    t10 = np.arange(100.0, 500.0, 0.1)
    om, omd = rates_at(t10, ds)
    truth = a * np.sin(2 * np.pi * f * t10)  # ω̇_x = a sin
    # 1 Hz sampling of an 83 mHz signal: a 1 s central difference scales the sine by
    # sinc = sin(π f)/(π f) (1 - sinc ~ (π f)²/6 = 1.1 %); the cubic spline to 10 Hz adds at most
    # 5/384 h⁴ max|f⁗| = 5/384 (2π f)⁴ of the amplitude (0.1 %)
    bound = (1 - np.sin(np.pi * f) / (np.pi * f)) + 5 / 384 * (2 * np.pi * f) ** 4
    assert np.max(np.abs(omd[:, 0] - truth)) <= bound * a
    assert np.max(np.abs(omd[:, 1:])) < 1e-9 * a  # rotation about x only: rounding
    # 7 samples at 10 Hz; parabolic sub-sample refinement to a tenth of a sample
    lag = time_lag(truth, np.roll(truth, 7), 10.0, max_lag_s=5.0)
    assert abs(lag - 0.7) < 0.01


def test_amplitude_gls_is_unbiased_and_its_covariance_honest():
    """The per-window amplitude GLS (cmoffset.attitude.eiv.amplitude_gls) in its own model: c_j = d × a_j + ε,
    y_j = a_j + δ, with star-camera-like attitude-amplitude noise (2.6e-7 rad/s² about SRF X, Y, 7.6e-7
    about Z: 12/12/35 µrad over a 180 s window) and a weak yaw/pitch amplitude (SNR ~ 2-40 per window)."""
    from cmoffset.attitude.eiv import amplitude_gls

    rng = np.random.default_rng(3)
    d = np.array([-99e-6, 45e-6, 97e-6])  # AF
    A, Cs, Es = [], [], []
    for ax in (2, 0, 2, 0, 1, 0, 1):  # roll, pitch, roll, pitch, yaw, pitch, yaw (AF axes)
        a = rng.normal(0.0, 2e-7, (3, 2))
        a[ax, 0] = rng.uniform(1.5e-6, 1.2e-5) * rng.choice([-1, 1])
        a[ax, 1] = 0.1 * a[ax, 0]
        A.append(a)
        Cs.append(np.diag(np.kron(np.array([2.6e-7, 7.6e-7, 2.6e-7]), [1.0, 1.7]) ** 2))  # AF x, y, z = SRF Y, Z, X
        Es.append(np.diag(np.kron([1e-10, 1e-11, 1e-11], [1.0, 1.7]) ** 2))
    n_mc = 400
    err, sig = [], []
    for _ in range(n_mc):
        obs = []
        for a, C, E in zip(A, Cs, Es):
            y = a + rng.multivariate_normal(np.zeros(6), C).reshape(3, 2)
            c = np.column_stack([np.cross(d, a[:, j]) for j in range(2)])
            obs.append({"c": c + rng.multivariate_normal(np.zeros(6), E).reshape(3, 2), "E": E, "y": y, "C": C})
        dh, cov, _ = amplitude_gls(obs, np.arange(3), 0.9 * d)
        err.append(dh - d)
        sig.append(np.sqrt(np.diag(cov)))
    err, sig = np.array(err), np.array(sig)
    sd = err.std(axis=0, ddof=1)
    # unbiased: the mean of n_mc errors within 3 of its standard error
    assert np.all(np.abs(err.mean(axis=0)) < 3 * sd / np.sqrt(n_mc))
    # honest: the sample sd of n_mc values scatters by 1/sqrt(2 (n_mc - 1)) (3.5 %): 3 of it
    assert np.all(np.abs(sig.mean(axis=0) / sd - 1.0) < 3 / np.sqrt(2 * (n_mc - 1)))
