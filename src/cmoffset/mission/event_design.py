"""The design of eq. 5 over the samples a solved event used, from its filtered.nc.

The samples of the event's ACC solution (:func:`used_samples`) and the ω̇ part of the design
matrix (:func:`angular_design_matrix`), shared by the calibrated offset
(:mod:`cmoffset.mission.calibrated_offset`) and the coupling (:mod:`cmoffset.mission.coupling`).
"""

from __future__ import annotations

import logging

import numpy as np


log = logging.getLogger(__name__)


def used_samples(filtered, estimate: dict) -> np.ndarray:
    """The samples of filtered.nc the event's ACC solution used (its windows, finite l and ω̇).

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc (``lin_acc_filtered``, ``ang_acc_filtered``, ``used``,
        ``window``; attrs ``windows_start``).
    estimate : dict
        Its estimate.json (``acc``: ``windows_used``).

    Returns
    -------
    ndarray of bool, shape (time,)
        True at the samples the ACC solution used.
    """
    acc = estimate["acc"]
    lin = np.asarray(filtered["lin_acc_filtered"].transpose("time", "axis").values, float)
    wd = np.asarray(filtered["ang_acc_filtered"].transpose("time", "axis").values, float)
    used = np.asarray(filtered["used"].values, bool)
    win = np.asarray(filtered["window"].values, int)
    starts = np.atleast_1d(np.asarray(filtered.attrs.get("windows_start", []), float))
    idx = [int(np.argmin(np.abs(starts - float(w["start"])))) for w in acc.get("windows_used", [])]
    return used & np.isin(win, idx) & np.all(np.isfinite(lin), axis=1) & np.all(np.isfinite(wd), axis=1)


def angular_design_matrix(omega_dot_af) -> np.ndarray:
    """The ω̇ part of eq. 5, A(ω̇) d = −ω̇ × d.

    The ω-quadratic terms are left out: with ω ≈ ω̇ T/4 inside a square wave of period T they are
    |ω|²/|ω̇| ≈ |ω̇| T²/16 ≈ 1.4e-5 · 9 ≈ 1e-4 of the ω̇ terms, and enter the calibration change
    ``d(K) − d(I)`` (a few µm) only at that relative level (< 1e-3 µm).

    Parameters
    ----------
    omega_dot_af : array_like, shape (n, 3)
        Angular acceleration (rad/s², AF).

    Returns
    -------
    ndarray, shape (n, 3, 3)
        A (1/s²): l (m/s²) = A d (m) per sample.
    """
    from cmoffset.estimator.kinematics import design_matrix

    wd = np.asarray(omega_dot_af, float)
    return design_matrix(None, wd, np.zeros((wd.shape[0], 6)))
