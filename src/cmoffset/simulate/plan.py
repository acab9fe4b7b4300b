"""Where a simulated event happens: the orbit, the sub-manoeuvre windows along it
(:func:`plan_windows`), the attitude-thruster pulses (:func:`plan_thruster_pulses`), the shadow
transitions near the windows and the event's time grid (:func:`plan_event`, a :class:`Plan`).
"""


from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from cmoffset.timeutil import gps_to_utc
from cmoffset.simulate.dynamics import PointingReference
from cmoffset.simulate.orbit import (
    igrf_field_eci_nT,
    make_orbit,
    shadow_transitions,
    sun_direction_eci,
    sunlight_fraction,
)
from cmoffset.simulate.rotations import (
    quat_to_matrix,
)



from cmoffset.simulate.spec import AXIS_INDEX, HIGH_KINDS, LOW_KINDS, MANOEUVRES, EventSpec


SPAN_OVERSHOOT_S = 1800.0      # typical wait for the last slot beyond the aimed end (plan_windows)


def plan_windows(orbit, t_from: float, rng, duration_s: float, field_srf, inertia,
                 max_shift_s: float = 250.0, max_ratio: float = 0.8, max_slots: int = 32,
                 span_s: float | None = None, transitions=None, near_s: float = 300.0,
                 yaw_roll_led: bool = False):
    """Seven sub-manoeuvres at the poles (high latitude) and nodes (low latitude).

    Slots come every quarter orbit (u = 90, 180, 270, 360 deg: N pole, descending node,
    S pole, ascending node), the first at the first u = 90 deg after ``t_from``;
    high-latitude kinds (roll, roll, pitch, pitch) go to pole slots, low-latitude kinds
    (pitch, yaw, yaw) to node slots, in that order of preference. As an operator would, a
    slot is used for a kind only where the commanded dipole turns the intended axis: the
    predicted angular acceleration I^-1 (m x B) (nominal attitude, field ``field_srf(t)`` in
    SRF) must have the RMS over the window of each off-axis component below ``max_ratio``
    times that of the intended one. With Ixx ~ Iyy/5 the roll coupling of the low-latitude
    manoeuvres (tau_x = -m_z B_y for pitch, m_y B_z for yaw) needs a small declination and a
    crossing near the dip equator, so some node crossings are passed over. The window centre
    is drawn at random among the acceptable shifts within ±max_shift_s of the slot (10 s
    steps, plus ±5 s), so the times are irregular. |u - slot| <= 250 + 90 s = 21 deg keeps
    the high windows above 60 deg and the low ones below 30 deg of latitude (±30 deg of
    argument of latitude = ±472 s).

    Parameters
    ----------
    orbit : CircularOrbit
        The event's orbit.
    t_from : float
        Earliest time of the first slot, GPS seconds past J2000.
    rng : numpy.random.Generator
        Random generator (shifts, the +-5 s jitter and the first sign of each square wave).
    duration_s : float
        Length of a sub-manoeuvre, s.
    field_srf : callable
        ``field_srf(t) -> B``: the geomagnetic field in SRF on the reference attitude at
        times t (ndarray, shape (n,)), shape (n, 3); any unit (only ratios are used; nT in
        the simulator).
    inertia : array_like, shape (3, 3)
        Inertia tensor, SRF, kg m^2.
    max_shift_s : float, optional
        Maximum shift of a window centre from its slot, s; default 250.
    max_ratio : float, optional
        Largest accepted ratio of the off-axis to the intended angular-acceleration RMS;
        default 0.8.
    max_slots : int, optional
        Number of quarter-orbit slots tried; default 32.
    span_s : float, optional
        The long events of paper Table 1 spread the seven sub-manoeuvres over 8-12 h: each
        window centre comes at least (end - previous centre) / (windows left) after the
        previous one, end = first centre + span_s - `SPAN_OVERSHOOT_S`, so that the waits for
        a slot of the right region and field geometry (on average about half an hour over the
        event) are absorbed by the later gaps and the span ends near span_s (s). Default
        None: no spacing, the first suitable slots.
    transitions : array_like, optional
        Times of shadow entries / exits, GPS seconds past J2000; where given, the acceptable
        shifts that put a transition inside the window or within ``near_s`` of its edges are
        preferred. Default None.
    near_s : float, optional
        Distance of a preferred transition from the window, s; default 300.
    yaw_roll_led : bool, optional
        A yaw's slot is taken instead where the commanded torque m x B is mostly about Z (RMS
        over the window above each other component: the operator's yaw) while the predicted
        response I^-1 (m x B) is mostly about X (the roll led by the vertical field); default
        False.

    Returns
    -------
    windows : list of dict
        The seven windows in time order, each with ``kind`` (roll | pitch | yaw),
        ``region`` (high | low), ``axis_srf`` (rotation axis, "X" | "Y" | "Z"),
        ``m_axis_srf`` (dipole axis), ``m_first_sign`` (±1.0, the sign of the first
        half-period), ``start`` and ``stop`` (GPS s).

    Raises
    ------
    RuntimeError
        If the seven sub-manoeuvres cannot all be placed within ``max_slots`` quarter
        orbits (field geometry).
    """
    quarter = 0.5 * np.pi / orbit.mean_motion_rad_s
    t_first = orbit.time_of_argument(0.5 * np.pi, t_from)
    Iinv = np.linalg.inv(np.asarray(inertia, dtype=float))
    todo = {"high": list(HIGH_KINDS), "low": list(LOW_KINDS)}
    shifts = np.arange(-max_shift_s, max_shift_s + 1e-9, 10.0)
    offs = np.arange(-duration_s / 2, duration_s / 2 + 1e-9, 10.0)
    windows = []
    tr = np.asarray([] if transitions is None else transitions, dtype=float)
    for j in range(max_slots):
        t_slot = t_first + j * quarter
        region = "high" if j % 2 == 0 else "low"
        if not todo[region]:
            continue
        prev_centre = 0.5 * (windows[-1]["start"] + windows[-1]["stop"]) if windows else -np.inf
        min_spacing_s = 0.0
        if span_s is not None and windows:
            first_centre = 0.5 * (windows[0]["start"] + windows[0]["stop"])
            n_left = len(todo["high"]) + len(todo["low"])
            min_spacing_s = max(0.0, (first_centre + span_s - SPAN_OVERSHOOT_S - prev_centre) / n_left)
        if t_slot + max_shift_s < prev_centre + min_spacing_s:
            continue
        tt = t_slot + shifts[:, None] + offs[None, :]
        B = field_srf(tt.ravel()).reshape(tt.shape + (3,))
        for kind in list(dict.fromkeys(todo[region])):
            axis, m_axis = MANOEUVRES[(kind, region)]
            m = np.zeros(3)
            m[AXIS_INDEX[m_axis]] = 1.0
            wd = np.abs(np.cross(m, B) @ Iinv.T)
            rms = np.sqrt(np.mean(wd**2, axis=1))           # (shift, axis) over the window
            on = rms[:, AXIS_INDEX[axis]]
            off = np.delete(rms, AXIS_INDEX[axis], axis=-1).max(axis=-1)
            fits = off < max_ratio * on
            if yaw_roll_led and kind == "yaw":
                # the torque commands a yaw, the response leads about X (roll)
                tq = np.sqrt(np.mean(np.abs(np.cross(m, B)) ** 2, axis=1))
                fits = (tq[:, 2] > np.max(tq[:, :2], axis=1)) & (rms[:, 0] > on)
            ok = np.flatnonzero(fits & (t_slot + shifts >= prev_centre + min_spacing_s))
            if ok.size == 0:
                continue
            if tr.size:
                c = t_slot + shifts[ok]
                gap = np.min(np.maximum(np.abs(c[:, None] - tr[None, :]) - duration_s / 2, 0.0), axis=1)
                if np.any(gap <= near_s):
                    ok = ok[gap <= near_s]
            centre = t_slot + shifts[int(rng.choice(ok))] + rng.uniform(-5.0, 5.0)
            todo[region].remove(kind)
            windows.append({
                "kind": kind, "region": region, "axis_srf": axis, "m_axis_srf": m_axis,
                "m_first_sign": float(rng.choice([-1.0, 1.0])),
                "start": float(centre - duration_s / 2), "stop": float(centre + duration_s / 2),
            })
            break
        if not todo["high"] and not todo["low"]:
            break
    if todo["high"] or todo["low"]:
        raise RuntimeError(f"could not place the sub-manoeuvres {todo} within {max_slots} quarter orbits "
                           f"after GPS {t_from:.0f} (field geometry)")
    return windows


def plan_thruster_pulses(span, windows, spec: EventSpec, rng):
    """Attitude-thruster pulses: Poisson between the windows, optionally one inside a window.

    A pulse lasts 0.1-1 s, gives a torque of 2-10 mN m about one SRF axis (a 10 mN
    thruster pair on a ~0.5-1 m arm) and a residual linear acceleration of 1e-7..1e-6 m/s^2
    in a random direction (imbalance of the pair). Pulses between the windows come at the
    rate ``spec.thruster_rate_per_s`` from 60 s after the start to 60 s before the end of
    ``span`` and never within 30 s of a window; with ``spec.thruster_inside_window`` one
    more comes 40-140 s after the start of a random window. A pulse that starts less than
    1 s after the end of the previous one is dropped.

    Parameters
    ----------
    span : tuple of 2 float
        (start, stop) of the simulated data, GPS seconds past J2000.
    windows : list of dict
        Windows as returned by `plan_windows`.
    spec : EventSpec
        Reads ``thrusters``, ``thruster_rate_per_s``, ``thruster_inside_window`` and
        ``thruster_inside_kind`` (the kind of the window it goes into; None: any).
    rng : numpy.random.Generator
        Random generator.

    Returns
    -------
    pulses : list of dict
        In time order, each with ``start``, ``stop`` (GPS s), ``torque_srf_Nm`` (list of 3,
        N m), ``lin_acc_srf_m_s2`` (list of 3, m/s^2) and ``inside_window`` (the index of
        the window, or None).

    Raises
    ------
    ValueError
        If ``thruster_inside_kind`` names a kind that no window has.
    """
    pulses = []

    def one(t0, inside):
        dur = float(rng.uniform(0.1, 1.0))
        tau = np.zeros(3)
        tau[rng.integers(3)] = rng.choice([-1.0, 1.0]) * rng.uniform(2e-3, 1e-2)
        u = rng.standard_normal(3)
        lin = u / np.linalg.norm(u) * rng.uniform(1e-7, 1e-6)
        return {"start": float(t0), "stop": float(t0 + dur), "torque_srf_Nm": tau.tolist(),
                "lin_acc_srf_m_s2": lin.tolist(), "inside_window": inside}

    if spec.thrusters:
        t = span[0] + 60.0
        while True:
            t += rng.exponential(1.0 / spec.thruster_rate_per_s)
            if t > span[1] - 60.0:
                break
            if any(w["start"] - 30 <= t <= w["stop"] + 30 for w in windows):
                continue
            pulses.append(one(t, None))
    if spec.thruster_inside_window:
        if spec.thruster_inside_kind is None:
            k = int(rng.integers(len(windows)))
        else:
            of_kind = [i for i, w in enumerate(windows) if w["kind"] == spec.thruster_inside_kind]
            if not of_kind:
                raise ValueError(f"EventSpec.thruster_inside_kind: {spec.thruster_inside_kind!r} "
                                 f"(expected one of the planned kinds {sorted({w['kind'] for w in windows})})")
            k = int(of_kind[rng.integers(len(of_kind))])
        pulses.append(one(windows[k]["start"] + rng.uniform(40.0, 140.0), k))
    pulses.sort(key=lambda p: p["start"])
    kept = []
    for p in pulses:  # no overlaps
        if kept and p["start"] < kept[-1]["stop"] + 1.0:
            continue
        kept.append(p)
    return kept


def shadow_transitions_near_windows(t, nu, windows, srp_m_s2, sun_srf):
    """Shadow entries/exits in nu(t), each with its distance to the nearest window (0 inside)
    and the solar-radiation-pressure change across it (SRF, m/s^2).

    Parameters
    ----------
    t : ndarray, shape (n,)
        GPS s.
    nu : ndarray, shape (n,)
        The sunlit fraction (0 in the umbra, 1 in full sun; :func:`cmoffset.simulate.orbit.sunlight_fraction`).
    windows : list of dict
        The sub-manoeuvre windows (``start``, ``stop``, GPS s).
    srp_m_s2 : float
        The solar-radiation-pressure acceleration in full sun (m/s^2).
    sun_srf : ndarray, shape (n, 3)
        The Sun's direction in SRF.

    Returns
    -------
    list of dict
        Per transition (:func:`cmoffset.simulate.orbit.shadow_transitions`): its fields and
        ``nearest_window``, ``distance_to_window_s``, ``srp_change_srf_m_s2``.
    """
    out = []
    for tr in shadow_transitions(t, nu):
        dist = [max(w["start"] - tr["time"], tr["time"] - w["stop"], 0.0) for w in windows]
        k = int(np.argmin(dist)) if dist else None
        i = int(np.clip(np.searchsorted(t, tr["time"]), 0, t.size - 1))
        sgn = 1.0 if tr["kind"] == "entry" else -1.0   # a_srp = -P nu s: entering removes -P s
        out.append({**tr, "nearest_window": k, "distance_to_window_s": float(dist[k]) if dist else None,
                    "srp_change_srf_m_s2": (sgn * srp_m_s2 * sun_srf[i]).tolist()})
    return out


@dataclass
class Plan:
    """The orbit, the sub-manoeuvre windows and the simulated span of one event.

    Parameters
    ----------
    orbit : object
        The orbit (:func:`cmoffset.simulate.orbit.make_orbit`).
    ref : PointingReference
        The nominal pointing along it.
    date : datetime
        The event's UTC date (for IGRF).
    windows : list of dict
        The sub-manoeuvres (:func:`plan_windows`).
    span_target_s : float or None
        The aimed span of the seven sub-manoeuvres (s; None: compact).
    bracket_start, bracket_stop : float
        The SOE-like bracket (GPS s).
    sim_start, sim_stop : float
        The simulated span: the bracket ± ``pad_s`` (GPS s).
    t : ndarray
        Its 10 Hz time grid (GPS s).
    """

    orbit: object
    ref: PointingReference
    date: object
    windows: list
    span_target_s: float | None
    bracket_start: float
    bracket_stop: float
    sim_start: float
    sim_stop: float
    t: np.ndarray


def plan_event(spec: EventSpec, rng) -> Plan:
    """The orbit (random phase), the windows along it (`plan_windows`) and the 10 Hz time grid.

    The bracket opens / closes ``bracket_margin_s`` (+- 60 s at random) before / after the
    windows; the simulation runs ``pad_s`` beyond each side.

    Parameters
    ----------
    spec : EventSpec
        The event.
    rng : numpy.random.Generator
        The event's random stream.

    Returns
    -------
    Plan
        Orbit, windows, bracket, span and time grid.
    """
    x_sign = {"flight": 1, "anti-flight": -1}[spec.x_direction]
    orbit = make_orbit(spec.start_gps, spec.altitude_km, spec.inclination_deg, spec.raan_ref_deg,
                       float(rng.uniform(0, 360)), spec.raan_ref_gps)
    date = gps_to_utc(spec.start_gps)
    ref = PointingReference(orbit, x_sign=x_sign)
    quarter = 0.5 * np.pi / orbit.mean_motion_rad_s
    t_plan0 = spec.start_gps + spec.bracket_margin_s
    if spec.span_h is None:
        span_target_s, max_slots = None, 32
        plan_len_s = 7.5 * 4 * quarter
    else:
        span_target_s = float(rng.uniform(*spec.span_h)) * 3600.0
        max_slots = int(np.ceil(span_target_s / quarter)) + 24
        plan_len_s = (max_slots + 2) * quarter
    t_plan = np.arange(t_plan0 - 600.0, t_plan0 + plan_len_s, 30.0)
    b_plan = igrf_field_eci_nT(orbit.position_eci(t_plan), t_plan, date)
    b_plan_srf = np.einsum("nji,nj->ni", quat_to_matrix(ref.quaternion(t_plan)), b_plan)
    plan_spline = CubicSpline(t_plan, b_plan_srf, axis=0)
    plan_transitions = None
    if spec.eclipse_near_window and spec.nongrav:
        t_sh = np.arange(t_plan[0], t_plan[-1], 2.0)
        nu_sh = sunlight_fraction(orbit.position_eci(t_sh), sun_direction_eci(t_sh))
        plan_transitions = [x["time"] for x in shadow_transitions(t_sh, nu_sh)]
    windows = plan_windows(orbit, t_plan0, rng, spec.duration_s, plan_spline, spec.inertia_kgm2,
                           max_shift_s=spec.window_jitter_s, max_slots=max_slots, span_s=span_target_s,
                           transitions=plan_transitions, near_s=spec.eclipse_near_window_s,
                           yaw_roll_led=spec.yaw_roll_led)
    if spec.weak_yaw_dipole_scale is not None:
        # the last yaw commanded at a fraction of the dipole (no random draw: the stream is unchanged)
        [w for w in windows if w["kind"] == "yaw"][-1]["dipole_scale"] = float(spec.weak_yaw_dipole_scale)
    bracket_start = float(np.floor(windows[0]["start"] - spec.bracket_margin_s + rng.uniform(-60, 60)))
    bracket_stop = float(np.ceil(windows[-1]["stop"] + spec.bracket_margin_s + rng.uniform(-60, 60)))
    sim_start = float(np.floor(bracket_start - spec.pad_s))
    sim_stop = float(np.ceil(bracket_stop + spec.pad_s))
    n = int(round((sim_stop - sim_start) * 10.0)) + 1
    t = sim_start + np.arange(n) / 10.0
    return Plan(orbit, ref, date, windows, span_target_s, bracket_start, bracket_stop, sim_start, sim_stop, t)


def field_1s(orbit, sim_start: float, sim_stop: float, date) -> tuple[np.ndarray, np.ndarray]:
    """The geomagnetic field along the orbit (ECI, nT): IGRF every 10 s, cubic spline to a 1 s grid.

    Parameters
    ----------
    orbit : object
        The orbit (:func:`cmoffset.simulate.orbit.make_orbit`).
    sim_start, sim_stop : float
        The simulated span (GPS s); the grid reaches 20 s beyond each end.
    date : datetime
        The UTC date (for IGRF).

    Returns
    -------
    t : ndarray
        The 1 s grid (GPS s).
    b_eci_nT : ndarray, shape (n, 3)
        The field on it (ECI, nT).
    """
    t_f10 = np.arange(sim_start - 30.0, sim_stop + 40.0, 10.0)
    b10 = igrf_field_eci_nT(orbit.position_eci(t_f10), t_f10, date)
    t_f1 = np.arange(sim_start - 20.0, sim_stop + 21.0, 1.0)
    return t_f1, CubicSpline(t_f10, b10, axis=0)(t_f1)
