"""Rotations of the simulator: quaternions and the AF <-> SRF axis mapping.

The simulator keeps its own rotation code (it must not share the estimator's frame or
attitude code, so that a sign or axis error in one is not mirrored in the other).

Quaternions: scalar first, Hamilton product, q = (cos(phi/2), sin(phi/2) e) for a rotation
by phi about the unit axis e. R(q) is the active rotation matrix of q: for the SCA1B
attitude (inertial <- SRF), v_inertial = R(q) v_SRF (DESIGN.md section 3).

AF <-> SRF: the accelerometer frame AF is a signed permutation of SRF given as
``af_to_srf = {x: "+Y", y: "+Z", z: "+X"}`` (each AF axis -> the SRF axis it is parallel
to; the GRACE convention X_AF = Y_SRF, Y_AF = Z_SRF, Z_AF = X_SRF of DESIGN.md section 4).
"""

from __future__ import annotations

import numpy as np

GRACE_AF_TO_SRF = {"x": "+Y", "y": "+Z", "z": "+X"}
_AF_AXES = ("x", "y", "z")


# --- quaternions (scalar first, Hamilton) --------------------------------------------------


def quat_mul(p, q):
    """Hamilton product p o q for arrays of shape (..., 4)."""
    p0, p1, p2, p3 = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    q0, q1, q2, q3 = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack([
        p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
        p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
        p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
        p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
    ], axis=-1)


def quat_conj(q):
    """Conjugate (the inverse of a unit quaternion)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_to_matrix(q) -> np.ndarray:
    """R(q), shape (..., 3, 3), with v_inertial = R(q) v_body."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def matrix_to_quat(R) -> np.ndarray:
    """Quaternion (scalar first, w >= 0) of a single rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    cands = [tr, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        w = 0.5 * np.sqrt(1 + tr)
        q = [w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)]
    elif k == 1:
        x = 0.5 * np.sqrt(1 + 2 * R[0, 0] - tr)
        q = [(R[2, 1] - R[1, 2]) / (4 * x), x, (R[0, 1] + R[1, 0]) / (4 * x), (R[0, 2] + R[2, 0]) / (4 * x)]
    elif k == 2:
        y = 0.5 * np.sqrt(1 + 2 * R[1, 1] - tr)
        q = [(R[0, 2] - R[2, 0]) / (4 * y), (R[0, 1] + R[1, 0]) / (4 * y), y, (R[1, 2] + R[2, 1]) / (4 * y)]
    else:
        z = 0.5 * np.sqrt(1 + 2 * R[2, 2] - tr)
        q = [(R[1, 0] - R[0, 1]) / (4 * z), (R[0, 2] + R[2, 0]) / (4 * z), (R[1, 2] + R[2, 1]) / (4 * z), z]
    q = np.array(q)
    return q if q[0] >= 0 else -q


def small_rotation_quat(theta) -> np.ndarray:
    """Quaternion of rotation vectors theta (..., 3) (rad; exact exponential map)."""
    theta = np.asarray(theta, dtype=float)
    ang = np.linalg.norm(theta, axis=-1, keepdims=True)
    half = 0.5 * ang
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(ang > 0, np.sin(half) / np.where(ang > 0, ang, 1.0), 0.5)
    return np.concatenate([np.cos(half), k * theta], axis=-1)


def rotation_vector_matrix(theta) -> np.ndarray:
    """Rotation matrix exp([theta x]) of one rotation vector theta (3,), rad (Rodrigues)."""
    return quat_to_matrix(small_rotation_quat(np.asarray(theta, dtype=float)))


def quat_to_rotation_vector(q) -> np.ndarray:
    """Rotation vector (..., 3), rad, of unit quaternions (the inverse of small_rotation_quat;
    q and -q give the same vector)."""
    q = np.asarray(q, dtype=float)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(s, q[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(s > 0, ang / np.where(s > 0, s, 1.0), 2.0)
    return k * q[..., 1:]


# --- AF <-> SRF -------------------------------------------------------------------------------


def af_axes_in_srf(af_to_srf: dict | None = None) -> np.ndarray:
    """M with v_SRF = M v_AF: column j is the SRF unit vector of AF axis j.

    The mapping must be a proper signed permutation (each SRF axis once, det +1)."""
    mapping = GRACE_AF_TO_SRF if af_to_srf is None else af_to_srf
    M = np.zeros((3, 3))
    for j, ax in enumerate(_AF_AXES):
        if ax not in mapping:
            raise ValueError(f"af_to_srf: missing AF axis '{ax}' (expected keys x, y, z)")
        spec = str(mapping[ax]).strip().upper()
        sign = -1.0 if spec.startswith("-") else 1.0
        name = spec.lstrip("+-")
        if name not in ("X", "Y", "Z"):
            raise ValueError(f"af_to_srf.{ax}: {mapping[ax]!r} is not a signed SRF axis (e.g. '+Y')")
        M["XYZ".index(name), j] = sign
    if not np.array_equal(np.abs(M).sum(axis=0), np.ones(3)) or not np.array_equal(np.abs(M).sum(axis=1), np.ones(3)) \
            or round(float(np.linalg.det(M))) != 1:
        raise ValueError(f"af_to_srf: {dict(mapping)} is not a proper rotation (each SRF axis once, right-handed)")
    return M


def vector_srf_to_af(v_srf, af_to_srf: dict | None = None) -> np.ndarray:
    """Vector(s) (..., 3) from SRF to AF: v_AF = M^T v_SRF."""
    return np.asarray(v_srf, dtype=float) @ af_axes_in_srf(af_to_srf)


def vector_af_to_srf(v_af, af_to_srf: dict | None = None) -> np.ndarray:
    """Vector(s) (..., 3) from AF to SRF: v_SRF = M v_AF."""
    return np.asarray(v_af, dtype=float) @ af_axes_in_srf(af_to_srf).T


def srf_axis_in_af(axis_srf: str, af_to_srf: dict | None = None) -> str:
    """The AF axis name parallel to an SRF axis ("X" -> "z" for the GRACE mapping)."""
    M = af_axes_in_srf(af_to_srf)
    return _AF_AXES[int(np.argmax(np.abs(M["XYZ".index(axis_srf.upper())])))]
