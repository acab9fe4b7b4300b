"""JSON-ready numbers: NaN and infinity become ``None`` (null in estimate.json)."""

from __future__ import annotations

import numpy as np


def finite(x):
    """``float(x)``, or None when it is not a finite number.

    Parameters
    ----------
    x : object
        A number (Python or numpy scalar, one-element array) or anything else.

    Returns
    -------
    float or None
        ``float(x)``; None for NaN, ±inf, None and whatever ``float`` cannot convert.
    """
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return None if not np.isfinite(x) else x


def finite_list(a):
    """A flat list of :func:`finite` values.

    Parameters
    ----------
    a : array_like
        Numbers of any shape (flattened in C order); None entries become NaN, then None.

    Returns
    -------
    list of float or None
        One entry per element.
    """
    return [finite(v) for v in np.asarray(a, float).ravel()]


def finite_matrix(a):
    """A list of rows of :func:`finite` values.

    Parameters
    ----------
    a : array_like, shape (n, m)
        A matrix; None entries become NaN, then None.

    Returns
    -------
    list of list of float or None
        ``n`` rows of ``m`` entries.
    """
    return [[finite(v) for v in row] for row in np.asarray(a, float)]
