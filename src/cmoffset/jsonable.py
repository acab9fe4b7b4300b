"""JSON-ready numbers: NaN and infinity become ``None`` (null in estimate.json)."""

from __future__ import annotations

import numpy as np


def finite(x):
    """``float(x)``, or None when it is not a finite number."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return None if not np.isfinite(x) else x


def finite_list(a):
    """A flat list of :func:`finite` values."""
    return [finite(v) for v in np.asarray(a, float).ravel()]


def finite_matrix(a):
    """A list of rows of :func:`finite` values."""
    return [[finite(v) for v in row] for row in np.asarray(a, float)]
