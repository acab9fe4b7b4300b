"""The attitude-based offset solution (paper §2.2): SCA1B ω̇ with the ACC linear accelerations.

:func:`sca1b_solution` chooses the estimator (``sca1b.method``): the parametric square-wave
model (:func:`cmoffset.attitude.parametric.parametric_solution`, the default) or the paper's
differenced rates (:func:`differenced_solution`); both go through the same filters, noise model
and solver as the ACC solution (:mod:`cmoffset.estimator`).
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.config import with_defaults
from cmoffset.estimator.prepare import (
    PreparedEvent,
    estimate_config,
    window_records,
)
from cmoffset.estimator.solution import solve
from cmoffset.attitude.conventions import convention_check
from cmoffset.attitude.parametric import parametric_solution
from cmoffset.attitude.quaternions import time_lag
from cmoffset.attitude.rates import differencing_gain, filtered_sca1b_rates, sca_config

log = logging.getLogger(__name__)


def sca1b_solution(prep: PreparedEvent, sca_ds, windows, cfg: dict) -> dict:
    """The attitude-based solution (paper §2.2): SCA1B ω̇ with the ACC linear accelerations.

    ``sca1b.method`` chooses the estimator: ``parametric`` (default;
    :func:`cmoffset.attitude.parametric.parametric_solution`,
    unbiased with a noisy star camera) or ``differenced`` (:func:`differenced_solution`: the
    paper's eq. 6 rates differentiated, corrected for the 1 s differencing gain at the manoeuvre
    frequency; errors in variables make it shrink toward zero when the attitude noise is tens of
    µrad).

    Parameters
    ----------
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`): time, lin_f (m/s², AF), masks,
        segments, fs, sos; optionally ``steps`` and ``noise_psd_fallback``.
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    windows : pandas.DataFrame or list of dict
        The sub-manoeuvres (kind, axis, start, stop in GPS s; :func:`cmoffset.estimator.windows.detect_windows`).
    cfg : dict
        The configuration (``sca1b``, ``estimate``, ``filters``, ``windows``, ``af_to_srf``).

    Returns
    -------
    dict
        The solution of :func:`cmoffset.estimator.solution.solve` (d in µm, AF and SRF, σ, covariance,
        status, ...) plus ``time_lag_s``, ``method`` and ``convention_check``, and the keys of the
        chosen method.
    """
    if str(sca_config(cfg)["method"]).lower() == "differenced":
        return differenced_solution(prep, sca_ds, window_records(windows), cfg)
    return parametric_solution(prep, sca_ds, window_records(windows), cfg)


def differenced_solution(prep: PreparedEvent, sca_ds, windows, cfg: dict) -> dict:
    """SCA1B solution from the rates of 1 s quaternion differences (eq. 6).

    ω and ω̇ from :func:`cmoffset.attitude.quaternions.rates_at` (splined to the ACC's 10 Hz
    epochs), time-aligned to the ACC by
    cross-correlation of the band-passed ω̇ over the windows
    (:func:`cmoffset.attitude.quaternions.time_lag` within
    ± ``sca1b.max_lag_s``; zero lag when fewer than 100 samples are usable), filtered like the ACC,
    ω̇ divided by the differencing gain sinc(f0 Δt) at f0 = 1 / ``windows.period_s`` (the
    band-passed ω̇ is the fundamental to within the cascade's suppression of the 3rd harmonic)
    and the ω products by its square; SCA1B coverage gaps are masked with ± ``estimate.guard_s``
    around them; then :func:`cmoffset.estimator.solution.solve`.

    Parameters
    ----------
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    windows : list of dict
        The sub-manoeuvres as records (:func:`cmoffset.estimator.prepare.window_records`).
    cfg : dict
        The configuration (``sca1b``, ``estimate``, ``filters``, ``windows``, ``af_to_srf``).

    Returns
    -------
    dict
        The solution of :func:`cmoffset.estimator.solution.solve` plus ``time_lag_s`` (s, SCA1B behind ACC),
        ``method`` ("differenced"), ``differencing_gain`` and ``convention_check``
        (:func:`cmoffset.attitude.conventions.convention_check`).
    """
    recs = windows
    fs = prep.fs
    t = prep.time
    max_lag = float(sca_config(cfg)["max_lag_s"])
    period = float(with_defaults(cfg, "windows")["period_s"])
    dt_sca = float(np.median(np.diff(np.asarray(sca_ds["time"].values, float))))
    gain = float(differencing_gain(1.0 / period, dt_sca))
    wd0, _, ok0 = filtered_sca1b_rates(prep, sca_ds, cfg, 0.0)
    inwin = np.zeros(t.size, bool)
    for w in recs:
        inwin |= (t >= w["start"]) & (t < w["stop"])
    sel = inwin & ok0 & ~prep.bad
    lag = time_lag(prep.omega_dot_f[sel], wd0[sel], fs, max_lag) if sel.sum() > 100 else 0.0
    # y(t) = x(t - lag): SCA ω̇ lags the ACC's by `lag`; shift the SCA series back
    wd_f, pr_f, ok = filtered_sca1b_rates(prep, sca_ds, cfg, -lag)
    wd_f, pr_f = wd_f / gain, pr_f / gain**2
    guard = float(estimate_config(cfg)["guard_s"])
    # SCA1B coverage gaps: mask them and the filter transients around them
    bad = prep.bad | ~ok
    if (~ok).any():
        from scipy import ndimage

        bad = bad | ndimage.binary_dilation(~ok, np.ones(2 * int(guard * fs) + 1, bool))
    prep2 = prep.but(bad=bad)
    sol = solve(prep2, prep.lin_f, wd_f, pr_f, recs, cfg)
    sol.pop("_nuisance_fit_f", None)
    sol["time_lag_s"] = float(lag)
    sol["method"] = "differenced"
    sol["differencing_gain"] = gain
    sol["convention_check"] = convention_check(prep2, wd_f, None, recs, cfg)
    log.info("SCA1B vs ACC time lag %.3f s", lag)
    return sol
