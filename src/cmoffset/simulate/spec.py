"""What one simulated CoM-calibration event is: its specification (:class:`EventSpec`, checked by
:func:`validate_spec`), the manoeuvre kinds and the spacecraft's inertia.

:mod:`cmoffset.simulate.plan` places the event along its orbit, :mod:`cmoffset.simulate.event`
assembles its dynamics and instruments (``simulate_event``).
"""


from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cmoffset.simulate import instruments as ins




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


def validate_spec(spec: EventSpec) -> None:
    """Check the options of an event that must agree with each other or with the torquer period.

    Parameters
    ----------
    spec : EventSpec
        The event.

    Raises
    ------
    ValueError
        An option out of its range, naming it, its value and what was expected.
    """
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
