"""Orbit, Earth rotation, Sun and geomagnetic field along a simulated GRACE-FO orbit.

The orbit is a circular Kepler orbit (GRACE-FO: ~490 km altitude, inclination 89 deg) whose
ascending node precesses with the J2 rate. It is the frame in which the satellite is
Earth-pointing, so only its geometry matters here (no orbit determination is simulated):
the eccentricity of the real orbit (~0.002) changes the orbital rate by 0.2 % and is left out.

Inertial frame: a quasi-inertial equatorial frame (ECI); the Earth-fixed frame follows from
a rotation about Z by the Greenwich mean sidereal angle (precession, nutation and polar
motion are irrelevant at the mrad level of this simulation).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass

import numpy as np

from cmoffset.timeutil import gps_minus_utc, gps_to_utc

GM_EARTH_M3_S2 = 3.986004418e14      # IERS/EGM value
R_EARTH_M = 6378137.0                 # equatorial radius (GRS80)
J2 = 1.08262668e-3
OMEGA_EARTH_RAD_S = 7.2921150e-5
J2000_JD = 2451545.0


@dataclass(frozen=True)
class CircularOrbit:
    """Circular orbit: r(t) = a (cos u P + sin u Q), u = u0 + n (t - t0).

    P points to the ascending node at t0, Q lies in the orbit plane 90 deg ahead. The node
    precesses with the J2 rate `raan_rate_rad_s`; `make_orbit` applies that drift from a
    reference epoch to t0, while within one event the plane is held fixed (see
    `position_eci`). Positions are in the quasi-inertial equatorial frame (ECI).

    Parameters
    ----------
    t0_gps : float
        Reference epoch of the elements, GPS seconds past J2000.
    a_m : float
        Orbit radius (semi-major axis), m.
    inclination_rad : float
        Inclination, rad.
    raan_rad : float
        Right ascension of the ascending node at t0, rad.
    u0_rad : float
        Argument of latitude at t0, rad (0 at the ascending node).
    """

    t0_gps: float
    a_m: float
    inclination_rad: float
    raan_rad: float
    u0_rad: float

    @property
    def mean_motion_rad_s(self) -> float:
        """Mean motion n = sqrt(GM / a^3), rad/s."""
        return float(np.sqrt(GM_EARTH_M3_S2 / self.a_m**3))

    @property
    def raan_rate_rad_s(self) -> float:
        """Nodal precession -3/2 n J2 (R/a)^2 cos i (~ -0.13 deg/day at 490 km, i = 89 deg)."""
        n = self.mean_motion_rad_s
        return float(-1.5 * n * J2 * (R_EARTH_M / self.a_m) ** 2 * np.cos(self.inclination_rad))

    def argument_of_latitude(self, t):
        """Argument of latitude u(t) = u0 + n (t - t0), not wrapped to [0, 2 pi).

        Parameters
        ----------
        t : array_like
            Time(s), GPS seconds past J2000.

        Returns
        -------
        u : ndarray
            Argument of latitude, rad, same shape as ``t``.
        """
        return self.u0_rad + self.mean_motion_rad_s * (np.asarray(t, dtype=float) - self.t0_gps)

    def plane_vectors(self):
        """Unit vectors of the orbit plane at t0, in ECI.

        Returns
        -------
        P : ndarray, shape (3,)
            Towards the ascending node.
        Q : ndarray, shape (3,)
            In the orbit plane, 90 deg ahead of P in the direction of motion.
        h : ndarray, shape (3,)
            P x Q, the orbit normal (along the angular momentum).
        """
        O, i = self.raan_rad, self.inclination_rad
        P = np.array([np.cos(O), np.sin(O), 0.0])
        Q = np.array([-np.sin(O) * np.cos(i), np.cos(O) * np.cos(i), np.sin(i)])
        return P, Q, np.cross(P, Q)

    def position_eci(self, t) -> np.ndarray:
        """Inertial (ECI) position on the circular orbit.

        The node drift over a few hours (< 0.03 deg) is neglected, so that the attitude
        reference stays a pure rotation: the plane is that of `plane_vectors` at t0.

        Parameters
        ----------
        t : array_like
            Time(s), GPS seconds past J2000.

        Returns
        -------
        r_eci : ndarray, shape (..., 3)
            Position, m; leading shape that of ``t``.
        """
        u = self.argument_of_latitude(t)
        P, Q, _ = self.plane_vectors()
        return self.a_m * (np.cos(u)[..., None] * P + np.sin(u)[..., None] * Q)

    def time_of_argument(self, u_rad: float, after_gps: float) -> float:
        """First time >= after_gps at which the argument of latitude equals u_rad (mod 2 pi).

        Parameters
        ----------
        u_rad : float
            Target argument of latitude, rad (any value; taken mod 2 pi).
        after_gps : float
            Earliest time, GPS seconds past J2000.

        Returns
        -------
        t_gps : float
            The time, GPS seconds, in [after_gps, after_gps + 2 pi / n).
        """
        n = self.mean_motion_rad_s
        u_after = float(self.argument_of_latitude(after_gps))
        du = (u_rad - u_after) % (2 * np.pi)
        return after_gps + du / n


def make_orbit(t0_gps: float, altitude_km: float, inclination_deg: float, raan_ref_deg: float,
               u0_deg: float, t_ref_gps: float = 0.0) -> CircularOrbit:
    """The orbit of an event: the node at t0 follows the J2 drift from (t_ref, raan_ref).

    The right ascension of the node at t0 is raan_ref + raan_rate (t0 - t_ref), with the
    J2 rate of `CircularOrbit.raan_rate_rad_s`, so successive events of a mission see the
    node precess (and the beta angle change) as on the real orbit.

    Parameters
    ----------
    t0_gps : float
        Epoch of the event's elements, GPS seconds past J2000.
    altitude_km : float
        Altitude above the equatorial radius `R_EARTH_M`, km (GRACE-FO: ~490).
    inclination_deg : float
        Inclination, deg (GRACE-FO: 89).
    raan_ref_deg : float
        Right ascension of the ascending node at ``t_ref_gps``, deg.
    u0_deg : float
        Argument of latitude at t0, deg.
    t_ref_gps : float, optional
        Epoch of ``raan_ref_deg``, GPS seconds past J2000; default 0 (J2000).

    Returns
    -------
    orbit : CircularOrbit
        The orbit, with a_m = R_EARTH_M + altitude and raan wrapped to [0, 2 pi).
    """
    a = R_EARTH_M + altitude_km * 1e3
    probe = CircularOrbit(t0_gps, a, np.radians(inclination_deg), 0.0, 0.0)
    raan = np.radians(raan_ref_deg) + probe.raan_rate_rad_s * (t0_gps - t_ref_gps)
    return CircularOrbit(t0_gps, a, np.radians(inclination_deg), float(raan % (2 * np.pi)),
                         float(np.radians(u0_deg)))


def gmst_rad(t_gps) -> np.ndarray:
    """Greenwich mean sidereal angle, linear IAU-1982 approximation with UT1 ~ UTC.

    GMST = 280.46061837 deg + 360.98564736629 deg/day * D, with D the UT days since J2000.0.
    GPS is turned into UTC with the GPS - UTC offset at the earliest time of ``t_gps``,
    held constant over the array (one event does not span a leap second).

    Parameters
    ----------
    t_gps : array_like
        Time(s), GPS seconds past J2000.

    Returns
    -------
    theta : ndarray
        GMST, rad in [0, 2 pi), same shape as ``t_gps``.
    """
    t = np.asarray(t_gps, dtype=float)
    leap = gps_minus_utc(gps_to_utc(float(np.min(t))))   # GPS - UTC (s), constant over an event
    jd_ut = J2000_JD + (t - leap) / 86400.0               # GPS 0 = J2000 noon GPS = 11:59:47 UTC
    deg = 280.46061837 + 360.98564736629 * (jd_ut - J2000_JD)
    return np.radians(deg % 360.0)


def eci_to_ecef(v_eci, t_gps) -> np.ndarray:
    """Rotate vectors from ECI to the Earth-fixed frame (ECEF): a rotation about Z by GMST.

    Precession, nutation and polar motion are left out (irrelevant at the mrad level of
    the simulation).

    Parameters
    ----------
    v_eci : array_like, shape (..., 3)
        Vector(s) in ECI (any unit; the unit is kept).
    t_gps : array_like
        Time(s) of the vectors, GPS seconds past J2000; broadcast against v_eci[..., 0].

    Returns
    -------
    v_ecef : ndarray, shape (..., 3)
        The same vector(s) in ECEF.
    """
    th = gmst_rad(t_gps)
    c, s = np.cos(th), np.sin(th)
    v = np.asarray(v_eci, dtype=float)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)


def ecef_to_eci(v_ecef, t_gps) -> np.ndarray:
    """Rotate vectors from the Earth-fixed frame (ECEF) to ECI; the inverse of `eci_to_ecef`.

    Parameters
    ----------
    v_ecef : array_like, shape (..., 3)
        Vector(s) in ECEF (any unit; the unit is kept).
    t_gps : array_like
        Time(s) of the vectors, GPS seconds past J2000; broadcast against v_ecef[..., 0].

    Returns
    -------
    v_eci : ndarray, shape (..., 3)
        The same vector(s) in ECI.
    """
    th = gmst_rad(t_gps)
    c, s = np.cos(th), np.sin(th)
    v = np.asarray(v_ecef, dtype=float)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)


def geocentric_lat_lon_deg(r_eci, t_gps):
    """Geocentric latitude and east longitude of inertial positions.

    Parameters
    ----------
    r_eci : array_like, shape (..., 3)
        Position(s) in ECI, m (any unit: only directions are used).
    t_gps : array_like
        Time(s), GPS seconds past J2000.

    Returns
    -------
    lat : ndarray, shape (...)
        Geocentric latitude, deg in [-90, 90].
    lon : ndarray, shape (...)
        East longitude, deg in [-180, 180].
    """
    x = eci_to_ecef(r_eci, t_gps)
    lat = np.degrees(np.arctan2(x[..., 2], np.hypot(x[..., 0], x[..., 1])))
    lon = np.degrees(np.arctan2(x[..., 1], x[..., 0]))
    return lat, lon


def sun_direction_eci(t_gps) -> np.ndarray:
    """Unit vector to the Sun in ECI (low-precision solar coordinates, ~0.01 deg).

    The Astronomical Almanac's formulae: mean anomaly g, mean longitude q, ecliptic
    longitude lam = q + 1.915 sin g + 0.020 sin 2g (deg), obliquity 23.439 deg - 3.6e-7 d,
    with d the days since J2000 (the GPS time scale is used as is).

    Parameters
    ----------
    t_gps : array_like
        Time(s), GPS seconds past J2000.

    Returns
    -------
    sun_eci : ndarray, shape (..., 3)
        Unit vector(s) from the Earth's centre to the Sun.
    """
    t = np.asarray(t_gps, dtype=float)
    d = t / 86400.0
    g = np.radians((357.529 + 0.98560028 * d) % 360.0)
    q = (280.459 + 0.98564736 * d) % 360.0
    lam = np.radians(q + 1.915 * np.sin(g) + 0.020 * np.sin(2 * g))
    eps = np.radians(23.439 - 3.6e-7 * d)
    return np.stack([np.cos(lam), np.cos(eps) * np.sin(lam), np.sin(eps) * np.sin(lam)], axis=-1)


SUN_RADIUS_M = 6.957e8                # IAU nominal solar radius
AU_M = 1.495978707e11


def sunlight_fraction(r_eci, sun_eci, sun_distance_m: float = AU_M) -> np.ndarray:
    """Fraction of the solar disc visible from r_eci (1 sunlit, 0 umbra).

    The conical shadow model with penumbra (Montenbruck & Gill, Satellite Orbits,
    section 3.4.2). Seen from the satellite the Sun is a disc of angular radius
    a = asin(R_sun / |s - r|) and the Earth one of b = asin(R_E / |r|), their centres c
    apart; the visible fraction is 1 - (overlap area) / (pi a^2). The Sun's 4.65 mrad
    radius makes the penumbra 2a wide in c, which changes at about the orbital rate
    (1.1e-3 rad/s) at a low-beta shadow entry: a transition of ~8.5 s (longer at high beta
    angle, where the entry is grazing).

    Parameters
    ----------
    r_eci : array_like, shape (..., 3)
        Satellite position(s) in ECI, m.
    sun_eci : array_like, shape (..., 3)
        Unit vector(s) to the Sun (e.g. from `sun_direction_eci`).
    sun_distance_m : float, optional
        Earth-Sun distance, m; default `AU_M` (1 au).

    Returns
    -------
    nu : ndarray, shape (...)
        Visible fraction of the solar disc, in [0, 1].
    """
    r = np.asarray(r_eci, dtype=float)
    s = np.asarray(sun_eci, dtype=float) * sun_distance_m
    to_sun = s - r
    d_sun = np.linalg.norm(to_sun, axis=-1)
    d_earth = np.linalg.norm(r, axis=-1)
    a = np.arcsin(SUN_RADIUS_M / d_sun)
    b = np.arcsin(R_EARTH_M / d_earth)
    cos_c = np.sum(-r * to_sun, axis=-1) / (d_earth * d_sun)
    c = np.arccos(np.clip(cos_c, -1.0, 1.0))
    # partial overlap of two discs of radii a, b at distance c (small angles: plane geometry)
    with np.errstate(invalid="ignore"):
        x = (c * c + a * a - b * b) / (2.0 * c)
        y = np.sqrt(np.clip(a * a - x * x, 0.0, None))
        area = a * a * np.arccos(np.clip(x / a, -1.0, 1.0)) + b * b * np.arccos(np.clip((c - x) / b, -1.0, 1.0)) - c * y
    frac = 1.0 - area / (np.pi * a * a)
    frac = np.where(c >= a + b, 1.0, frac)           # no overlap: full Sun
    frac = np.where(c <= b - a, 0.0, frac)           # the Sun behind the Earth's disc: umbra
    return np.clip(frac, 0.0, 1.0)


def shadow_transitions(t, nu) -> list[dict]:
    """Entries into and exits from Earth's shadow in a sampled sunlight fraction nu(t).

    A transition is where nu crosses 0.5 between two samples (located by linear
    interpolation). Its penumbra duration is the time between the 10 % and 90 % crossings
    nearest to it, searched within 3000 samples either side (300 s at the simulator's
    10 Hz).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s (GPS seconds past J2000), increasing.
    nu : array_like, shape (n,)
        Sunlight fraction at ``t`` (e.g. from `sunlight_fraction`), in [0, 1].

    Returns
    -------
    transitions : list of dict
        One per crossing, in time order, with keys ``time`` (float, s, the 0.5 crossing),
        ``kind`` ("entry" or "exit") and ``duration_10_90_s`` (float, s, or None when the
        10 % or 90 % level is not crossed in the search span).
    """
    t = np.asarray(t, dtype=float)
    nu = np.asarray(nu, dtype=float)
    out = []
    above = nu >= 0.5
    for i in np.flatnonzero(above[1:] != above[:-1]):
        t_half = t[i] + (0.5 - nu[i]) / (nu[i + 1] - nu[i]) * (t[i + 1] - t[i])
        kind = "entry" if nu[i] > nu[i + 1] else "exit"
        lo, hi = max(0, i - 3000), min(t.size, i + 3000)
        # times of the 10 % and 90 % levels nearest to t_half (monotone through the penumbra)
        t10 = _nearest_crossing(t[lo:hi], nu[lo:hi], 0.1, t_half)
        t90 = _nearest_crossing(t[lo:hi], nu[lo:hi], 0.9, t_half)
        out.append({"time": float(t_half), "kind": kind,
                    "duration_10_90_s": float(abs(t90 - t10)) if np.isfinite(t10 + t90) else None})
    return out


def _nearest_crossing(t, v, level, t_ref):
    s = v >= level
    idx = np.flatnonzero(s[1:] != s[:-1])
    if idx.size == 0:
        return np.nan
    tc = t[idx] + (level - v[idx]) / (v[idx + 1] - v[idx]) * (t[idx + 1] - t[idx])
    return float(tc[np.argmin(np.abs(tc - t_ref))])


def igrf_field_eci_nT(r_eci, t_gps, date: _dt.datetime) -> np.ndarray:
    """IGRF main field (ppigrf, geocentric) at inertial positions, as inertial vectors.

    The positions are rotated to ECEF (`eci_to_ecef`), the field is evaluated in geocentric
    spherical components (B_r, B_theta, B_phi) with ``ppigrf.igrf_gc`` and rotated back to
    ECI.

    Parameters
    ----------
    r_eci : array_like, shape (..., 3)
        Position(s) in ECI, m.
    t_gps : array_like
        Time(s) of the positions, GPS seconds past J2000 (for the Earth rotation).
    date : datetime.datetime
        Epoch of the IGRF coefficients (one date for all positions).

    Returns
    -------
    b_eci : ndarray, shape (..., 3)
        Magnetic field in ECI, nT.

    Raises
    ------
    ImportError
        If ``ppigrf`` is not installed.
    """
    import ppigrf

    x = eci_to_ecef(r_eci, t_gps)
    r = np.linalg.norm(x, axis=-1)
    theta = np.degrees(np.arccos(np.clip(x[..., 2] / r, -1.0, 1.0)))
    phi = np.degrees(np.arctan2(x[..., 1], x[..., 0]))
    Br, Bt, Bp = ppigrf.igrf_gc(r / 1e3, theta, phi, date)
    Br, Bt, Bp = (np.asarray(b).reshape(r.shape) for b in (Br, Bt, Bp))
    th, ph = np.radians(theta), np.radians(phi)
    e_r = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
    e_t = np.stack([np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)], axis=-1)
    e_p = np.stack([-np.sin(ph), np.cos(ph), np.zeros_like(ph)], axis=-1)
    b_ecef = Br[..., None] * e_r + Bt[..., None] * e_t + Bp[..., None] * e_p
    return ecef_to_eci(b_ecef, t_gps)
