"""Rigid-body attitude dynamics of an Earth-pointing GRACE-FO satellite.

State: quaternion q (scalar first, Hamilton, inertial <- SRF: v_inertial = R(q) v_SRF) and
the body rate omega (SRF, rad/s, inertial rate including the orbital rate).

    q' = 1/2 q o (0, omega)
    I omega' + omega x I omega = tau_mtq + tau_gg + tau_pd + tau_thr         (Euler)

tau_mtq = m x B (MTQ dipole m, field B in SRF); tau_gg = 3 GM/r^5 r x I r (r in SRF);
tau_pd a weak proportional-derivative pointing control (MTQ fine control of the real
spacecraft), switched OFF inside sub-manoeuvres so that the commanded square wave alone
drives the motion there; tau_thr the attitude-thruster pulses.

Integration: the torques are piecewise smooth between the square-wave edges (the start
and end of each dipole ramp when the torquer rise time is finite), thruster pulse edges
and control switches; every smooth segment is integrated with an adaptive
8th-order Runge-Kutta scheme (scipy DOP853, rtol 1e-7) restarted at each discontinuity,
and the 10 Hz output is taken from the solver at the sample times (t_eval); the angular
acceleration at a sample is then the Euler right-hand side evaluated on the state there,
i.e. exactly the omega' of the integrated trajectory. This is both more accurate and
much faster in Python than a fixed-step 10 Hz RK4 (~1 s for a 5 h stretch).

The right-hand side is written component-wise so that one function serves the integrator
(Python floats) and the vectorised evaluation at the samples (numpy arrays).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from cmoffset.simulate.orbit import GM_EARTH_M3_S2, CircularOrbit
from cmoffset.simulate.rotations import (
    matrix_to_quat,
    quat_mul,
)

# --- the Earth-pointing reference attitude ---------------------------------------------------


@dataclass(frozen=True)
class PointingReference:
    """Earth-pointing reference attitude of the SRF along a circular orbit.

    X towards the other satellite (the chord, i.e. the flight direction pitched by half the
    separation angle), Z towards the Earth (nadir pitched by the same angle), Y = Z x X.

    x_sign = +1: X along the flight direction (trailing satellite) -> Y = -orbit normal and
    the frame rotates at the orbital rate n about SRF -Y, omega_ref = (0, -n, 0).
    x_sign = -1: X against the flight direction (leading satellite) -> omega_ref = (0, +n, 0).

    Parameters
    ----------
    orbit : CircularOrbit
        The orbit (its plane at t0 and argument of latitude).
    x_sign : int, optional
        +1 (X along the flight direction) or -1 (against it); default 1.
    half_separation_rad : float, optional
        Half the angle between the two satellites seen from the Earth's centre, rad;
        default 0.016 (220 km / 6868 km / 2).
    """

    orbit: CircularOrbit
    x_sign: int = 1
    half_separation_rad: float = 0.016   # 220 km / 6868 km / 2

    @property
    def y_rate_sign(self) -> float:
        """Sign s of the reference rate about SRF Y: omega_ref = (0, s n, 0), s = -x_sign."""
        return -float(self.x_sign)

    def u_prime(self, t):
        """Argument of latitude of the chord direction, u' = u(t) + x_sign * half_separation.

        Parameters
        ----------
        t : array_like
            Time(s), GPS seconds past J2000.

        Returns
        -------
        u_prime : ndarray
            Angle, rad, same shape as ``t``.
        """
        return self.orbit.argument_of_latitude(t) + self.x_sign * self.half_separation_rad

    def q_base(self) -> np.ndarray:
        """The reference attitude at u' = 0 (inertial <- SRF).

        At u' = 0 the flight direction is Q and nadir is -P (see `CircularOrbit.plane_vectors`):
        X = x_sign Q, Z = -P, Y = Z x X.

        Returns
        -------
        q_base : ndarray, shape (4,)
            Unit quaternion, scalar first, with v_inertial = R(q_base) v_SRF.
        """
        P, Q, h = self.orbit.plane_vectors()
        X = self.x_sign * Q            # flight direction at u' = 0 is Q
        Z = -P                          # nadir at u' = 0
        Y = np.cross(Z, X)
        return matrix_to_quat(np.column_stack([X, Y, Z]))

    def quaternion(self, t) -> np.ndarray:
        """Reference attitude q_ref(t) = q_base o rot(SRF Y, y_rate_sign * u'(t)).

        Parameters
        ----------
        t : array_like
            Time(s), GPS seconds past J2000.

        Returns
        -------
        q_ref : ndarray, shape (..., 4)
            Unit quaternion(s), scalar first, inertial <- SRF (v_inertial = R(q_ref) v_SRF);
            leading shape that of ``t``.
        """
        up = self.u_prime(t)
        s = self.y_rate_sign
        rot = np.stack([np.cos(up / 2), np.zeros_like(up), s * np.sin(up / 2), np.zeros_like(up)], axis=-1)
        return quat_mul(self.q_base(), rot)


# --- the right-hand side ------------------------------------------------------------------


@dataclass
class DynamicsContext:
    """Everything the right-hand side `body_dynamics` needs, as plain floats/arrays.

    ``__post_init__`` flattens the inertia and its inverse to Python lists, derives the
    pointing-control gains per SRF axis (kp = I_ii wn^2, kd = 2 zeta I_ii wn with
    wn = 2 pi / pd_period_s) and copies the orbit and reference constants, so that the
    scalar right-hand side runs on Python floats (fast in the integrator).

    Parameters
    ----------
    inertia : ndarray, shape (3, 3)
        Inertia tensor about the centre of mass, kg m^2, in SRF.
    reference : PointingReference
        The reference attitude the pointing control holds (and its orbit).
    field_t0 : float
        Time of the first sample of ``field_eci_nT``, GPS seconds past J2000.
    field_dt : float
        Spacing of the field grid, s (uniform; 1 s in the simulator).
    field_eci_nT : ndarray, shape (N, 3)
        Geomagnetic field along the orbit on that grid, in ECI, nT.
    pd_period_s : float, optional
        Natural period of the proportional-derivative pointing control, s; default 600.
    pd_damping : float, optional
        Damping ratio of the control; default 0.7.
    _cache : dict, optional
        A scratch dictionary (not read by this module); default empty.
    """

    inertia: np.ndarray                 # 3x3 kg m^2 (SRF)
    reference: PointingReference
    field_t0: float                     # grid of the inertial field, uniform 1 s
    field_dt: float
    field_eci_nT: np.ndarray            # (N, 3)
    pd_period_s: float = 600.0
    pd_damping: float = 0.7
    _cache: dict = field(default_factory=dict)

    def __post_init__(self):
        I = np.asarray(self.inertia, dtype=float)
        self.I = [float(v) for v in I.ravel()]
        self.Iinv = [float(v) for v in np.linalg.inv(I).ravel()]
        wn = 2 * np.pi / self.pd_period_s
        self.kp = [float(I[i, i] * wn**2) for i in range(3)]
        self.kd = [float(2 * self.pd_damping * I[i, i] * wn) for i in range(3)]
        o = self.reference.orbit
        self.n = o.mean_motion_rad_s
        self.a = o.a_m
        self.u0 = o.u0_rad
        self.t0 = o.t0_gps
        P, Q, _ = o.plane_vectors()
        self.P = [float(v) for v in P]
        self.Q = [float(v) for v in Q]
        self.qb = [float(v) for v in self.reference.q_base()]
        self.xs = float(self.reference.x_sign)
        self.hs = float(self.reference.half_separation_rad)
        self.ys = self.reference.y_rate_sign
        self.gm_a3 = GM_EARTH_M3_S2 / self.a**3
        self.fx = self.field_eci_nT[:, 0].tolist()
        self.fy = self.field_eci_nT[:, 1].tolist()
        self.fz = self.field_eci_nT[:, 2].tolist()
        self.fxa, self.fya, self.fza = (np.asarray(self.field_eci_nT[:, i]) for i in range(3))

    def field_inertial_T(self, t):
        """Geomagnetic field in ECI at time(s) t, by linear interpolation on the field grid.

        Outside the grid the first or last interval is extended linearly.

        Parameters
        ----------
        t : float or ndarray
            Time(s), GPS seconds past J2000. A scalar takes a pure-Python path (for the
            integrator).

        Returns
        -------
        bx, by, bz : tuple of 3 floats or 3 ndarrays
            ECI components of the field, T (tesla), each of the shape of ``t``.
        """
        x = (t - self.field_t0) / self.field_dt
        if np.ndim(t) == 0:
            k = int(x)
            k = min(max(k, 0), len(self.fx) - 2)
            f = x - k
            return ((self.fx[k] + f * (self.fx[k + 1] - self.fx[k])) * 1e-9,
                    (self.fy[k] + f * (self.fy[k + 1] - self.fy[k])) * 1e-9,
                    (self.fz[k] + f * (self.fz[k + 1] - self.fz[k])) * 1e-9)
        k = np.clip(np.floor(x).astype(int), 0, len(self.fx) - 2)
        f = x - k
        return tuple((a[k] + f * (a[k + 1] - a[k])) * 1e-9 for a in (self.fxa, self.fya, self.fza))


def _sign_scalar(x: float) -> float:
    return 1.0 if x >= 0 else -1.0


def body_dynamics(t, q0, q1, q2, q3, wx, wy, wz, ctx: DynamicsContext, m, tau_thr, pd_on,
                  want_terms: bool = False):
    """Euler's equations and the quaternion kinematics, component-wise.

        q' = 1/2 q o (0, omega)
        I omega' = tau_mtq + tau_gg + tau_pd + tau_thr - omega x I omega

    with tau_mtq = m x B (field B rotated to SRF), tau_gg = 3 GM/r^5 r x I r (r the
    geocentric position in SRF, |r| = a), tau_pd = -pd_on (kp 2 sgn(e0) e + kd (omega -
    omega_ref)) for the error quaternion e = q_ref* o q, and tau_thr the thruster torque.
    Written on scalars so that one function serves the integrator (Python floats, ``math``)
    and the vectorised evaluation at the samples (numpy arrays).

    Parameters
    ----------
    t : float or ndarray
        Time(s), GPS seconds past J2000. A Python float selects the scalar path.
    q0, q1, q2, q3 : float or ndarray
        Attitude quaternion, scalar first, inertial <- SRF (normalised internally for the
        rotation; the kinematics use it as given).
    wx, wy, wz : float or ndarray
        Body rate w.r.t. inertial space, in SRF, rad/s.
    ctx : DynamicsContext
        Inertia, field, orbit, reference and control gains.
    m : tuple of 3 floats or ndarrays
        MTQ dipole in SRF, A m^2.
    tau_thr : tuple of 3 floats or ndarrays
        Thruster torque in SRF, N m.
    pd_on : float or ndarray
        1 where the pointing control acts, 0 inside sub-manoeuvres.
    want_terms : bool, optional
        Also return the individual terms; default False.

    Returns
    -------
    derivative : tuple of 7 floats or ndarrays
        (dq0, dq1, dq2, dq3, dwx, dwy, dwz): the quaternion rate (1/s) and the angular
        acceleration omega' in SRF (rad/s^2).
    terms : dict
        Only if ``want_terms``: 3-tuples of SRF components, ``tau_mtq``, ``tau_gg``,
        ``tau_pd`` (N m), ``gyro`` (omega x I omega, N m), ``b_srf_T`` (field, T),
        ``r_srf_m`` (geocentric position, m) and ``att_err_rad`` (attitude error w.r.t. the
        reference, rad).
    """
    if isinstance(t, float):   # the integrator: Python floats, math is ~10x faster than numpy
        sqrt, cos, sin = math.sqrt, math.cos, math.sin
        sign = _sign_scalar
    else:
        sqrt, cos, sin, sign = np.sqrt, np.cos, np.sin, np.sign
    nrm = 1.0 / sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    w_, x_, y_, z_ = q0 * nrm, q1 * nrm, q2 * nrm, q3 * nrm
    # R(q) (inertial <- body)
    r00 = 1 - 2 * (y_ * y_ + z_ * z_); r01 = 2 * (x_ * y_ - w_ * z_); r02 = 2 * (x_ * z_ + w_ * y_)
    r10 = 2 * (x_ * y_ + w_ * z_); r11 = 1 - 2 * (x_ * x_ + z_ * z_); r12 = 2 * (y_ * z_ - w_ * x_)
    r20 = 2 * (x_ * z_ - w_ * y_); r21 = 2 * (y_ * z_ + w_ * x_); r22 = 1 - 2 * (x_ * x_ + y_ * y_)
    # position (inertial) and in the body: r_b = R^T r_i
    u = ctx.u0 + ctx.n * (t - ctx.t0)
    cu, su = cos(u), sin(u)
    P, Q = ctx.P, ctx.Q
    ri0 = ctx.a * (cu * P[0] + su * Q[0]); ri1 = ctx.a * (cu * P[1] + su * Q[1]); ri2 = ctx.a * (cu * P[2] + su * Q[2])
    rb0 = r00 * ri0 + r10 * ri1 + r20 * ri2
    rb1 = r01 * ri0 + r11 * ri1 + r21 * ri2
    rb2 = r02 * ri0 + r12 * ri1 + r22 * ri2
    # field in the body
    bi0, bi1, bi2 = ctx.field_inertial_T(t)
    bb0 = r00 * bi0 + r10 * bi1 + r20 * bi2
    bb1 = r01 * bi0 + r11 * bi1 + r21 * bi2
    bb2 = r02 * bi0 + r12 * bi1 + r22 * bi2
    I = ctx.I
    # MTQ torque m x B
    m0, m1, m2 = m
    tm0 = m1 * bb2 - m2 * bb1; tm1 = m2 * bb0 - m0 * bb2; tm2 = m0 * bb1 - m1 * bb0
    # gravity gradient 3 GM/r^5 (r x I r) with |r| = a
    ir0 = I[0] * rb0 + I[1] * rb1 + I[2] * rb2
    ir1 = I[3] * rb0 + I[4] * rb1 + I[5] * rb2
    ir2 = I[6] * rb0 + I[7] * rb1 + I[8] * rb2
    g = 3.0 * ctx.gm_a3 / (ctx.a * ctx.a)
    tg0 = g * (rb1 * ir2 - rb2 * ir1); tg1 = g * (rb2 * ir0 - rb0 * ir2); tg2 = g * (rb0 * ir1 - rb1 * ir0)
    # pointing control about the reference: q_err = q_ref^* o q
    up = u + ctx.xs * ctx.hs
    ch, sh = cos(up / 2), ctx.ys * sin(up / 2)
    b0, b1, b2, b3 = ctx.qb
    # q_ref = q_base o (ch, 0, sh, 0)
    f0 = b0 * ch - b2 * sh; f1 = b1 * ch - b3 * sh; f2 = b0 * sh + b2 * ch; f3 = b1 * sh + b3 * ch
    # q_err = conj(q_ref) o q
    e0 = f0 * w_ + f1 * x_ + f2 * y_ + f3 * z_
    e1 = f0 * x_ - f1 * w_ - f2 * z_ + f3 * y_
    e2 = f0 * y_ + f1 * z_ - f2 * w_ - f3 * x_
    e3 = f0 * z_ - f1 * y_ + f2 * x_ - f3 * w_
    sg = 2.0 * sign(e0)
    wy_ref = ctx.ys * ctx.n
    tp0 = -pd_on * (ctx.kp[0] * sg * e1 + ctx.kd[0] * wx)
    tp1 = -pd_on * (ctx.kp[1] * sg * e2 + ctx.kd[1] * (wy - wy_ref))
    tp2 = -pd_on * (ctx.kp[2] * sg * e3 + ctx.kd[2] * wz)
    # gyroscopic term omega x I omega
    iw0 = I[0] * wx + I[1] * wy + I[2] * wz
    iw1 = I[3] * wx + I[4] * wy + I[5] * wz
    iw2 = I[6] * wx + I[7] * wy + I[8] * wz
    gy0 = wy * iw2 - wz * iw1; gy1 = wz * iw0 - wx * iw2; gy2 = wx * iw1 - wy * iw0
    T0 = tm0 + tg0 + tp0 + tau_thr[0] - gy0
    T1 = tm1 + tg1 + tp1 + tau_thr[1] - gy1
    T2 = tm2 + tg2 + tp2 + tau_thr[2] - gy2
    Ii = ctx.Iinv
    dw0 = Ii[0] * T0 + Ii[1] * T1 + Ii[2] * T2
    dw1 = Ii[3] * T0 + Ii[4] * T1 + Ii[5] * T2
    dw2 = Ii[6] * T0 + Ii[7] * T1 + Ii[8] * T2
    # q' = 1/2 q o (0, w)
    dq0 = 0.5 * (-q1 * wx - q2 * wy - q3 * wz)
    dq1 = 0.5 * (q0 * wx + q2 * wz - q3 * wy)
    dq2 = 0.5 * (q0 * wy - q1 * wz + q3 * wx)
    dq3 = 0.5 * (q0 * wz + q1 * wy - q2 * wx)
    out = (dq0, dq1, dq2, dq3, dw0, dw1, dw2)
    if not want_terms:
        return out
    terms = {
        "tau_mtq": (tm0, tm1, tm2), "tau_gg": (tg0, tg1, tg2), "tau_pd": (tp0, tp1, tp2),
        "gyro": (gy0, gy1, gy2), "b_srf_T": (bb0, bb1, bb2), "r_srf_m": (rb0, rb1, rb2),
        "att_err_rad": (sg * e1, sg * e2, sg * e3),
    }
    return out, terms


# --- piecewise integration ------------------------------------------------------------------


def integrate_attitude(ctx: DynamicsContext, t_samples: np.ndarray, y0: np.ndarray,
                       breakpoints: np.ndarray, drivers) -> np.ndarray:
    """Integrate the attitude over t_samples[0] .. t_samples[-1], restarting at every breakpoint.

    Each smooth segment between breakpoints is integrated with scipy's DOP853 (rtol 1e-7,
    atol 1e-10 on q and 1e-12 rad/s on omega; against rtol 1e-9 this changes the simulated
    linear accelerations by < 2e-16 m/s² and the angular ones by < 2e-12 rad/s², 10^4 times
    below the instrument noise, for a third less CPU) and the output is taken at the samples inside
    it; the quaternion is renormalised at each restart.

    Parameters
    ----------
    ctx : DynamicsContext
        The right-hand side's context (see `body_dynamics`).
    t_samples : ndarray, shape (N,)
        Output times, GPS seconds past J2000, increasing (10 Hz in the simulator).
    y0 : ndarray, shape (7,)
        State at t_samples[0]: quaternion (scalar first, inertial <- SRF) and body rate
        (SRF, rad/s).
    breakpoints : ndarray
        Times where the drive has a kink or jump, s; those outside the open interval
        (t_samples[0], t_samples[-1]) are ignored. Every kink of the drive must be a
        breakpoint, so that the right-hand side is smooth within each segment.
    drivers : callable
        ``drivers(a, b) -> (m_a (3,), dm_dt (3,), tau_thr (3,), pd_on float)``: the drive
        of the segment [a, b]. The MTQ dipole is linear in time within it,
        m(t) = m_a + dm_dt (t - a) (A m^2, constant between square-wave edges, a ramp across
        an edge of finite rise time, see `event.dipole_srf`); thruster torque (N m) and
        control switch are constant. A first-order (coil) response adds two more items,
        ``(..., m_exp (3,), tau_s float)``: m(t) = m_a + dm_dt (t - a) + m_exp exp(-(t - a) / tau_s).

    Returns
    -------
    Y : ndarray, shape (N, 7)
        The state at the samples (right-continuous at breakpoints).

    Raises
    ------
    RuntimeError
        If the solver fails on a segment.
    """
    t_samples = np.asarray(t_samples, dtype=float)
    t_end = float(t_samples[-1])
    bps = np.unique(np.concatenate([[t_samples[0]], breakpoints[(breakpoints > t_samples[0]) & (breakpoints < t_end)], [t_end]]))
    Y = np.empty((t_samples.size, 7))
    y = np.asarray(y0, dtype=float).copy()
    idx = np.searchsorted(t_samples, bps, side="left")
    for a, b, i0, i1 in zip(bps[:-1], bps[1:], idx[:-1], idx[1:]):
        if b - a < 1e-9:
            continue
        drive = drivers(float(a), float(b))
        m_a, dm, tau, pd = drive[:4]
        m_a = tuple(float(v) for v in m_a)
        dm = tuple(float(v) for v in dm)
        tau = tuple(float(v) for v in tau)
        pd = float(pd)
        m_exp = tuple(float(v) for v in drive[4]) if len(drive) > 4 else (0.0, 0.0, 0.0)
        if any(m_exp):
            tau_s = float(drive[5])

            def rhs(t, s, m_a=m_a, dm=dm, m_exp=m_exp, tau_s=tau_s, tau=tau, pd=pd, a=float(a)):
                dt = t - a
                x = np.exp(-dt / tau_s)
                m = tuple(m_a[i] + dm[i] * dt + m_exp[i] * x for i in range(3))
                return body_dynamics(t, *s.tolist(), ctx, m, tau, pd)
        elif any(dm):
            def rhs(t, s, m_a=m_a, dm=dm, tau=tau, pd=pd, a=float(a)):
                dt = t - a
                m = (m_a[0] + dm[0] * dt, m_a[1] + dm[1] * dt, m_a[2] + dm[2] * dt)
                return body_dynamics(t, *s.tolist(), ctx, m, tau, pd)
        else:
            def rhs(t, s, m=m_a, tau=tau, pd=pd):
                return body_dynamics(t, *s.tolist(), ctx, m, tau, pd)

        te = np.concatenate([t_samples[i0:i1], [b]])
        sol = solve_ivp(rhs, (a, b), y, method="DOP853", t_eval=te, rtol=1e-7,
                        atol=np.array([1e-10] * 4 + [1e-12] * 3))
        if not sol.success:  # pragma: no cover - the system is smooth within a segment
            raise RuntimeError(f"attitude integration failed on [{a}, {b}]: {sol.message}")
        Y[i0:i1] = sol.y[:, :-1].T
        y = sol.y[:, -1].copy()
        y[:4] /= np.linalg.norm(y[:4])
    last = t_samples.size - 1
    if idx[-1] <= last:  # the final sample itself
        Y[last] = y
    return Y
