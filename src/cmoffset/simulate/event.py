"""One simulated CoM-calibration event: orbit, field, manoeuvres, dynamics and instruments.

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
from scipy.interpolate import CubicSpline

from cmoffset.timeutil import gps_to_utc, utc_day
from cmoffset.simulate import instruments as ins
from cmoffset.simulate.dynamics import DynamicsContext, PointingReference, body_dynamics, integrate_attitude
from cmoffset.simulate.orbit import (
    GM_EARTH_M3_S2,
    geocentric_lat_lon_deg,
    igrf_field_eci_nT,
    make_orbit,
    shadow_transitions,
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

# GRACE-FO-like inertia (kg m^2, SRF). No published GRACE-FO tensor was found; these are an
# assumption of this simulation, of the scale of the spacecraft: JPL's GRACE-FO press kit
# gives 600.2 kg, 3.123 m long (X), 1.943 m wide at the bottom and 0.69 m at the top (Y),
# 0.78 m high (Z). A uniform box of that mass (mean width 1.3 m) has m/12 (w² + h²) =
# 115, 517 and 571 kg m² about X, Y and Z; the mass of the real bus is more concentrated,
# hence the slightly smaller values below, with small products of inertia.
DEFAULT_INERTIA_KGM2 = ((100.0, 0.6, -1.2), (0.6, 480.0, 0.9), (-1.2, 0.9, 560.0))

AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}
# kind, region, rotation axis (SRF), dipole axis (SRF)
MANOEUVRES = {
    ("roll", "high"): ("X", "Y"),
    ("pitch", "high"): ("Y", "X"),
    ("pitch", "low"): ("Y", "Z"),
    ("yaw", "low"): ("Z", "Y"),
}
HIGH_KINDS = ("roll", "roll", "pitch", "pitch")
SPAN_OVERSHOOT_S = 1800.0      # typical wait for the last slot beyond the aimed end (plan_windows)
LOW_KINDS = ("pitch", "yaw", "yaw")


@dataclass
class EventSpec:
    """What to simulate for one CoM-calibration event. Only start_gps is required.

    A spec is usually built from a dict (`from_any`) by `cmoffset.simulate.mission`; the
    defaults give the compact, gentle event (seven windows in the first suitable slots,
    ideal square wave, fused SCA1B); the realism options add what real data hold.
    Frames: SRF for d, the inertia, the torquer coupling and the SCA1B errors; AF for the
    accelerometer's scale factors and misalignment.

    Parameters
    ----------
    start_gps : float
        Earliest GPS time of the event, GPS seconds past J2000 (the calibration span starts
        ~10 min before the first sub-manoeuvre, which is the first suitable orbit position
        after start_gps + bracket_margin_s).
    d_srf_m : tuple of 3 float, optional
        True CoM offset relative to the proof mass, SRF X, Y, Z, m; default
        (97e-6, -99e-6, 45e-6).
    satellite : str, optional
        GRACE-FO satellite letter ("C" or "D"); default "C".
    gap_inside_window : bool, optional
        Drop 2-6 s of ACC epochs inside one window; default False.
    thruster_inside_window : bool, optional
        Put one attitude-thruster pulse inside one window; default False.
    thrusters : bool, optional
        Attitude-thruster pulses between the sub-manoeuvres; default True.
    thruster_rate_per_s : float, optional
        Mean rate of those pulses, 1/s; default 1/900 (one per 15 min).
    nongrav : bool, optional
        Non-gravitational accelerations: drag, solar radiation pressure and Earth radiation;
        default True.
    noise_scale : float, optional
        Factor on every instrument noise (ACC and SCA1B); default 1.
    acc_noise_scale : float, optional
        Factor on the ACC noise only (GRACE-FO D's degraded accelerometer); default 1.
    ideal_instrument : bool, optional
        No noise, no bias, unit scale factors, no misalignment; default False.
    pad_s : float, optional
        Simulated data beyond each side of the bracket, s; default 3600.
    bracket_margin_s : float, optional
        The bracket opens / closes about this long before the first / after the last window
        (plus up to ±60 s at random), s; default 600.
    keep_signals : bool, optional
        Put the noise-free signals into truth["signals"]; default False.
    af_to_srf : dict, optional
        AF -> SRF axis mapping (see `rotations.af_axes_in_srf`); default None: the GRACE
        mapping.
    x_direction : str, optional
        "flight" (SRF X along the flight direction, trailing satellite) or "anti-flight"
        (leading satellite); default "flight".
    altitude_km : float, optional
        Orbit altitude above the equatorial radius, km; default 490.
    inclination_deg : float, optional
        Orbit inclination, deg; default 89.
    raan_ref_deg : float, optional
        Right ascension of the node at raan_ref_gps, deg (J2 drift applied from there);
        default 0.
    raan_ref_gps : float, optional
        Epoch of raan_ref_deg, GPS seconds past J2000; default 581 400 000 (~2018-06-04).
    inertia_kgm2 : tuple of 3 tuples of 3 float, optional
        Inertia tensor, SRF, kg m^2; default `DEFAULT_INERTIA_KGM2` (an assumption).
    dipole_Am2 : float, optional
        Amplitude of the MTQ square-wave dipole, A m^2; default 27.5.
    period_s : float, optional
        Period of the square wave, s; default 12 (83 mHz).
    duration_s : float, optional
        Length of one sub-manoeuvre, s; default 180.
    pd_period_s : float, optional
        Natural period of the pointing control acting outside the windows, s; default 600.
    window_jitter_s : float, optional
        Maximum shift of a window centre from its pole / node slot, s; default 250.
    drag_m_s2 : float, optional
        Mean along-track drag, m/s^2; default None: `default_drag_m_s2` of the date.
    srp_m_s2 : float, optional
        Solar radiation pressure acceleration in sunlight, m/s^2; default 1.5e-8.
    sca_noise_srf_rad : tuple of 3 float, optional
        SCA1B long-period (star-camera) error, rms per SRF axis, rad; default
        `instruments.SCA_NOISE_SRF_RAD`.
    sca_white_srf_rad : tuple of 3 float, optional
        SCA1B white error in the manoeuvre band, rms per SRF axis and sample, rad; default
        `instruments.SCA_WHITE_SRF_RAD`.
    event_id : str, optional
        Event identifier; default None: "<satellite>_<UTC day of the bracket start>".
    span_h : tuple of 2 float, optional
        (lo, hi): the first-to-last sub-manoeuvre span is drawn uniformly in [lo, hi] h
        (paper Table 1: about 8-12 h); default None: the first suitable slots.
    mtq_rise_s : float, optional
        Torquer dipole rise time at each square-wave edge (linear ramp), s; must be below a
        quarter period; default 0 (ideal square wave).
    thruster_inside_kind : str, optional
        With thruster_inside_window: the pulse goes into a window of this kind (roll, pitch
        or yaw); default None (any window).
    mtq_tau_s : float, optional
        Time constant of an inductive torquer: the dipole follows each switch as a coil
        current, first order (`dipole_srf`), s; below a tenth of a half period and not
        together with mtq_rise_s; default 0 (none).
    eclipse_near_window : bool, optional
        The plan prefers window times next to a shadow entry / exit (only with nongrav);
        default False.
    eclipse_near_window_s : float, optional
        ... within this distance of the window, s; default 300.
    yaw_roll_led : bool, optional
        The low-latitude yaws go where the commanded torque m x B is mostly yaw but the
        response is mostly roll (the Y coil's small roll torque m_y B_z over I_xx, several
        times smaller than I_zz: 6-27 deg of magnetic latitude), as on real campaigns; the
        log and the torquer say yaw, the ACC shows roll (`plan_windows`). Default False: yaws
        where the yaw leads, as an operator would choose them.
    weak_yaw_dipole_scale : float, optional
        The last low-latitude yaw is commanded at this fraction of ``dipole_Am2`` (0 < f <= 1):
        a sub-manoeuvre the log names and whose MAG1B currents scale with it, but whose ACC
        response is f times a full yaw's (its lock-in SNR too: at f = ``windows.min_snr`` / the
        full yaw's SNR it sits at the blind scan's threshold). The window records it
        (``dipole_scale``, ``dipole_Am2``). Default None: every window at ``dipole_Am2``; the plan
        and the random stream are the same either way.
    sca_mode : str, optional
        "fused" (star cameras + IMU, `instruments.star_camera_noise_quat`) or
        "star_camera" (white noise sca_white_srf_rad only,
        `instruments.star_camera_white_quat`); default "fused".
    coupling_m_s2_per_Am2 : array_like, shape (3, 3), optional
        SRF matrix C of a torquer-locked linear signal a += C m(t), m/s^2 per A m^2;
        default None (no coupling).
    lin_scale_af : tuple of 3 float, optional
        ACC linear scale-factor errors s per AF axis (measured = (1 + s) a); default None:
        drawn uniformly in ±1 %.
    ang_scale_af : tuple of 3 float, optional
        ACC angular scale-factor errors per AF axis; default None: drawn uniformly in ±1 %.
    ang_misalign_af_rad : tuple of 3 float, optional
        Rotation vector (AF, rad) applied to omega' before the angular channels; default
        (0, 0, 0).
    """

    start_gps: float
    d_srf_m: tuple = (97e-6, -99e-6, 45e-6)
    satellite: str = "C"
    gap_inside_window: bool = False          # drop a few seconds of ACC epochs inside one window
    thruster_inside_window: bool = False     # one attitude-thruster pulse inside one window
    thruster_inside_kind: str | None = None  # ... inside a window of this kind (roll | pitch | yaw); None = any
    thrusters: bool = True                   # pulses between sub-manoeuvres (~1 per 15 min)
    thruster_rate_per_s: float = 1.0 / 900.0
    nongrav: bool = True                     # drag, SRP, Earth radiation
    noise_scale: float = 1.0                 # multiplies every instrument noise
    acc_noise_scale: float = 1.0             # multiplies the ACC noise only (GRACE-FO D's degraded accelerometer)
    ideal_instrument: bool = False           # no noise, no bias, unit scale factors
    pad_s: float = 3600.0                    # simulated data beyond each side of the bracket
    bracket_margin_s: float = 600.0          # bracket opens/closes ~10 min from the windows
    keep_signals: bool = False               # put the noise-free signals into truth["signals"]
    af_to_srf: dict | None = None
    x_direction: str = "flight"              # flight (trailing sat.) | anti-flight (leading)
    altitude_km: float = 490.0
    inclination_deg: float = 89.0
    raan_ref_deg: float = 0.0                # node at raan_ref_gps (J2 drift applied)
    raan_ref_gps: float = 581_400_000.0      # ~2018-06-04
    inertia_kgm2: tuple = DEFAULT_INERTIA_KGM2
    dipole_Am2: float = 27.5
    period_s: float = 12.0
    duration_s: float = 180.0
    pd_period_s: float = 600.0               # pointing control natural period (outside windows)
    window_jitter_s: float = 250.0           # max shift of a window centre from the pole/node
    drag_m_s2: float | None = None           # mean along-track drag; None = from the date
    srp_m_s2: float = 1.5e-8
    sca_noise_srf_rad: tuple = ins.SCA_NOISE_SRF_RAD   # SCA1B long-period (star-camera) error, rms, SRF X, Y, Z
    sca_white_srf_rad: tuple = ins.SCA_WHITE_SRF_RAD   # SCA1B white error in the manoeuvre band, rms per sample
    event_id: str | None = None
    # --- what real data hold; the defaults keep the compact, gentle event ---------
    span_h: tuple | None = None              # (lo, hi): first-to-last sub-manoeuvre span drawn in [lo, hi] h
                                             #   (paper Table 1: about 8-12 h); None = the first suitable slots
    mtq_rise_s: float = 0.0                  # torquer dipole rise time at each square-wave edge (linear ramp), s
    mtq_tau_s: float = 0.0                   # time constant of an inductive (first-order) torquer response, s; 0 = none
    eclipse_near_window: bool = False        # the plan prefers window times next to a shadow entry/exit
    eclipse_near_window_s: float = 300.0     # ... within this distance (s) of the window
    yaw_roll_led: bool = False               # low-latitude yaws where the Y coil's roll torque leads the response
    weak_yaw_dipole_scale: float | None = None   # the last yaw at this fraction of dipole_Am2 (the ACC barely shows it)
    sca_mode: str = "fused"                  # fused (star cameras + IMU) | star_camera (white noise sca_white_srf_rad)
    coupling_m_s2_per_Am2: tuple | None = None   # 3x3 SRF: torquer-locked linear signal a += C m(t)
    lin_scale_af: tuple | None = None        # ACC linear scale-factor errors s (measured = (1 + s) a), AF; None = drawn
    ang_scale_af: tuple | None = None        # ACC angular scale-factor errors, AF; None = drawn (uniform +-1 %)
    ang_misalign_af_rad: tuple = (0.0, 0.0, 0.0)  # rotation vector (AF, rad) applied to w' before the angular channels

    @classmethod
    def from_any(cls, spec) -> "EventSpec":
        """An EventSpec from an EventSpec (returned as is) or a dict of its fields.

        Parameters
        ----------
        spec : EventSpec or dict
            The spec, or a dict whose keys are field names.

        Returns
        -------
        spec : EventSpec
            The spec.

        Raises
        ------
        ValueError
            If the dict has keys that are not fields of EventSpec.
        TypeError
            If ``spec`` is neither an EventSpec nor a dict.
        """
        if isinstance(spec, cls):
            return spec
        if isinstance(spec, dict):
            names = {f.name for f in dataclasses.fields(cls)}
            unknown = set(spec) - names
            if unknown:
                raise ValueError(f"EventSpec: unknown keys {sorted(unknown)} (expected some of {sorted(names)})")
            return cls(**spec)
        raise TypeError(f"EventSpec: expected EventSpec or dict, got {type(spec).__name__}")


# --- sub-manoeuvre plan ----------------------------------------------------------------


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


# --- the simulation -----------------------------------------------------------------------


def _validate(spec: EventSpec) -> None:
    half = spec.period_s / 2
    if not 0.0 <= spec.mtq_rise_s < half / 2:
        raise ValueError(f"EventSpec.mtq_rise_s: {spec.mtq_rise_s!r} (expected 0 <= rise < a quarter period, {half / 2} s)")
    if not 0.0 <= spec.mtq_tau_s < half / 10 or (spec.mtq_tau_s > 0 and spec.mtq_rise_s > 0):
        raise ValueError(f"EventSpec.mtq_tau_s: {spec.mtq_tau_s!r} (expected 0 <= tau < a tenth of a half period, "
                         f"{half / 10} s, and mtq_rise_s = 0 when tau > 0)")
    if spec.weak_yaw_dipole_scale is not None and not 0.0 < spec.weak_yaw_dipole_scale <= 1.0:
        raise ValueError(f"EventSpec.weak_yaw_dipole_scale: {spec.weak_yaw_dipole_scale!r} (expected 0 < f <= 1, or None)")
    if spec.sca_mode not in ("fused", "star_camera"):
        raise ValueError(f"EventSpec.sca_mode: {spec.sca_mode!r} (expected fused | star_camera)")
    if spec.span_h is not None and not (len(spec.span_h) == 2 and 0 < spec.span_h[0] <= spec.span_h[1]):
        raise ValueError(f"EventSpec.span_h: {spec.span_h!r} (expected [lo, hi] hours, 0 < lo <= hi)")
    if spec.coupling_m_s2_per_Am2 is not None and np.shape(spec.coupling_m_s2_per_Am2) != (3, 3):
        raise ValueError(f"EventSpec.coupling_m_s2_per_Am2: expected a 3x3 matrix, got {spec.coupling_m_s2_per_Am2!r}")
    for name in ("lin_scale_af", "ang_scale_af", "ang_misalign_af_rad"):
        v = getattr(spec, name)
        if v is not None and np.shape(v) != (3,):
            raise ValueError(f"EventSpec.{name}: expected 3 numbers (AF x, y, z), got {v!r}")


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


def _shadow_transitions_near_windows(t, nu, windows, srp_m_s2, sun_srf):
    """Shadow entries/exits in nu(t), each with its distance to the nearest window (0 inside)
    and the solar-radiation-pressure change across it (SRF, m/s^2)."""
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
class _Plan:
    """The orbit, the sub-manoeuvre windows and the simulated span of one event."""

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


def _plan_event(spec: EventSpec, rng) -> _Plan:
    """The orbit (random phase), the windows along it (`plan_windows`) and the 10 Hz time grid.

    The bracket opens / closes ``bracket_margin_s`` (+- 60 s at random) before / after the
    windows; the simulation runs ``pad_s`` beyond each side.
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
    return _Plan(orbit, ref, date, windows, span_target_s, bracket_start, bracket_stop, sim_start, sim_stop, t)


def _field_1s(orbit, sim_start: float, sim_stop: float, date) -> tuple[np.ndarray, np.ndarray]:
    """The geomagnetic field along the orbit (ECI, nT): IGRF every 10 s, cubic spline to a 1 s grid."""
    t_f10 = np.arange(sim_start - 30.0, sim_stop + 40.0, 10.0)
    b10 = igrf_field_eci_nT(orbit.position_eci(t_f10), t_f10, date)
    t_f1 = np.arange(sim_start - 20.0, sim_stop + 21.0, 1.0)
    return t_f1, CubicSpline(t_f10, b10, axis=0)(t_f1)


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


def _attitude_motion(spec: EventSpec, plan: _Plan, pulses, rng) -> _Motion:
    """The rigid-body attitude under the torquer, gravity-gradient, pointing-control and thruster torques.

    Starts near the reference attitude (3e-4 rad, 3e-7 rad/s at random) at ``sim_start``.
    """
    orbit, ref, windows, t = plan.orbit, plan.ref, plan.windows, plan.t
    t_f1, b1 = _field_1s(orbit, plan.sim_start, plan.sim_stop, plan.date)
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


def _linear_accelerations(spec: EventSpec, plan: _Plan, motion: _Motion, d_srf, pulses, rng) -> dict:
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
    _validate(spec)
    d_srf = np.asarray(spec.d_srf_m, dtype=float)
    if d_srf.shape != (3,):
        raise ValueError(f"EventSpec.d_srf_m: expected 3 numbers (m, SRF), got {spec.d_srf_m!r}")
    # the random stream is drawn in this order: orbit and windows, thrusters, attitude,
    # drag, instrument errors and noise, the gap, the star cameras
    plan = _plan_event(spec, rng)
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


def _truth(spec: EventSpec, plan: _Plan, motion: _Motion, acc: dict, err: dict, d_srf, pulses, gaps,
           lat, sca_long, sca_scale) -> dict:
    """What was simulated: the CoM offset, the bracket, the windows, the instrument, the orbit."""
    orbit, t, windows, af = plan.orbit, plan.t, plan.windows, spec.af_to_srf
    nu, nscale = acc["nu"], err["nscale"]
    _describe_windows(windows, t, lat, af, spec)
    transitions = _shadow_transitions_near_windows(t, nu, windows, spec.srp_m_s2 if spec.nongrav else 0.0,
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


def _signals(plan: _Plan, motion: _Motion, acc: dict, lat, lon, keep, i1) -> dict:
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
