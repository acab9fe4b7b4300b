"""Frames and signs checked on the data: the ACC angular channels against SCA1B.

:func:`convention_check` compares the band-passed ACC ω̇ with the SCA1B one per AF axis (gain,
correlation, lag); :func:`axis_convention_verdict` judges one axis against the correlation its
in-band SNR allows.
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.estimator import filters as flt
from cmoffset.frames import AXES, srf_from_af_matrix
from cmoffset.estimator.prepare import (
    PreparedEvent,
    estimate_config,
    noise_runs,
    select_windows,
)
from cmoffset.attitude.quaternions import time_lag
from cmoffset.attitude.rates import sca_config

log = logging.getLogger(__name__)


def convention_check(prep: PreparedEvent, wd_sca_f, var_sca_noise, recs, cfg: dict) -> dict:
    """Frames and signs checked on the data: the ACC angular channels against SCA1B.

    Over the windows' usable samples, per AF axis a: the in-band gain g_a = Σ x y / Σ y² (ACC ω̇ x
    over SCA1B ω̇ y, both band-passed alike; 1 when scales and signs agree) and the correlation ρ_a;
    and the lag maximising the cross-correlation summed over the axes (± ``sca1b.max_lag_s``; a
    sign error moves it by half a period, 6 s, to the limit).

    A correlation can only reach 0.9 where both series' in-band SNR allow it: with noise variances
    N_x (ACC: the filtered ω̇ outside the windows) and N_y (SCA1B: ``var_sca_noise`` per sample,
    or, when None, the same estimate from the SCA1B series outside the windows) and signal
    variances S = var - N, the expected correlation is ρ_exp = sqrt(S_x/(S_x+N_x) · S_y/(S_y+N_y)).
    The estimate scatters (Fisher z) by 1/sqrt(ν - 3), ν = 2 T (∫g²)² / ∫g⁴ the independent
    in-band values in T seconds (g the zero-phase power gain of the cascade). An axis is checked
    when z(ρ_exp) - 3/sqrt(ν - 3) > z(``sca1b.min_correlation``). An axis fails when its gain is
    below -0.5 while ρ differs from zero (|z(ρ)| > 3/sqrt(ν - 3)): nearer the -1 of a sign error
    than the 0 of an axis the SCA1B does not see. A checked axis also fails when ρ is below
    ``sca1b.min_correlation`` and nearer, in z, to an unrelated axis (ρ = 0: an axis error) than
    to ρ_exp (z(ρ) < z(ρ_exp) / 2). Both spare what is no convention error. The SCA1B ω̇ here is
    the parametric square-wave model, whose shape errors (turning field, gyroscopic terms) the
    noise-only ρ_exp leaves out: the harsh simulated mission gave ρ = 0.90 at ρ_exp = 0.95 on a
    consistent event. On a weak axis of a star-camera-only SCA1B, the ACC's angular
    misalignment (~0.5 mrad) leaks a strong roll in: ρ = -0.36 at ρ_exp = 0.13 with a gain of
    -0.03 on a consistent event.

    Parameters
    ----------
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`): ``omega_dot_f`` (the ACC's
        band-passed ω̇, rad/s², AF), masks, segments, sos, fs.
    wd_sca_f : ndarray, shape (time, 3)
        SCA1B ω̇ (rad/s², AF) band-passed like the ACC's, on the ACC epochs.
    var_sca_noise : ndarray, shape (time, 3) or None
        Noise variance ((rad/s²)²) of ``wd_sca_f`` per sample, or None to estimate it outside
        the windows.
    recs : list of dict
        The windows (:func:`cmoffset.estimator.prepare.window_records`).
    cfg : dict
        The configuration (``sca1b``, ``estimate``, ``af_to_srf``).

    Returns
    -------
    dict
        ``mismatch`` (list of reasons naming the axis; empty when the conventions agree),
        ``per_axis`` (axis_af, axis_srf, gain, correlation, expected_correlation, checked),
        ``max_lag_s``, ``min_correlation``, and either ``lag_s`` (s), ``lag_at_limit`` and
        ``independent_values`` (ν), or ``note`` when fewer than 100 samples are usable.
    """
    sc = sca_config(cfg)
    ec = estimate_config(cfg)
    fs = prep.fs
    t = prep.time
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    used, _, _ = select_windows(prep, recs, cfg)
    sel = np.zeros(t.size, bool)
    for w, sl, valid in used:
        sel[sl] |= valid
    sel &= np.all(np.isfinite(wd_sca_f), axis=1) & np.all(np.isfinite(prep.omega_dot_f), axis=1)
    out = {"max_lag_s": float(sc["max_lag_s"]), "min_correlation": float(sc["min_correlation"]),
           "per_axis": [], "mismatch": []}
    if sel.sum() < 100:
        out["mismatch"] = []
        out["note"] = "too few samples for the convention check"
        return out
    x = prep.omega_dot_f[sel]
    y = wd_sca_f[sel]
    max_lag = float(sc["max_lag_s"])
    lag = time_lag(x, y, fs, max_lag)
    out["lag_s"] = lag
    at_limit = abs(lag) >= max_lag - 1.0 / fs
    out["lag_at_limit"] = bool(at_limit)
    if at_limit:
        out["mismatch"].append(f"ACC/SCA1B angular cross-correlation peaks at the search limit "
                               f"({lag:+.1f} s of ±{max_lag:g} s): a sign or axis error")
    runs = noise_runs(prep, recs, float(ec["guard_s"]))
    xs = np.concatenate([prep.omega_dot_f[r] for r in runs]) if runs else np.zeros((0, 3))
    N_x = np.nanvar(xs, axis=0) if xs.shape[0] > 100 else np.full(3, np.nan)
    if var_sca_noise is None:
        ys = np.concatenate([wd_sca_f[r] for r in runs]) if runs else np.zeros((0, 3))
        N_y = np.nanvar(ys, axis=0) if ys.shape[0] > 100 else np.full(3, np.nan)
    else:
        N_y = np.mean(np.asarray(var_sca_noise)[sel], axis=0)
    f = np.linspace(1e-4, fs / 2, 20000)
    g = np.real(flt.cascade_response(prep.sos, f, fs, zero_phase=True))
    T = sel.sum() / fs
    nu = 2.0 * T * np.trapezoid(g**2, f) ** 2 / np.trapezoid(g**4, f)
    sd_z = 1.0 / np.sqrt(max(nu - 3.0, 1.0))
    out["independent_values"] = float(nu)
    z_min = np.arctanh(float(sc["min_correlation"]))
    for a in range(3):
        sxy = float(np.sum(x[:, a] * y[:, a]))
        sxx = float(np.sum(x[:, a] ** 2))
        syy = float(np.sum(y[:, a] ** 2))
        gain = sxy / syy if syy > 0 else float("nan")
        rho = sxy / np.sqrt(sxx * syy) if sxx > 0 and syy > 0 else float("nan")
        vx, vy = sxx / x.shape[0], syy / y.shape[0]
        Sx, Sy = max(vx - N_x[a], 0.0), max(vy - N_y[a], 0.0)
        rho_exp = float(np.sqrt(Sx / max(vx, 1e-300) * Sy / max(vy, 1e-300))) if np.isfinite(N_x[a] + N_y[a]) else float("nan")
        checked = bool(np.isfinite(rho_exp) and np.arctanh(min(rho_exp, 1 - 1e-12)) - 3 * sd_z > z_min)
        srf = "XYZ"[int(np.argmax(np.abs(R[:, a])))]
        rec = {"axis_af": AXES[a], "axis_srf": srf, "gain": gain, "correlation": rho,
               "expected_correlation": rho_exp, "checked": checked}
        out["per_axis"].append(rec)
        verdict = axis_convention_verdict(gain, rho, rho_exp, checked, sd_z, float(sc["min_correlation"]))
        if verdict:
            out["mismatch"].append(f"AF {AXES[a]} (SRF {srf}): {verdict}")
    return out


def axis_convention_verdict(gain: float, rho: float, rho_exp: float, checked: bool, sd_z: float,
                            min_correlation: float) -> str | None:
    """One AF axis of :func:`convention_check`: a sign or axis error, or none.

    A sign error: gain < -0.5 (nearer the -1 of a flipped axis than the 0 of an axis the SCA1B
    does not see) while ρ differs from zero (|z(ρ)| > 3 sd_z). An axis error, on a checked axis
    only: ρ below ``min_correlation`` and nearer, in Fisher z, to an unrelated axis (ρ = 0) than
    to the SNR's expectation (z(ρ) < z(ρ_exp) / 2).

    Parameters
    ----------
    gain : float
        In-band ACC/SCA1B angular gain Σxy/Σy².
    rho : float
        Their in-band correlation (NaN: none).
    rho_exp : float
        The correlation the two series' SNR allows (NaN: unknown).
    checked : bool
        Whether the SNR lets the axis reach ``min_correlation`` (see :func:`convention_check`).
    sd_z : float
        Standard deviation of the Fisher z of ρ, 1/sqrt(ν - 3).
    min_correlation : float
        ``sca1b.min_correlation``.

    Returns
    -------
    str or None
        The reason (without the axis name), or None when the axis shows no convention error.
    """
    z_rho = np.arctanh(max(min(rho, 1 - 1e-12), -1 + 1e-12)) if np.isfinite(rho) else -np.inf
    if np.isfinite(rho) and gain < -0.5 and abs(z_rho) > 3 * sd_z:
        return f"negative ACC/SCA1B angular gain {gain:.2f} (correlation {rho:.2f})"
    if checked and not rho >= min_correlation and z_rho < 0.5 * np.arctanh(min(rho_exp, 1 - 1e-12)):
        return (f"in-band ACC/SCA1B correlation {rho:.2f} < {min_correlation:g} (expected {rho_exp:.2f} "
                f"from the SNR), nearer an unrelated axis (0) than that")
    return None
