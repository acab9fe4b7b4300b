"""Frames and signs (docs/frames.md).

ACC1A is in the accelerometer frame AF; SCA1B, VCM and the trims are in the science
reference frame SRF. The default mapping is the GRACE convention
X_AF = Y_SRF, Y_AF = Z_SRF, Z_AF = X_SRF, given in config.yaml as
``af_to_srf: {x: "+Y", y: "+Z", z: "+X"}`` (AF axis -> the SRF axis it is parallel to).
"""

from __future__ import annotations

import numpy as np

from cmoffset.errors import ConfigError

AXES = ("x", "y", "z")
DEFAULT_AF_TO_SRF = {"x": "+Y", "y": "+Z", "z": "+X"}


def srf_from_af_matrix(af_to_srf: dict | None = None) -> np.ndarray:
    """Rotation matrix R with v_SRF = R @ v_AF (docs/frames.md).

    ``af_to_srf`` maps each AF axis to a signed SRF axis ("+Y", "-Z", ...); column j of R is the
    SRF direction of AF axis j. The GRACE convention (the default) X_AF = Y_SRF, Y_AF = Z_SRF,
    Z_AF = X_SRF gives R = [[0, 0, 1], [1, 0, 0], [0, 1, 0]].

    Parameters
    ----------
    af_to_srf : dict, optional
        ``{"x": "+Y", "y": "+Z", "z": "+X"}`` (config.yaml ``af_to_srf``); None for the default
        :data:`DEFAULT_AF_TO_SRF`.

    Returns
    -------
    ndarray, shape (3, 3)
        R, a proper rotation (signed permutation, det +1).

    Raises
    ------
    cmoffset.errors.ConfigError
        If an AF axis is missing, a value is not a signed SRF axis, or the mapping is not a proper
        rotation (an SRF axis used twice, or left-handed).
    """
    mapping = DEFAULT_AF_TO_SRF if af_to_srf is None else af_to_srf
    R = np.zeros((3, 3))
    for j, ax in enumerate(AXES):
        try:
            spec = str(mapping[ax]).strip().upper()
        except KeyError:
            raise ConfigError(f"af_to_srf: missing AF axis '{ax}' (expected keys x, y, z)") from None
        sign = -1.0 if spec.startswith("-") else 1.0
        name = spec.lstrip("+-")
        if name not in ("X", "Y", "Z"):
            raise ConfigError(f"af_to_srf.{ax}: '{mapping[ax]}' is not a signed SRF axis (expected e.g. '+Y')")
        R["XYZ".index(name), j] = sign
    if not np.allclose(R @ R.T, np.eye(3)) or np.linalg.det(R) < 0.5:
        raise ConfigError(f"af_to_srf: {dict(mapping)} is not a proper rotation (each SRF axis once, right-handed)")
    return R


def af_to_srf_vector(v_af, af_to_srf: dict | None = None) -> np.ndarray:
    """Vector(s) from AF to SRF: v_SRF = R v_AF.

    Parameters
    ----------
    v_af : array_like, shape (..., 3)
        Vectors in AF (any units).
    af_to_srf : dict, optional
        The AF -> SRF mapping (:func:`srf_from_af_matrix`); None for the default.

    Returns
    -------
    ndarray, shape (..., 3)
        The vectors in SRF.

    Raises
    ------
    cmoffset.errors.ConfigError
        If ``af_to_srf`` is not a valid mapping (:func:`srf_from_af_matrix`).
    """
    return np.asarray(v_af, dtype=float) @ srf_from_af_matrix(af_to_srf).T


def srf_to_af_vector(v_srf, af_to_srf: dict | None = None) -> np.ndarray:
    """Vector(s) from SRF to AF: v_AF = Rᵀ v_SRF.

    Parameters
    ----------
    v_srf : array_like, shape (..., 3)
        Vectors in SRF (any units).
    af_to_srf : dict, optional
        The AF -> SRF mapping (:func:`srf_from_af_matrix`); None for the default.

    Returns
    -------
    ndarray, shape (..., 3)
        The vectors in AF.

    Raises
    ------
    cmoffset.errors.ConfigError
        If ``af_to_srf`` is not a valid mapping (:func:`srf_from_af_matrix`).
    """
    return np.asarray(v_srf, dtype=float) @ srf_from_af_matrix(af_to_srf)


def af_to_srf_covariance(cov_af, af_to_srf: dict | None = None) -> np.ndarray:
    """Covariance from AF to SRF: R C Rᵀ.

    Parameters
    ----------
    cov_af : array_like, shape (3, 3)
        Covariance in AF (e.g. µm²).
    af_to_srf : dict, optional
        The AF -> SRF mapping (:func:`srf_from_af_matrix`); None for the default.

    Returns
    -------
    ndarray, shape (3, 3)
        The covariance in SRF, same units.

    Raises
    ------
    cmoffset.errors.ConfigError
        If ``af_to_srf`` is not a valid mapping (:func:`srf_from_af_matrix`).
    """
    R = srf_from_af_matrix(af_to_srf)
    return R @ np.asarray(cov_af, dtype=float) @ R.T
