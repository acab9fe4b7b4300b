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

from ..timeutil import gps_minus_utc, gps_to_utc

GM_EARTH_M3_S2 = 3.986004418e14      # IERS/EGM value
R_EARTH_M = 6378137.0                 # equatorial radius (GRS80)
J2 = 1.08262668e-3
OMEGA_EARTH_RAD_S = 7.2921150e-5
J2000_JD = 2451545.0


@dataclass(frozen=True)
class CircularOrbit:
    """Circular orbit: r(t) = a (cos u P + sin u Q), u = u0 + n (t - t0).

    P points to the ascending node at t0, Q lies in the orbit plane 90 deg ahead; the node
    precesses with the J2 rate raan_rate (applied to the plane orientation over the event).
    """

    t0_gps: float
    a_m: float
    inclination_rad: float
    raan_rad: float
    u0_rad: float

    @property
    def mean_motion_rad_s(self) -> float:
        return float(np.sqrt(GM_EARTH_M3_S2 / self.a_m**3))

    @property
    def raan_rate_rad_s(self) -> float:
        """Nodal precession -3/2 n J2 (R/a)^2 cos i (~ -0.13 deg/day at 490 km, i = 89 deg)."""
        n = self.mean_motion_rad_s
        return float(-1.5 * n * J2 * (R_EARTH_M / self.a_m) ** 2 * np.cos(self.inclination_rad))

    def argument_of_latitude(self, t):
        return self.u0_rad + self.mean_motion_rad_s * (np.asarray(t, dtype=float) - self.t0_gps)

    def plane_vectors(self):
        """P (ascending node), Q (in plane, 90 deg ahead), h = P x Q (orbit normal), at t0."""
        O, i = self.raan_rad, self.inclination_rad
        P = np.array([np.cos(O), np.sin(O), 0.0])
        Q = np.array([-np.sin(O) * np.cos(i), np.cos(O) * np.cos(i), np.sin(i)])
        return P, Q, np.cross(P, Q)

    def position_eci(self, t) -> np.ndarray:
        """Inertial position (m), shape (..., 3). The node drift over a few hours
        (< 0.03 deg) is neglected so that the attitude reference stays a pure rotation."""
        u = self.argument_of_latitude(t)
        P, Q, _ = self.plane_vectors()
        return self.a_m * (np.cos(u)[..., None] * P + np.sin(u)[..., None] * Q)

    def time_of_argument(self, u_rad: float, after_gps: float) -> float:
        """First time >= after_gps at which the argument of latitude equals u_rad (mod 2 pi)."""
        n = self.mean_motion_rad_s
        u_after = float(self.argument_of_latitude(after_gps))
        du = (u_rad - u_after) % (2 * np.pi)
        return after_gps + du / n


def make_orbit(t0_gps: float, altitude_km: float, inclination_deg: float, raan_ref_deg: float,
               u0_deg: float, t_ref_gps: float = 0.0) -> CircularOrbit:
    """The orbit of an event: the node at t0 follows the J2 drift from (t_ref, raan_ref)."""
    a = R_EARTH_M + altitude_km * 1e3
    probe = CircularOrbit(t0_gps, a, np.radians(inclination_deg), 0.0, 0.0)
    raan = np.radians(raan_ref_deg) + probe.raan_rate_rad_s * (t0_gps - t_ref_gps)
    return CircularOrbit(t0_gps, a, np.radians(inclination_deg), float(raan % (2 * np.pi)),
                         float(np.radians(u0_deg)))


def gmst_rad(t_gps) -> np.ndarray:
    """Greenwich mean sidereal angle (rad), linear IAU-1982 approximation, UT1 ~ UTC."""
    t = np.asarray(t_gps, dtype=float)
    leap = gps_minus_utc(gps_to_utc(float(np.min(t))))   # GPS - UTC (s), constant over an event
    jd_ut = J2000_JD + (t - leap) / 86400.0               # GPS 0 = J2000 noon GPS = 11:59:47 UTC
    deg = 280.46061837 + 360.98564736629 * (jd_ut - J2000_JD)
    return np.radians(deg % 360.0)


def eci_to_ecef(v_eci, t_gps) -> np.ndarray:
    th = gmst_rad(t_gps)
    c, s = np.cos(th), np.sin(th)
    v = np.asarray(v_eci, dtype=float)
    return np.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)


def ecef_to_eci(v_ecef, t_gps) -> np.ndarray:
    th = gmst_rad(t_gps)
    c, s = np.cos(th), np.sin(th)
    v = np.asarray(v_ecef, dtype=float)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)


def geocentric_lat_lon_deg(r_eci, t_gps):
    """Geocentric latitude and east longitude (deg) of inertial positions."""
    x = eci_to_ecef(r_eci, t_gps)
    lat = np.degrees(np.arctan2(x[..., 2], np.hypot(x[..., 0], x[..., 1])))
    lon = np.degrees(np.arctan2(x[..., 1], x[..., 0]))
    return lat, lon


def sun_direction_eci(t_gps) -> np.ndarray:
    """Unit vector to the Sun (low-precision solar coordinates, ~0.01 deg; Astronomical Almanac)."""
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
    """Fraction of the solar disc visible from r_eci (1 sunlit, 0 umbra): the conical
    shadow model with penumbra (Montenbruck & Gill, Satellite Orbits, section 3.4.2).

    Seen from the satellite the Sun is a disc of angular radius a = asin(R_sun / |s - r|) and
    the Earth one of b = asin(R_E / |r|), their centres c apart; the visible fraction is
    1 - (overlap area) / (pi a^2). The Sun's 4.65 mrad radius makes the penumbra 2a wide in
    c, which changes at about the orbital rate (1.1e-3 rad/s) at a low-beta shadow entry:
    a transition of ~8.5 s (longer at high beta angle, where the entry is grazing).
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

    Each transition: the time nu crosses 0.5 (linear interpolation), kind entry | exit, and
    the 10 %-90 % duration of the penumbra passage (s)."""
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
    """IGRF main field (ppigrf, geocentric) at inertial positions, as inertial vectors (nT)."""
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
