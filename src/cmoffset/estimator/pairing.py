"""Records paired by their start times: windows with logged manoeuvres, bursts with log entries.

Apart from the detector so that what only pairs (the cross-check, the record of what is missing
in estimate.json) does not depend on how the windows were found.
"""

from __future__ import annotations

import numpy as np


def pair_by_start(starts_a, starts_b, tolerance_s: float) -> dict[int, int]:
    """Each a paired with at most one b and each b with at most one a: closest starts first.

    Parameters
    ----------
    starts_a, starts_b : sequence of float
        Start times (s); a NaN or None in ``starts_b`` pairs with nothing.
    tolerance_s : float
        Largest start difference of a pair (s).

    Returns
    -------
    dict of int to int
        Position in ``starts_a`` -> position in ``starts_b``.
    """
    b = [float("nan") if v is None else float(v) for v in starts_b]
    cand = sorted((abs(float(sa) - sb), i, j) for i, sa in enumerate(starts_a) for j, sb in enumerate(b)
                  if np.isfinite(sb))
    a_of, b_of = {}, {}
    for dt, i, j in cand:
        if dt < tolerance_s and i not in a_of and j not in b_of:
            a_of[i], b_of[j] = j, i
    return a_of
