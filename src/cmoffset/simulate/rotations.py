"""Rotations of the simulator: quaternions and the AF <-> SRF axis mapping.

The simulator keeps its own rotation code (it must not share the estimator's frame or
attitude code, so that a sign or axis error in one is not mirrored in the other).

Quaternions: scalar first, Hamilton product, q = (cos(phi/2), sin(phi/2) e) for a rotation
by phi about the unit axis e. R(q) is the active rotation matrix of q: for the SCA1B
attitude (inertial <- SRF), v_inertial = R(q) v_SRF (docs/formats.md).

AF <-> SRF: the accelerometer frame AF is a signed permutation of SRF given as
``af_to_srf = {x: "+Y", y: "+Z", z: "+X"}`` (each AF axis -> the SRF axis it is parallel
to; the GRACE convention X_AF = Y_SRF, Y_AF = Z_SRF, Z_AF = X_SRF of docs/frames.md).
"""

from __future__ import annotations

import numpy as np

GRACE_AF_TO_SRF = {"x": "+Y", "y": "+Z", "z": "+X"}
_AF_AXES = ("x", "y", "z")


# --- quaternions (scalar first, Hamilton) --------------------------------------------------


def quat_mul(p, q):
    """Hamilton product p o q of quaternions (scalar first).

    The product composes rotations: R(p o q) = R(p) R(q), i.e. q is applied first.
    Leading dimensions broadcast.

    Parameters
    ----------
    p : array_like, shape (..., 4)
        Left quaternion(s), scalar first (w, x, y, z).
    q : array_like, shape (..., 4)
        Right quaternion(s), scalar first.

    Returns
    -------
    pq : ndarray, shape (..., 4)
        The Hamilton product p o q, scalar first (not renormalised).
    """
    p0, p1, p2, p3 = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    q0, q1, q2, q3 = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack([
        p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
        p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
        p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
        p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
    ], axis=-1)


def quat_conj(q):
    """Conjugate (w, -x, -y, -z) of quaternions; the inverse of a unit quaternion.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternion(s), scalar first.

    Returns
    -------
    q_conj : ndarray, shape (..., 4)
        The conjugate; equal to the inverse only when ``q`` has unit norm (it is not
        renormalised).
    """
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_to_matrix(q) -> np.ndarray:
    """Active rotation matrix R(q) of quaternions, with v_inertial = R(q) v_body.

    For the SCA1B attitude (inertial <- SRF) this is the matrix that maps SRF vectors to
    inertial ones (docs/formats.md). ``q`` is normalised first, so any non-zero
    quaternion is accepted; q and -q give the same matrix.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternion(s), scalar first (Hamilton convention).

    Returns
    -------
    R : ndarray, shape (..., 3, 3)
        Rotation matrices, one per quaternion.
    """
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def matrix_to_quat(R) -> np.ndarray:
    """Quaternion of a single rotation matrix (Shepperd's method).

    The branch (trace or largest diagonal element) is chosen for numerical stability; the
    sign is fixed so that the scalar part is non-negative. The inverse of
    `quat_to_matrix` for one matrix.

    Parameters
    ----------
    R : array_like, shape (3, 3)
        A proper rotation matrix (orthonormal, det +1); not checked. Stacks are not
        supported.

    Returns
    -------
    q : ndarray, shape (4,)
        Unit quaternion, scalar first, with q[0] >= 0.
    """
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
    """Quaternion of rotation vectors (the exact exponential map).

    A rotation vector theta = phi e (angle phi about the unit axis e) gives
    q = (cos(phi/2), sin(phi/2) e). Despite the name it is exact for any angle; the zero
    vector gives the identity (1, 0, 0, 0).

    Parameters
    ----------
    theta : array_like, shape (..., 3)
        Rotation vector(s), rad.

    Returns
    -------
    q : ndarray, shape (..., 4)
        Unit quaternion(s), scalar first.
    """
    theta = np.asarray(theta, dtype=float)
    ang = np.linalg.norm(theta, axis=-1, keepdims=True)
    half = 0.5 * ang
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(ang > 0, np.sin(half) / np.where(ang > 0, ang, 1.0), 0.5)
    return np.concatenate([np.cos(half), k * theta], axis=-1)


def rotation_vector_matrix(theta) -> np.ndarray:
    """Rotation matrix exp([theta ×]) of one rotation vector (Rodrigues' formula).

    Computed through `small_rotation_quat` and `quat_to_matrix`.

    Parameters
    ----------
    theta : array_like, shape (3,)
        Rotation vector, rad (angle times unit axis).

    Returns
    -------
    R : ndarray, shape (3, 3)
        The rotation matrix.
    """
    return quat_to_matrix(small_rotation_quat(np.asarray(theta, dtype=float)))


def quat_to_rotation_vector(q) -> np.ndarray:
    """Rotation vector of unit quaternions (the inverse of `small_rotation_quat`).

    q and -q give the same vector: the quaternion is first flipped to a non-negative scalar
    part, so the angle returned is in [0, pi]. The identity gives the zero vector.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion(s), scalar first.

    Returns
    -------
    theta : ndarray, shape (..., 3)
        Rotation vector(s), rad (angle times unit axis).
    """
    q = np.asarray(q, dtype=float)
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(s, q[..., :1])
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(s > 0, ang / np.where(s > 0, s, 1.0), 2.0)
    return k * q[..., 1:]


# --- AF <-> SRF -------------------------------------------------------------------------------


def af_axes_in_srf(af_to_srf: dict | None = None) -> np.ndarray:
    """Matrix M with v_SRF = M v_AF of an AF -> SRF axis mapping.

    Column j of M is the SRF unit vector of AF axis j (x, y, z). The mapping must be a
    proper signed permutation: each SRF axis used once and det M = +1. The GRACE default
    X_AF = Y_SRF, Y_AF = Z_SRF, Z_AF = X_SRF (docs/frames.md) is used when no mapping
    is given.

    Parameters
    ----------
    af_to_srf : dict, optional
        Each AF axis name ("x", "y", "z") -> the signed SRF axis it is parallel to, e.g.
        ``{"x": "+Y", "y": "+Z", "z": "+X"}`` (case and surrounding blanks are ignored).
        Default None: `GRACE_AF_TO_SRF`.

    Returns
    -------
    M : ndarray, shape (3, 3)
        Signed permutation matrix (entries 0 or ±1), v_SRF = M v_AF.

    Raises
    ------
    ValueError
        If an AF axis is missing, an entry is not a signed SRF axis name, or the mapping
        is not a proper rotation (an SRF axis used twice, or a left-handed triad).
    """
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
    """Rotate vector(s) from SRF to AF: v_AF = M^T v_SRF.

    Parameters
    ----------
    v_srf : array_like, shape (..., 3)
        Vector(s) in SRF (any unit; the unit is kept).
    af_to_srf : dict, optional
        AF -> SRF axis mapping, as in `af_axes_in_srf`; default None: the GRACE mapping.

    Returns
    -------
    v_af : ndarray, shape (..., 3)
        The same vector(s) in AF.

    Raises
    ------
    ValueError
        If ``af_to_srf`` is not a proper signed permutation (from `af_axes_in_srf`).
    """
    return np.asarray(v_srf, dtype=float) @ af_axes_in_srf(af_to_srf)


def vector_af_to_srf(v_af, af_to_srf: dict | None = None) -> np.ndarray:
    """Rotate vector(s) from AF to SRF: v_SRF = M v_AF.

    Parameters
    ----------
    v_af : array_like, shape (..., 3)
        Vector(s) in AF (any unit; the unit is kept).
    af_to_srf : dict, optional
        AF -> SRF axis mapping, as in `af_axes_in_srf`; default None: the GRACE mapping.

    Returns
    -------
    v_srf : ndarray, shape (..., 3)
        The same vector(s) in SRF.

    Raises
    ------
    ValueError
        If ``af_to_srf`` is not a proper signed permutation (from `af_axes_in_srf`).
    """
    return np.asarray(v_af, dtype=float) @ af_axes_in_srf(af_to_srf).T


def srf_axis_in_af(axis_srf: str, af_to_srf: dict | None = None) -> str:
    """The AF axis name parallel to an SRF axis ("X" -> "z" for the GRACE mapping).

    The sign of the mapping is dropped: only the parallel axis is returned.

    Parameters
    ----------
    axis_srf : str
        SRF axis name, "X", "Y" or "Z" (case-insensitive).
    af_to_srf : dict, optional
        AF -> SRF axis mapping, as in `af_axes_in_srf`; default None: the GRACE mapping.

    Returns
    -------
    axis_af : str
        The AF axis name, "x", "y" or "z".

    Raises
    ------
    ValueError
        If ``axis_srf`` is not one of X, Y, Z, or ``af_to_srf`` is not a proper signed
        permutation (from `af_axes_in_srf`).
    """
    M = af_axes_in_srf(af_to_srf)
    return _AF_AXES[int(np.argmax(np.abs(M["XYZ".index(axis_srf.upper())])))]
