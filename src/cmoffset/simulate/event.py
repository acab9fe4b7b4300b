"""One simulated CoM-calibration event assembled: field, torquers, dynamics and instruments.

Its specification is :mod:`cmoffset.simulate.spec` (:class:`EventSpec`), where and when it happens
:mod:`cmoffset.simulate.plan`.

`simulate_event(spec, rng) -> (acc_ds, sca_ds, truth)`:
- acc_ds: like `cmoffset.io.read_acc1a` output (AF, 10 Hz, lin_acc [m/s^2], ang_acc [rad/s^2]);
- sca_ds: like `cmoffset.io.read_sca1b` output (1 Hz quaternion inertial <- SRF, scalar
  first, sign-continuous; the sign flips of real files are added by the mission writer);
- truth: the true CoM offset, the sub-manoeuvre windows, thruster pulses, gaps, instrument
  parameters, and (spec.keep_signals) the noise-free signals for tests.

Conventions (docs/frames.md): d = CoM relative to the proof mass; the
accelerometer measures a = -w' x d - w x (w x d) + T d + a_ng + a_thr (paper eq. 1-2).
SRF X points to the other satellite: along the flight direction for the trailing satellite
(default, x_direction="flight"), so the body rotates at the orbital rate about SRF -Y;
x_direction="anti-flight" (leading satellite) turns the rate to SRF +Y.

Manoeuvres (paper section 1.1, Table 1): MTQ square-wave dipole +-27.5 A m^2, period 12 s,
180 s per sub-manoeuvre; 2 high-latitude roll, 2 high-latitude pitch, 1 low-latitude pitch,
2 low-latitude yaw. At high latitude B is mostly radial (SRF Z): roll with m along SRF Y
(tau_x = m_y B_z), pitch with m along SRF X (tau_y = -m_x B_z). At low latitude B is mostly
horizontal north, i.e. along +-X for a polar orbit: pitch with m along SRF Z
(tau_y = m_z B_x), yaw with m along SRF Y (tau_z = -m_y B_x). The full m x B is applied, so
the cross-coupling from the other field components is there.

What real data hold, as EventSpec options (defaults: the compact, gentle event):
- span_h: the seven sub-manoeuvres spread over 8-12 h as in paper Table 1 (plan_windows);
- mtq_rise_s: the dipole follows each switch as a linear ramp of this duration
  (dipole_srf); the rigid-body integration restarts at both ends of every ramp;
- mtq_tau_s: the dipole follows each switch as the current of a coil, a first-order
  response of this time constant (dipole_srf; GRACE-FO-like torquers: 0.1-0.2 s);
- Earth's shadow: conical model with penumbra (orbit.sunlight_fraction, ~10-20 s
  transitions), every entry/exit recorded in truth["shadow_transitions"] with its distance to
  the nearest window and its SRP change; eclipse_near_window makes the plan prefer window
  times with a transition inside or within eclipse_near_window_s;
- sca_mode "star_camera": SCA1B with the star cameras' white noise only (no gyro fusion);
- coupling_m_s2_per_Am2: a torquer-locked signal C m(t) (SRF) in the linear channels;
- yaw_roll_led: low-latitude yaws where the Y coil's roll torque leads the response (m x B,
  I_xx several times smaller than I_zz): the log and the torquer say yaw, the ACC shows roll;
- weak_yaw_dipole_scale: the last yaw commanded at a fraction of the dipole, a manoeuvre the log
  names and MAG1B shows (its currents scale with it) but the ACC barely does;
- lin_scale_af / ang_scale_af / ang_misalign_af_rad: the ACC's constant instrument errors
  (a mission sets them once for all its events): lin = (1 + s_lin) a_AF + b,
  ang = diag(1 + s_ang) R(theta) w'_AF + b (angular_gain_matrix).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np
import xarray as xr

from cmoffset.timeutil import utc_day
from cmoffset.simulate import instruments as ins
from cmoffset.simulate.dynamics import DynamicsContext, body_dynamics, integrate_attitude
from cmoffset.simulate.orbit import (
    GM_EARTH_M3_S2,
    geocentric_lat_lon_deg,
    sun_direction_eci,
    sunlight_fraction,
)
from cmoffset.simulate.rotations import (
    quat_mul,
    quat_to_matrix,
    rotation_vector_matrix,
    small_rotation_quat,
    srf_axis_in_af,
    vector_srf_to_af,
)

log = logging.getLogger(__name__)

from cmoffset.simulate.spec import AXIS_INDEX, EventSpec, validate_spec
from cmoffset.simulate.plan import Plan, field_1s, plan_event, plan_thruster_pulses, shadow_transitions_near_windows


def dipole_srf(t, windows, dipole_Am2: float, period_s: float, rise_s: float = 0.0,
               tau_s: float = 0.0) -> np.ndarray:
    """MTQ dipole in SRF at times t: the square wave inside the windows, zero outside.

    The command switches at the edges e_k = start + k T/2 (k = 0 .. n, e_n = stop, zero
    after it). The dipole follows each switch either as a linear ramp over rise_s (a
    current-regulated driver), m(t) = c_{k-1} + (c_k - c_{k-1}) min(1, (t - e_k) / rise_s)
    for e_k <= t < e_{k+1} (c_k the commanded level, c_{-1} = c_n = 0), or, with tau_s > 0, as
    the current of a coil driven by a voltage step (an inductive, first-order response),
    m(t) = c_k + (m(e_k) - c_k) exp(-(t - e_k) / tau_s), m continuous at every edge and
    decaying to zero after the stop. rise_s = tau_s = 0 gives the ideal square wave.

    Parameters
    ----------
    t : array_like
        Time(s), GPS seconds past J2000 (a scalar is treated as shape (1,)).
    windows : list of dict
        Windows as returned by `plan_windows` (``start``, ``stop``, ``m_axis_srf``,
        ``m_first_sign``; optional ``dipole_scale``, the window's fraction of ``dipole_Am2``,
        default 1).
    dipole_Am2 : float
        Amplitude of the square wave, A m^2.
    period_s : float
        Period T of the square wave, s.
    rise_s : float, optional
        Duration of the linear ramp at each switch, s; default 0.
    tau_s : float, optional
        Time constant of the first-order (L/R) response, s; default 0 (none). Not together
        with ``rise_s``.

    Returns
    -------
    m : ndarray, shape (n, 3)
        Dipole, A m^2, SRF.

    Raises
    ------
    ValueError
        If both ``rise_s`` and ``tau_s`` are positive.
    """
    if rise_s > 0 and tau_s > 0:
        raise ValueError(f"dipole_srf: rise_s={rise_s!r} and tau_s={tau_s!r} (expected at most one of them > 0)")
    t = np.atleast_1d(np.asarray(t, dtype=float))
    m = np.zeros(t.shape + (3,))
    half = period_s / 2
    tail = rise_s if tau_s <= 0 else 50.0 * tau_s   # exp(-50): the coil current has decayed
    for w in windows:
        n_half = int(round((w["stop"] - w["start"]) / half))
        inside = (t >= w["start"]) & (t < w["stop"] + tail)
        tt = t[inside]
        k = np.clip(np.floor((tt - w["start"]) / half), 0, n_half).astype(int)
        level = np.where(k >= n_half, 0.0, w["m_first_sign"] * np.where(k % 2 == 0, 1.0, -1.0))
        prev = np.where(k == 0, 0.0, w["m_first_sign"] * np.where(k % 2 == 0, -1.0, 1.0))
        since = tt - (w["start"] + k * half)
        if tau_s > 0:
            # the value at each edge, m(e_k) = c_{k-1} + (m(e_{k-1}) - c_{k-1}) exp(-T / (2 tau))
            lv = w["m_first_sign"] * np.where(np.arange(n_half + 1) % 2 == 0, 1.0, -1.0)
            lv[n_half] = 0.0
            at_edge = np.zeros(n_half + 1)
            decay = np.exp(-half / tau_s)
            for j in range(1, n_half + 1):
                at_edge[j] = lv[j - 1] + (at_edge[j - 1] - lv[j - 1]) * decay
            unit = level + (at_edge[k] - level) * np.exp(-since / tau_s)
        elif rise_s > 0:
            unit = prev + (level - prev) * np.clip(since / rise_s, 0.0, 1.0)
        else:
            unit = level
        m[inside, AXIS_INDEX[w["m_axis_srf"]]] = dipole_Am2 * w.get("dipole_scale", 1.0) * unit
    return m


def dipole_edges(windows, period_s: float, rise_s: float = 0.0) -> np.ndarray:
    """Times where the dipole of `dipole_srf` has a kink: every switch and, for a finite rise
    time, the end of its ramp.

    Parameters
    ----------
    windows : list of dict
        Windows as returned by `plan_windows` (``start``, ``stop``).
    period_s : float
        Period of the square wave, s.
    rise_s : float, optional
        Duration of the linear ramp at each switch, s; default 0.

    Returns
    -------
    edges : ndarray, shape (k,)
        GPS seconds past J2000: start + j T/2 for j = 0 .. n per window (the last one is
        the stop), and with rise_s > 0 also each plus rise_s (sorted, unique).
    """
    half = period_s / 2
    e = np.concatenate([w["start"] + half * np.arange(int(round((w["stop"] - w["start"]) / half)) + 1)
                        for w in windows]) if windows else np.zeros(0)
    return np.unique(np.concatenate([e, e + rise_s])) if rise_s > 0 else e


def thruster_drive(t, pulses, key: str) -> np.ndarray:
    """A thruster-pulse quantity at times t: the value of the pulse in force, zero between pulses.

    Parameters
    ----------
    t : array_like
        Time(s), GPS seconds past J2000 (a scalar is treated as shape (1,)).
    pulses : list of dict
        Pulses as returned by `plan_thruster_pulses` (``start``, ``stop`` and ``key``);
        a pulse acts on start <= t < stop.
    key : str
        The quantity: "torque_srf_Nm" (torque, SRF, N m) or "lin_acc_srf_m_s2" (linear
        acceleration, SRF, m/s^2).

    Returns
    -------
    drive : ndarray, shape (n, 3)
        The quantity at the times, in the unit of ``key``.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.zeros(t.shape + (3,))
    for p in pulses:
        inside = (t >= p["start"]) & (t < p["stop"])
        out[inside] = p[key]
    return out


def default_drag_m_s2(t_gps: float) -> float:
    """Mean along-track drag of GRACE-FO (~490 km) by date.

    ~1e-8 m/s^2 at the 2019-2020 solar minimum, rising quadratically to ~5e-8 m/s^2 at
    the 2024 maximum (1e-8 + 4e-8 x^2, x = (year - 2020) / 3.5 clipped to [0, 1]).

    Parameters
    ----------
    t_gps : float
        Time, GPS seconds past J2000.

    Returns
    -------
    drag : float
        Mean drag acceleration, m/s^2.
    """
    year = 2000.0 + t_gps / (365.25 * 86400.0)
    act = float(np.clip((year - 2020.0) / 3.5, 0.0, 1.0))
    return 1e-8 + 4e-8 * act**2


def angular_gain_matrix(ang_scale_af, ang_misalign_af_rad) -> np.ndarray:
    """K with measured w'_AF = K w'_AF(true) + bias: K = diag(1 + s) R(theta).

    The per-axis scale errors s applied after a small rotation theta of the axes
    (`rotations.rotation_vector_matrix`).

    Parameters
    ----------
    ang_scale_af : array_like, shape (3,)
        Angular scale-factor errors s per AF axis (dimensionless).
    ang_misalign_af_rad : array_like, shape (3,)
        Rotation vector theta of the misalignment, AF, rad.

    Returns
    -------
    K : ndarray, shape (3, 3)
        The angular gain matrix (dimensionless), AF.
    """
    return np.diag(1.0 + np.asarray(ang_scale_af, dtype=float)) @ rotation_vector_matrix(ang_misalign_af_rad)


def _pointing_control_on(tt, windows) -> np.ndarray:
    """1 where the pointing control acts, 0 inside the sub-manoeuvre windows."""
    tt = np.atleast_1d(tt)
    on = np.ones(tt.shape)
    for w in windows:
        on[(tt >= w["start"]) & (tt < w["stop"])] = 0.0
    return on


def _torquer(spec: EventSpec, windows):
    """The torquer dipole m(t) (SRF, A m^2) of the spec: `dipole_srf` with its rise and time constant."""
    def dipole(tt):
        return dipole_srf(tt, windows, spec.dipole_Am2, spec.period_s, spec.mtq_rise_s, spec.mtq_tau_s)
    return dipole


def _segment_drivers(spec: EventSpec, windows, pulses, dipole):
    """The drivers of the rigid-body integration on one segment [a, b] between breakpoints.

    The dipole as value and slope (it is linear between breakpoints), or for an inductive
    torquer the commanded level with its first-order decay; the thruster torque and the
    pointing-control flag at the segment's middle.
    """
    def drivers(a, b):
        tm = 0.5 * (a + b)
        if spec.mtq_tau_s > 0:
            # first-order response: the commanded level c plus (m(a) - c) exp(-(t - a) / tau)
            level = dipole_srf(np.array([tm]), windows, spec.dipole_Am2, spec.period_s)[0]
            m_a = dipole(np.array([a]))[0]
            return (level, np.zeros(3), thruster_drive(tm, pulses, "torque_srf_Nm")[0],
                    _pointing_control_on(tm, windows)[0], m_a - level, spec.mtq_tau_s)
        # the dipole is linear between breakpoints: value and slope from two interior points
        ta, tb = a + 1e-3 * (b - a), b - 1e-3 * (b - a)
        ma, mb = dipole(np.array([ta, tb]))
        slope = (mb - ma) / (tb - ta)
        return (ma - slope * (ta - a), slope, thruster_drive(tm, pulses, "torque_srf_Nm")[0],
                _pointing_control_on(tm, windows)[0])
    return drivers


def _breakpoints(spec: EventSpec, windows, pulses) -> np.ndarray:
    """Where the integration restarts: the dipole's edges (both ends of a ramp), the windows, the pulses."""
    bps = [dipole_edges(windows, spec.period_s, spec.mtq_rise_s)]
    bps += [np.array([w["start"], w["stop"]]) for w in windows]
    bps += [np.array([p["start"], p["stop"]]) for p in pulses]
    return np.unique(np.concatenate(bps))


@dataclass
class _Motion:
    """The attitude and the rotation of the body on the 10 Hz grid, with the torques' terms."""

    q: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    r_srf: np.ndarray
    m_t: np.ndarray
    tau_thr_t: np.ndarray
    terms: dict


def _attitude_motion(spec: EventSpec, plan: Plan, pulses, rng) -> _Motion:
    """The rigid-body attitude under the torquer, gravity-gradient, pointing-control and thruster torques.

    Starts near the reference attitude (3e-4 rad, 3e-7 rad/s at random) at ``sim_start``.
    """
    orbit, ref, windows, t = plan.orbit, plan.ref, plan.windows, plan.t
    t_f1, b1 = field_1s(orbit, plan.sim_start, plan.sim_stop, plan.date)
    ctx = DynamicsContext(np.asarray(spec.inertia_kgm2, dtype=float), ref, float(t_f1[0]), 1.0, b1,
                          pd_period_s=spec.pd_period_s)
    dipole = _torquer(spec, windows)
    drivers = _segment_drivers(spec, windows, pulses, dipole)
    bps = _breakpoints(spec, windows, pulses)

    q_ref0 = ref.quaternion(np.array([plan.sim_start]))[0]
    q_init = quat_mul(q_ref0, small_rotation_quat(rng.normal(0, 3e-4, 3)))
    w_init = np.array([0.0, ref.y_rate_sign * orbit.mean_motion_rad_s, 0.0]) + rng.normal(0, 3e-7, 3)
    Y = integrate_attitude(ctx, t, np.concatenate([q_init, w_init]), bps, drivers)

    m_t = dipole(t)
    tau_thr_t = thruster_drive(t, pulses, "torque_srf_Nm")
    pd_t = _pointing_control_on(t, windows)
    deriv, terms = body_dynamics(t, *Y.T, ctx, tuple(m_t.T), tuple(tau_thr_t.T), pd_t, want_terms=True)
    q = Y[:, :4] / np.linalg.norm(Y[:, :4], axis=1, keepdims=True)
    return _Motion(q=q, omega=Y[:, 4:], omega_dot=np.stack(deriv[4:], axis=-1),
                   r_srf=np.stack(terms["r_srf_m"], axis=-1), m_t=m_t, tau_thr_t=tau_thr_t, terms=terms)


def _nongravitational_srf(spec: EventSpec, orbit, t, Rt, sun, nu, r_eci, rng):
    """(a_ng, drag0): drag, solar radiation pressure and Earth radiation in SRF (m/s^2), mean drag.

    The drag is ``drag_m_s2`` (or `default_drag_m_s2`) times a random 0.7-1.3, modulated by a
    day-night density bulge.
    """
    u = orbit.argument_of_latitude(t)
    P, Q, _ = orbit.plane_vectors()
    v_eci = -np.sin(u)[:, None] * P + np.cos(u)[:, None] * Q
    u_sun = np.arctan2(sun[:, None, :] @ Q[:, None], sun[:, None, :] @ P[:, None])[:, 0, 0]
    drag0 = spec.drag_m_s2 if spec.drag_m_s2 is not None else default_drag_m_s2(spec.start_gps)
    drag0 *= float(rng.uniform(0.7, 1.3))
    dens = 1.0 + 0.35 * np.cos(u - u_sun - 0.5) + 0.05 * np.cos(2 * (u - u_sun))
    a_drag_eci = -(drag0 * dens)[:, None] * v_eci
    a_srp_eci = -(spec.srp_m_s2 * nu)[:, None] * sun
    a_erp_eci = ((2e-9 + 3e-9 * nu)[:, None]) * (r_eci / np.linalg.norm(r_eci, axis=1, keepdims=True))
    a_ng_eci = a_drag_eci + a_srp_eci + a_erp_eci
    return np.einsum("nji,nj->ni", Rt, a_ng_eci), drag0


def _linear_accelerations(spec: EventSpec, plan: Plan, motion: _Motion, d_srf, pulses, rng) -> dict:
    """The linear accelerations at the proof mass (SRF, m/s^2), paper eq. 1-2, and the Sun along the orbit.

    Rotational, gravity gradient, non-gravitational (`_nongravitational_srf`, if ``nongrav``),
    thrusters, and the torquer-locked coupling ``C m(t)``.
    """
    orbit, t = plan.orbit, plan.t
    a_rot = ins.rotational_acceleration(motion.omega, motion.omega_dot, d_srf)
    a_gg = ins.gravity_gradient_acceleration(motion.r_srf, d_srf, GM_EARTH_M3_S2)
    a_thr = thruster_drive(t, pulses, "lin_acc_srf_m_s2")
    Rt = quat_to_matrix(motion.q)  # inertial <- body
    r_eci = orbit.position_eci(t)
    sun = sun_direction_eci(t)
    nu = sunlight_fraction(r_eci, sun)
    sun_srf = np.einsum("nji,nj->ni", Rt, sun)
    if spec.nongrav:
        a_ng, drag0 = _nongravitational_srf(spec, orbit, t, Rt, sun, nu, r_eci, rng)
    else:
        drag0 = 0.0
        a_ng = np.zeros_like(a_rot)
    a_true_srf = a_rot + a_gg + a_ng + a_thr
    C = np.zeros((3, 3)) if spec.coupling_m_s2_per_Am2 is None else np.asarray(spec.coupling_m_s2_per_Am2, float)
    a_cpl_srf = motion.m_t @ C.T                     # torquer-locked signal in the linear channels
    return {"a_rot": a_rot, "a_gg": a_gg, "a_ng": a_ng, "a_thr": a_thr, "a_true_srf": a_true_srf,
            "C": C, "a_cpl_srf": a_cpl_srf, "r_eci": r_eci, "nu": nu, "sun_srf": sun_srf, "drag0": drag0}


def _acc_errors(spec: EventSpec, rng) -> dict:
    """The accelerometer's constant errors (AF): scale factors, biases, misalignment, noise factor.

    Drawn whether or not the spec fixes the scale factors (the same random stream either
    way); none with ``ideal_instrument``.
    """
    if spec.ideal_instrument:
        sf_lin = np.zeros(3); sf_ang = np.zeros(3); b_lin = np.zeros(3); b_ang = np.zeros(3)
        misalign = np.zeros(3)
        nscale = 0.0
    else:
        # drawn whether or not the spec fixes them (the same random stream either way); a
        # mission fixes the scale factors once for all its events (mission.py)
        sf_lin = rng.uniform(-0.01, 0.01, 3)
        sf_ang = rng.uniform(-0.01, 0.01, 3)
        b_lin = rng.normal(0.0, 1e-7, 3)
        b_ang = rng.normal(0.0, 1e-8, 3)
        if spec.lin_scale_af is not None:
            sf_lin = np.asarray(spec.lin_scale_af, dtype=float)
        if spec.ang_scale_af is not None:
            sf_ang = np.asarray(spec.ang_scale_af, dtype=float)
        misalign = np.asarray(spec.ang_misalign_af_rad, dtype=float)
        nscale = float(spec.noise_scale) * float(spec.acc_noise_scale)
    return {"sf_lin": sf_lin, "sf_ang": sf_ang, "b_lin": b_lin, "b_ang": b_ang, "misalign": misalign,
            "nscale": nscale, "K_ang": angular_gain_matrix(sf_ang, misalign)}


def _accelerometer(a_srf, omega_dot, af, err: dict, n: int, rng):
    """(lin, ang): the ACC's measurements (AF): lin = (1 + s_lin) a + b, ang = K w' + b, plus coloured noise."""
    a_af = vector_srf_to_af(a_srf, af)
    wd_af = vector_srf_to_af(omega_dot, af)
    lin = a_af * (1.0 + err["sf_lin"]) + err["b_lin"]
    ang = wd_af @ err["K_ang"].T + err["b_ang"]
    nscale = err["nscale"]
    for i in range(3):
        lin[:, i] += nscale * ins.coloured_noise(n, 10.0, ins.LIN_ASD_AF[i], ins.NOISE_CORNER_HZ, rng)
        ang[:, i] += nscale * ins.coloured_noise(n, 10.0, ins.ANG_ASD_AF[i], ins.NOISE_CORNER_HZ, rng)
    return lin, ang


def _gap_inside_window(t, windows, pulses, rng):
    """(keep, gaps): 2-6 s of ACC epochs dropped 50-120 s into one window that holds no thruster pulse."""
    keep = np.ones(t.size, dtype=bool)
    cand = [k for k in range(len(windows)) if not any(p["inside_window"] == k for p in pulses)]
    k = int(rng.choice(cand))
    g0 = windows[k]["start"] + rng.uniform(50.0, 120.0)
    g1 = g0 + rng.uniform(2.0, 6.0)
    keep &= ~((t >= g0) & (t < g1))
    tk = t[keep]
    i = np.searchsorted(tk, g0)
    return keep, [{"start": float(tk[i - 1]), "stop": float(tk[i]), "window": k,
                   "missing_from": float(g0), "missing_to": float(g1)}]


def _acc_dataset(t_acc, lin, ang, satellite: str, gaps) -> xr.Dataset:
    """The ACC epochs as `cmoffset.io.read_acc1a` gives them (AF, GPS time)."""
    return xr.Dataset(
        {"lin_acc": (("time", "axis"), lin, {"units": "m/s2"}),
         "ang_acc": (("time", "axis"), ang, {"units": "rad/s2"})},
        coords={"time": ("time", t_acc, {"units": "s", "long_name": "GPS seconds past J2000"}),
                "axis": ["x", "y", "z"]},
        attrs={"frame": "AF", "satellite": satellite, "time_ref": "G", "source": "synthetic",
               "sampling_hz": 10.0, "n_flagged_dropped": 0, "n_duplicates_dropped": 0,
               "n_frac_normalised": 0,
               "gap_starts": np.array([g["start"] for g in gaps], dtype=float),
               "gap_stops": np.array([g["stop"] for g in gaps], dtype=float)},
    )


def _star_camera(spec: EventSpec, t, q, rng):
    """(sca_ds, i1, sca_long, sca_scale): the SCA1B attitude at 1 Hz (SRF), sign-continuous, with its errors.

    ``fused``: the long-period error plus the white one (`instruments.star_camera_noise_quat`);
    ``star_camera``: the white error alone (`instruments.star_camera_white_quat`).
    """
    i1 = np.flatnonzero(np.abs(t - np.round(t)) < 1e-6)
    q_sca = q[i1]
    sca_scale = 0.0 if spec.ideal_instrument else float(spec.noise_scale)
    if spec.sca_mode == "star_camera":
        sca_long = np.zeros(3)           # no fusion: the star cameras' white error at every period
        dq = ins.star_camera_white_quat(i1.size, rng, white_srf=spec.sca_white_srf_rad, scale=sca_scale)
    else:
        sca_long = np.asarray(spec.sca_noise_srf_rad, dtype=float)
        dq = ins.star_camera_noise_quat(i1.size, rng, sigma_srf=spec.sca_noise_srf_rad,
                                        scale=sca_scale, white_srf=spec.sca_white_srf_rad)
    q_meas = quat_mul(q_sca, dq)
    q_meas *= np.where(q_meas[:1, 0] < 0, -1.0, 1.0)
    flips = np.sum(q_meas[1:] * q_meas[:-1], axis=1) < 0  # keep sign-continuous
    q_meas *= np.where(np.cumsum(np.r_[False, flips]) % 2 == 1, -1.0, 1.0)[:, None]
    qual = float(np.sqrt(np.sum(np.square(sca_long)) + (np.sum(np.square(spec.sca_white_srf_rad))
                                                       if spec.sca_mode == "star_camera" else 0.0)) * sca_scale)
    sca_ds = xr.Dataset(
        {"quat": (("time", "q"), q_meas, {"long_name": "inertial <- SRF, scalar first"}),
         "sca_id": ("time", np.ones(i1.size, dtype=np.int64)),
         "qual_rss": ("time", np.full(i1.size, qual))},
        coords={"time": ("time", t[i1], {"units": "s"}), "q": ["w", "x", "y", "z"]},
        attrs={"frame": "SRF", "satellite": spec.satellite, "time_ref": "G", "source": "synthetic",
               "sampling_hz": 1.0},
    )
    return sca_ds, i1, sca_long, sca_scale


def _describe_windows(windows, t, lat, af, spec: EventSpec) -> None:
    """Add to each window its axis in AF, its latitude range and the torquer's parameters (in place)."""
    for w in windows:
        sel = (t >= w["start"]) & (t <= w["stop"])
        w["axis_af"] = srf_axis_in_af(w["axis_srf"], af)
        w["lat_min_deg"] = float(lat[sel].min())
        w["lat_max_deg"] = float(lat[sel].max())
        w["abs_lat_min_deg"] = float(np.abs(lat[sel]).min())
        w["abs_lat_max_deg"] = float(np.abs(lat[sel]).max())
        w["dipole_Am2"] = spec.dipole_Am2 * w.get("dipole_scale", 1.0)
        w["period_s"] = spec.period_s
        w["mtq_rise_s"] = spec.mtq_rise_s
        w["mtq_tau_s"] = spec.mtq_tau_s


def simulate_event(spec, rng: np.random.Generator):
    """Simulate one CoM-calibration event.

    Plans the windows, integrates the rigid-body attitude under the torquer, gravity-gradient,
    pointing-control and thruster torques (`dynamics`), forms the accelerometer's linear
    acceleration (paper eq. 1-2: rotational, gravity gradient, non-gravitational, thrusters,
    torquer coupling) and angular acceleration with the instrument errors (`instruments`),
    and the SCA1B attitude with its errors. See the module docstring for the conventions.

    Parameters
    ----------
    spec : EventSpec or dict
        What to simulate (a dict is turned into an EventSpec by `EventSpec.from_any`).
    rng : numpy.random.Generator
        Random generator (orbit phase, windows, pulses, instrument errors and noise).

    Returns
    -------
    acc_ds : xarray.Dataset
        Like `cmoffset.io.read_acc1a` output: ``lin_acc`` (m/s^2) and ``ang_acc``
        (rad/s^2) on (time, axis), AF, 10 Hz, time in GPS seconds past J2000 (gap epochs
        removed; ``gap_starts`` / ``gap_stops`` in attrs).
    sca_ds : xarray.Dataset
        Like `cmoffset.io.read_sca1b` output: ``quat`` (inertial <- SRF, scalar first,
        sign-continuous), ``sca_id`` and ``qual_rss`` at 1 Hz; the sign flips of real files
        are added by the mission writer.
    truth : dict
        The true CoM offset (``d_srf_m``, ``d_af_m``, m), the bracket (``start``, ``stop``),
        the windows, thruster pulses, gaps, instrument parameters (scale factors, biases,
        gain matrix, coupling, noise levels), orbit, shadow transitions, the spec, and with
        ``spec.keep_signals`` the noise-free signals under ``signals``.

    Raises
    ------
    ValueError
        If the spec has unknown keys or an invalid option (mtq_rise_s, sca_mode, span_h,
        the shape of coupling_m_s2_per_Am2, lin_scale_af, ang_scale_af,
        ang_misalign_af_rad or d_srf_m).
    TypeError
        If ``spec`` is neither an EventSpec nor a dict.
    KeyError
        If ``spec.x_direction`` is neither "flight" nor "anti-flight".
    RuntimeError
        If the sub-manoeuvres cannot be placed (`plan_windows`) or the attitude
        integration fails.
    """
    spec = EventSpec.from_any(spec)
    validate_spec(spec)
    d_srf = np.asarray(spec.d_srf_m, dtype=float)
    if d_srf.shape != (3,):
        raise ValueError(f"EventSpec.d_srf_m: expected 3 numbers (m, SRF), got {spec.d_srf_m!r}")
    # the random stream is drawn in this order: orbit and windows, thrusters, attitude,
    # drag, instrument errors and noise, the gap, the star cameras
    plan = plan_event(spec, rng)
    t, windows = plan.t, plan.windows
    pulses = plan_thruster_pulses((plan.sim_start, plan.sim_stop), windows, spec, rng)
    motion = _attitude_motion(spec, plan, pulses, rng)
    acc = _linear_accelerations(spec, plan, motion, d_srf, pulses, rng)

    # ---- accelerometer (AF) ---------------------------------------------------------------
    af = spec.af_to_srf
    err = _acc_errors(spec, rng)
    lin, ang = _accelerometer(acc["a_true_srf"] + acc["a_cpl_srf"], motion.omega_dot, af, err, t.size, rng)
    keep, gaps = (_gap_inside_window(t, windows, pulses, rng) if spec.gap_inside_window
                  else (np.ones(t.size, dtype=bool), []))
    acc_ds = _acc_dataset(t[keep], lin[keep], ang[keep], spec.satellite, gaps)

    # ---- star camera (SRF attitude, 1 Hz) ------------------------------------------------------
    sca_ds, i1, sca_long, sca_scale = _star_camera(spec, t, motion.q, rng)

    # ---- truth ------------------------------------------------------------------------------------
    lat, lon = geocentric_lat_lon_deg(acc["r_eci"], t)
    truth = _truth(spec, plan, motion, acc, err, d_srf, pulses, gaps, lat, sca_long, sca_scale)
    if spec.keep_signals:
        truth["signals"] = _signals(plan, motion, acc, lat, lon, keep, i1)
    return acc_ds, sca_ds, truth


def _truth(spec: EventSpec, plan: Plan, motion: _Motion, acc: dict, err: dict, d_srf, pulses, gaps,
           lat, sca_long, sca_scale) -> dict:
    """What was simulated: the CoM offset, the bracket, the windows, the instrument, the orbit."""
    orbit, t, windows, af = plan.orbit, plan.t, plan.windows, spec.af_to_srf
    nu, nscale = acc["nu"], err["nscale"]
    _describe_windows(windows, t, lat, af, spec)
    transitions = shadow_transitions_near_windows(t, nu, windows, spec.srp_m_s2 if spec.nongrav else 0.0,
                                                   acc["sun_srf"])
    event_id = spec.event_id or f"{spec.satellite}_{utc_day(plan.bracket_start).isoformat()}"
    return {
        "event_id": event_id, "satellite": spec.satellite,
        "start": plan.bracket_start, "stop": plan.bracket_stop, "sim_start": plan.sim_start,
        "sim_stop": plan.sim_stop,
        "span_s": float(windows[-1]["stop"] - windows[0]["start"]),
        "span_target_s": plan.span_target_s,
        "d_srf_m": d_srf.tolist(), "d_af_m": vector_srf_to_af(d_srf, af).tolist(),
        "windows": windows, "thruster_pulses": pulses, "gaps": gaps,
        "scale_factors_lin_af": err["sf_lin"].tolist(), "scale_factors_ang_af": err["sf_ang"].tolist(),
        "ang_misalign_af_rad": err["misalign"].tolist(), "ang_gain_matrix_af": err["K_ang"].tolist(),
        "bias_lin_af_m_s2": err["b_lin"].tolist(), "bias_ang_af_rad_s2": err["b_ang"].tolist(),
        "coupling_srf_m_s2_per_Am2": acc["C"].tolist(),
        "mtq_rise_s": spec.mtq_rise_s, "mtq_tau_s": spec.mtq_tau_s,
        "noise": {"lin_asd_af_m_s2_rtHz": [v * nscale for v in ins.LIN_ASD_AF],
                  "ang_asd_af_rad_s2_rtHz": [v * nscale for v in ins.ANG_ASD_AF],
                  "corner_hz": ins.NOISE_CORNER_HZ,
                  "sca_mode": spec.sca_mode,
                  "sca_srf_rad": [float(v) * sca_scale for v in sca_long],
                  "sca_white_srf_rad": [float(v) * sca_scale for v in spec.sca_white_srf_rad],
                  "sca_corner_hz": ins.SCA_CORNER_HZ if spec.sca_mode == "fused" else None},
        "inertia_kgm2": np.asarray(spec.inertia_kgm2, dtype=float).tolist(),
        "orbit": {"altitude_km": spec.altitude_km, "inclination_deg": spec.inclination_deg,
                  "raan_deg": float(np.degrees(orbit.raan_rad)), "u0_deg": float(np.degrees(orbit.u0_rad)),
                  "t0_gps": orbit.t0_gps, "x_direction": spec.x_direction,
                  "orbital_rate_rad_s": orbit.mean_motion_rad_s,
                  "omega_orbit_srf": [0.0, plan.ref.y_rate_sign * orbit.mean_motion_rad_s, 0.0]},
        "drag_mean_m_s2": float(acc["drag0"]), "eclipse_fraction": float(np.mean(nu < 0.5)),
        "srp_m_s2": float(spec.srp_m_s2) if spec.nongrav else 0.0,
        "shadow_transitions": transitions,
        "max_pointing_error_rad": float(np.max(np.abs(np.stack(motion.terms["att_err_rad"], axis=-1)))),
        "spec": {k: (_listify(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(spec).items()},
    }


def _signals(plan: Plan, motion: _Motion, acc: dict, lat, lon, keep, i1) -> dict:
    """The noise-free signals (``spec.keep_signals``), for tests."""
    t, terms = plan.t, motion.terms
    return {
        "time": t, "q": motion.q, "omega_srf": motion.omega, "omega_dot_srf": motion.omega_dot,
        "m_srf": motion.m_t, "b_srf_T": np.stack(terms["b_srf_T"], axis=-1), "r_srf_m": motion.r_srf,
        "tau_mtq": np.stack(terms["tau_mtq"], axis=-1), "tau_gg": np.stack(terms["tau_gg"], axis=-1),
        "tau_pd": np.stack(terms["tau_pd"], axis=-1), "gyro": np.stack(terms["gyro"], axis=-1),
        "tau_thr": motion.tau_thr_t, "a_rot_srf": acc["a_rot"], "a_gg_srf": acc["a_gg"], "a_ng_srf": acc["a_ng"],
        "a_thr_srf": acc["a_thr"], "a_true_srf": acc["a_true_srf"], "a_cpl_srf": acc["a_cpl_srf"],
        "lat_deg": lat, "lon_deg": lon, "sunlight": acc["nu"], "sun_srf": acc["sun_srf"], "keep": keep,
        "sca_time": t[i1], "sca_q_true": motion.q[i1],
    }


def _listify(v):
    return [(_listify(x) if isinstance(x, (tuple, list)) else x) for x in v]
