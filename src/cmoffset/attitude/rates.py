"""SCA1B angular rates and accelerations in AF, filtered like the ACC (paper section 2.2).

The SCA1B ω and ω̇ (:mod:`cmoffset.attitude.quaternions`) rotated SRF -> AF
(:func:`sca1b_rates_af`), band-passed with the event's cascade (:func:`filtered_sca1b_rates`),
time-aligned to the ACC by cross-correlating the band-passed ω̇
(:func:`sca1b_angular_acceleration_af`); the amplitude gain of the differenced rate
(:func:`differencing_gain`) and the ``sca1b`` section of the configuration (:func:`sca_config`).
"""

from __future__ import annotations

import logging

import numpy as np
import xarray as xr

from cmoffset.estimator import filters as flt
from cmoffset.config import with_defaults
from cmoffset.frames import AXES, srf_from_af_matrix
from cmoffset.estimator.kinematics import omega_products
from cmoffset.estimator.prepare import (
    PreparedEvent,
    prepared_view,
)
from cmoffset.attitude.quaternions import rates_at, time_lag

log = logging.getLogger(__name__)


def sca_config(cfg: dict) -> dict:
    """The ``sca1b`` section, the schema's defaults for the keys it does not set.

    The defaults live in the config schema only (:func:`cmoffset.config.with_defaults`).

    Parameters
    ----------
    cfg : dict
        The configuration.

    Returns
    -------
    dict
        ``enabled``, ``method``, ``max_lag_s``, ``poly_degree``, ``min_correlation``, ...
    """
    return with_defaults(cfg, "sca1b")


def sca1b_rates_af(sca_ds, time_acc, cfg: dict, lag_s: float = 0.0):
    """SCA1B ω and ω̇ in AF at the ACC epochs, the SCA1B time scale shifted by ``lag_s``.

    :func:`cmoffset.attitude.quaternions.rates_at` at SCA time = ACC time - ``lag_s``, rotated SRF
    -> AF (v_AF = Rᵀ v_SRF,
    R of ``af_to_srf``).

    Parameters
    ----------
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    time_acc : array_like, shape (n,)
        ACC epochs (GPS s).
    cfg : dict
        The configuration (``af_to_srf``, docs/frames.md).
    lag_s : float, optional
        Time-tag offset (s) subtracted from ``time_acc`` before the SCA1B rates are evaluated.

    Returns
    -------
    omega : ndarray, shape (n, 3)
        ω (rad/s), AF; NaN outside the SCA1B span.
    omega_dot : ndarray, shape (n, 3)
        ω̇ (rad/s²), AF; NaN outside the SCA1B span.
    """
    om, omd = rates_at(np.asarray(time_acc, float) - lag_s, sca_ds)
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    return om @ R, omd @ R  # v_AF = Rᵀ v_SRF, row-wise


def filtered_sca1b_rates(prep: PreparedEvent, sca_ds, cfg: dict, lag_s: float):
    """The SCA1B ω̇ and ω products in AF on the ACC epochs, band-passed like the ACC.

    :func:`sca1b_rates_af` at the prepared event's epochs (SCA time = ACC time - ``lag_s``),
    zero where SCA1B has no rate, through the event's cascade per segment (its detrending and
    zero phase).

    Parameters
    ----------
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`): ``time``,
        ``segments``, ``sos``, ``zero_phase``.
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    cfg : dict
        The configuration (``filters``, ``af_to_srf``).
    lag_s : float
        Time-tag offset (s), as in :func:`sca1b_rates_af`.

    Returns
    -------
    wd_f : ndarray, shape (time, 3)
        Band-passed ω̇ (rad/s², AF).
    pr_f : ndarray, shape (time, 6)
        Band-passed ω products (rad²/s², :func:`cmoffset.estimator.kinematics.omega_products`).
    ok : ndarray of bool, shape (time,)
        Where SCA1B gives a rate.
    """
    fc = flt.filter_config(cfg)
    om, omd = sca1b_rates_af(sca_ds, prep.time, cfg, lag_s)
    ok = np.all(np.isfinite(omd), axis=1)
    omd0 = np.where(ok[:, None], omd, 0.0)
    om0 = np.where(ok[:, None], om, 0.0)
    wd_f = flt.filter_segments(omd0, prep.segments, prep.sos, fc["detrend"], prep.zero_phase)
    pr_f = flt.filter_segments(omega_products(om0), prep.segments, prep.sos, fc["detrend"], prep.zero_phase)
    return wd_f, pr_f, ok


def differencing_gain(f_hz, dt_s: float = 1.0) -> np.ndarray:
    """Amplitude gain of a rate formed from attitude differences over Δt at the mid-epoch (eq. 6).

    sinc(f Δt) = sin(π f Δt) / (π f Δt): 1 - 1.1 % at 83 mHz and Δt = 1 s.

    Parameters
    ----------
    f_hz : float or array_like
        Frequency (Hz).
    dt_s : float, optional
        Differencing interval Δt (s), the SCA1B sampling (1 s).

    Returns
    -------
    ndarray
        The gain (dimensionless), shape of ``f_hz``.
    """
    return np.sinc(np.asarray(f_hz, float) * dt_s)


def sca1b_angular_acceleration_af(sca_ds, prepared, cfg: dict, times=None) -> xr.DataArray:
    """Band-passed SCA1B ω̇ in AF on the ACC epochs (time-aligned), filtered like the ACC's
    ω̇ — for comparisons such as the paper's Fig. 5.

    Parameters
    ----------
    sca_ds : xarray.Dataset
        SCA1B quaternions (:func:`cmoffset.io.read_sca1b`).
    prepared : xarray.Dataset
        The prepared event (:func:`cmoffset.estimator.prepare.prepare_event`, filtered.nc): its time
        grid, segments and filter.
    cfg : dict
        The configuration (``filters``, ``af_to_srf``, ``sca1b.max_lag_s``).
    times : array_like, optional
        Output epochs (nearest samples).

    Returns
    -------
    xarray.DataArray
        (time, axis) in rad/s², attrs ``time_lag_s`` (SCA1B behind ACC).
    """
    prep = prepared_view(prepared)
    wd0, _, ok = filtered_sca1b_rates(prep, sca_ds, cfg, 0.0)
    sel = ok & ~prep.bad
    max_lag = float(sca_config(cfg)["max_lag_s"])
    lag = time_lag(prep.omega_dot_f[sel], wd0[sel], prep.fs, max_lag) if sel.sum() > 100 else 0.0
    wd_f, _, ok = filtered_sca1b_rates(prep, sca_ds, cfg, -lag)
    wd_f[~ok] = np.nan
    da = xr.DataArray(wd_f, dims=("time", "axis"), coords={"time": prep.time, "axis": list(AXES)},
                      attrs={"units": "rad/s2", "frame": "AF", "time_lag_s": lag, "source": "SCA1B"})
    if times is not None:
        da = da.sel(time=np.asarray(times, float), method="nearest")
    return da
