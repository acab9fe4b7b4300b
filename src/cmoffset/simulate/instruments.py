"""Instrument models: the accelerometer (paper eq. 1) and the star cameras.

Noise levels (one-sided amplitude spectral densities):
- linear acceleration, AF y and z (sensitive axes): 1e-10 m/s^2/sqrt(Hz); AF x (less
  sensitive): 1e-9 m/s^2/sqrt(Hz) -- the values the paper (section 3.1) takes from
  Kornfeld et al. (2019), cf. Christophe et al. (2015); flat above 1 mHz, rising as 1/f below.
- angular acceleration: 5e-9 rad/s^2/sqrt(Hz) about AF x (formed from the sensitive y/z
  electrode pairs) and 1e-8 rad/s^2/sqrt(Hz) about AF y and z (which involve the less
  sensitive x electrodes). These are the order of magnitude of the GRACE-FO ACC angular
  channels as commonly quoted (1e-8 .. 5e-9 rad/s^2/sqrt(Hz)); no primary source was at hand,
  so they are assumptions of this simulation. Same 1/f rise below 1 mHz.
- SCA1B (star cameras fused with the IMU): the star cameras' error, 20 microrad about SRF X
  and Y and 100 microrad about SRF Z (the boresights point roughly to the zenith, about which
  a star camera is least precise), is kept by the fusion only at long periods (< 5 mHz); in
  the manoeuvre band the error is the gyro-propagated white part, 1/1/3 microrad per 1 Hz
  sample. Assumed values of the usual order for GRACE-FO (see star_camera_noise_quat).
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from cmoffset.simulate.rotations import small_rotation_quat

LIN_ASD_AF = (1e-9, 1e-10, 1e-10)       # m/s^2/sqrt(Hz), AF x, y, z
ANG_ASD_AF = (5e-9, 1e-8, 1e-8)         # rad/s^2/sqrt(Hz), AF x, y, z
NOISE_CORNER_HZ = 1e-3                  # 1/f below this frequency (in amplitude)
SCA_NOISE_SRF_RAD = (20e-6, 20e-6, 100e-6)   # star-camera error, rms, kept at long periods by the fusion
SCA_WHITE_SRF_RAD = (1e-6, 1e-6, 3e-6)       # white part in the manoeuvre band (IMU-propagated), rms per 1 Hz sample
SCA_CORNER_HZ = 0.005                        # fusion crossover: star cameras below, gyros above


def coloured_noise(n: int, fs_hz: float, asd_white: float, corner_hz: float, rng) -> np.ndarray:
    """Noise with the one-sided ASD asd_white * sqrt(1 + (corner/f)^2), by FFT shaping.

    White noise of standard deviation sqrt(S fs / 2) per sample has the flat one-sided PSD
    S = asd_white^2; its spectrum is multiplied by the amplitude shape sqrt(1 + (corner/f)^2)
    (flat above ``corner_hz``, rising as 1/f in amplitude below). The record is generated
    at the next fast FFT length >= n and cut to n samples. The DC bin takes the value of the
    lowest resolved frequency (the record's own mean is then of that size).

    Parameters
    ----------
    n : int
        Number of samples.
    fs_hz : float
        Sampling frequency, Hz (10 for ACC1A).
    asd_white : float
        One-sided amplitude spectral density of the flat part, in the unit of the signal per
        sqrt(Hz) (e.g. m/s^2/sqrt(Hz), `LIN_ASD_AF`; rad/s^2/sqrt(Hz), `ANG_ASD_AF`).
    corner_hz : float
        Frequency below which the amplitude rises as 1/f, Hz (`NOISE_CORNER_HZ`, 1 mHz).
    rng : numpy.random.Generator
        Random generator.

    Returns
    -------
    noise : ndarray, shape (n,)
        The noise samples, in the unit of ``asd_white`` times sqrt(Hz); zeros when n == 0 or
        asd_white == 0 (the generator is then not advanced).
    """
    if n == 0 or asd_white == 0:
        return np.zeros(n)
    m = scipy.fft.next_fast_len(n, real=True)   # a stationary record, cut to length n
    white = rng.standard_normal(m) * asd_white * np.sqrt(fs_hz / 2.0)
    spec = scipy.fft.rfft(white)
    f = np.fft.rfftfreq(m, d=1.0 / fs_hz)
    f[0] = f[1] if m > 1 else 1.0
    spec *= np.sqrt(1.0 + (corner_hz / f) ** 2)
    return scipy.fft.irfft(spec, m)[:n]


def rotational_acceleration(omega, omega_dot, d):
    """Rotational part of the measured acceleration, -omega_dot x d - omega x (omega x d).

    The acceleration the accelerometer sees when its proof mass is not at the centre of mass
    (paper eq. 1), with d the CoM position relative to the proof mass (docs/frames.md). All three arguments must be in the same frame.

    Parameters
    ----------
    omega : array_like, shape (..., 3)
        Angular rate of the body w.r.t. inertial space, rad/s.
    omega_dot : array_like, shape (..., 3)
        Angular acceleration, rad/s^2.
    d : array_like, shape (3,) or (..., 3)
        CoM offset relative to the proof mass, m; broadcast to the shape of ``omega``.

    Returns
    -------
    a_rot : ndarray, shape (..., 3)
        Acceleration, m/s^2, in the frame of the inputs.
    """
    d = np.broadcast_to(np.asarray(d, dtype=float), np.shape(omega))
    return -np.cross(omega_dot, d) - np.cross(omega, np.cross(omega, d))


def gravity_gradient_acceleration(r_srf_m, d, gm: float):
    """Gravity-gradient acceleration T d, T = GM/r^3 (3 r^ r^T - I), in the body frame.

    The point-mass gravity gradient (no J2). The proof mass sits at -d from the centre of
    mass; its gravity differs from the CoM's by -T d, so the accelerometer (which measures
    non-gravitational acceleration) sees +T d.

    Parameters
    ----------
    r_srf_m : array_like, shape (..., 3)
        Geocentric position of the satellite expressed in the body frame (SRF), m.
    d : array_like, shape (3,) or (..., 3)
        CoM offset relative to the proof mass, m, in the same frame.
    gm : float
        Gravitational parameter of the Earth, m^3/s^2 (e.g. `GM_EARTH_M3_S2`).

    Returns
    -------
    a_gg : ndarray, shape (..., 3)
        Acceleration sensed by the accelerometer, m/s^2, in the frame of ``r_srf_m``.
    """
    r = np.asarray(r_srf_m, dtype=float)
    rn = np.linalg.norm(r, axis=-1, keepdims=True)
    rh = r / rn
    d = np.asarray(d, dtype=float)
    return gm / rn**3 * (3.0 * rh * np.sum(rh * d, axis=-1, keepdims=True) - d)


def star_camera_white_quat(n: int, rng, white_srf, scale: float = 1.0) -> np.ndarray:
    """Attitude errors of a star-camera-only SCA1B (no gyro fusion), as quaternions.

    The errors are white, ``white_srf`` rms per SRF axis and 1 Hz sample (10-35 µrad for
    the GRACE-FO cameras, the largest about the boresight-near SRF Z), and apply on the body
    side (q_meas = q o dq). Twice differenced at 1 Hz, 12 µrad gives
    sqrt(6) x 12e-6 = 2.9e-5 rad/s² of white angular-acceleration noise per sample, more
    than the ~1e-5 rad/s² of a roll: the paper's "nearly blind" star camera.

    Parameters
    ----------
    n : int
        Number of 1 Hz samples.
    rng : numpy.random.Generator
        Random generator.
    white_srf : array_like, shape (3,)
        Rms error per SRF axis X, Y, Z and sample, rad.
    scale : float, optional
        Factor on ``white_srf`` (0 gives a perfect star camera); default 1.

    Returns
    -------
    dq : ndarray, shape (n, 4)
        Error quaternions, scalar first.
    """
    theta = rng.standard_normal((n, 3)) * (np.asarray(white_srf, dtype=float) * scale)
    return small_rotation_quat(theta)


def star_camera_noise_quat(n: int, rng, sigma_srf=SCA_NOISE_SRF_RAD, scale: float = 1.0,
                           white_srf=SCA_WHITE_SRF_RAD, corner_hz: float = SCA_CORNER_HZ,
                           fs_hz: float = 1.0) -> np.ndarray:
    """Attitude errors of the fused SCA1B product, as quaternions (body side, q_meas = q o dq).

    SCA1B RL04 combines the star cameras with the IMU gyros. Its error has two parts here:
    the star cameras' tens of µrad (``sigma_srf``, rms per SRF axis), which the fusion keeps
    only at long periods (below ``corner_hz``, a 2nd-order Butterworth-shaped spectrum,
    scaled so that its expected rms is sigma), and a white part ``white_srf`` (rms per 1 Hz
    sample) standing for the gyro-propagated noise that dominates in the 30-166 mHz
    manoeuvre band. With pure star-camera white noise of tens of µrad, the
    twice-differentiated attitude would carry ~5e-6 rad/s² of noise in the band, as much as
    the manoeuvre signal itself, which is not what the fused product shows (the paper's
    SCA1B solution agrees with the ACC one to ~9 µm).

    Parameters
    ----------
    n : int
        Number of samples.
    rng : numpy.random.Generator
        Random generator.
    sigma_srf : array_like, shape (3,), optional
        Rms of the long-period star-camera error per SRF axis, rad; default
        `SCA_NOISE_SRF_RAD` (20, 20, 100 µrad).
    scale : float, optional
        Factor on both parts (0 gives a perfect attitude); default 1.
    white_srf : array_like, shape (3,), optional
        Rms of the white part per SRF axis and sample, rad; default `SCA_WHITE_SRF_RAD`
        (1, 1, 3 µrad).
    corner_hz : float, optional
        Fusion crossover, Hz: star cameras below, gyros above; default `SCA_CORNER_HZ`
        (5 mHz).
    fs_hz : float, optional
        Sampling frequency, Hz; default 1 (SCA1B).

    Returns
    -------
    dq : ndarray, shape (n, 4)
        Error quaternions, scalar first.
    """
    sigma = np.asarray(sigma_srf, dtype=float) * scale
    white = np.asarray(white_srf, dtype=float) * scale
    theta = rng.standard_normal((n, 3)) * white
    if n > 1 and np.any(sigma > 0):
        m = scipy.fft.next_fast_len(n, real=True)
        spec = scipy.fft.rfft(rng.standard_normal((m, 3)), axis=0)
        f = np.fft.rfftfreq(m, d=1.0 / fs_hz)
        gain = 1.0 / np.sqrt(1.0 + (f / corner_hz) ** 4)
        spec *= gain[:, None]
        slow = scipy.fft.irfft(spec, m, axis=0)[:n]
        # Expected variance of the shaped unit-variance white noise (Parseval over the full
        # spectrum): the realisation keeps its own random rms, of expectation sigma.
        w = np.full(f.size, 2.0)
        w[0] = 1.0
        if m % 2 == 0:
            w[-1] = 1.0
        theta += slow / np.sqrt(np.sum(w * gain**2) / m) * sigma
    return small_rotation_quat(theta)
