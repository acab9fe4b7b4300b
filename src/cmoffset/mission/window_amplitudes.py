"""Per sub-manoeuvre: the ACC and SCA1B square-wave amplitudes the angular calibration compares.

β_w, the amplitude of the band-passed ACC ω̇ on the filtered square-wave basis
(:func:`filtered_square_wave_basis`, :func:`acc_window_amplitudes`, its covariance from the
in-window residual autocovariance, :func:`acc_noise_autocovariance`), and y_w, the SCA1B attitude
model's amplitude mapped SRF -> AF (:func:`sca_window_amplitudes_af`); paired per window by
:func:`window_amplitude_pairs` (eq. cal-1 of :mod:`cmoffset.mission.calibration`).
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.estimator import filters as flt
from cmoffset.estimator import noise
from cmoffset.config import with_defaults
from cmoffset.frames import srf_from_af_matrix
from cmoffset.estimator.signal_model import square_wave_torque_basis
from cmoffset.mission.angular_scale import sca_snr_expected

log = logging.getLogger(__name__)


def filtered_square_wave_basis(t, start: float, stop: float, period_s: float, sos, fs_hz: float,
                               zero_phase: bool = True, pad_s: float = 600.0) -> np.ndarray:
    """The two square-wave ω̇ shapes of a sub-manoeuvre band-passed by the cascade.

    The unit square wave and its linear amplitude drift
    (:func:`cmoffset.estimator.signal_model.square_wave_torque_basis`), filtered on a grid of its own
    (``fs_hz``, the window ± ``pad_s``, no detrending) and interpolated to ``t``: the shapes
    vanish outside the window, so any support that holds the cascade's impulse response
    (≈ 100 s at a 30 mHz high-pass) gives the response the event's filtering gives.

    Parameters
    ----------
    t : array_like, shape (n,)
        Output epochs (GPS s).
    start, stop : float
        The window (GPS s).
    period_s : float
        Square-wave period (s).
    sos : ndarray, shape (n_sections, 6)
        The Butterworth cascade (:func:`cmoffset.estimator.filters.butterworth_cascade`).
    fs_hz : float
        Sampling rate of the filtering grid (Hz), the ACC's.
    zero_phase : bool, optional
        Forward-backward filtering, as the event's.
    pad_s : float, optional
        Support of the filtering grid on each side of the window (s).

    Returns
    -------
    ndarray, shape (n, 2)
        The band-passed unit shapes (dimensionless).
    """
    tg = np.arange(start - pad_s, stop + pad_s, 1.0 / fs_hz)
    B = square_wave_torque_basis(tg, start, stop, period_s)
    Bf = flt.filter_segments(B, [slice(0, tg.size)], sos, "none", zero_phase)
    t = np.asarray(t, float)
    return np.column_stack([np.interp(t, tg, Bf[:, j]) for j in range(2)])


def acc_noise_autocovariance(omega_dot_f, outside, fs_hz: float, max_lag_s: float = 60.0) -> np.ndarray:
    """Autocovariance γ_a(τ) of the band-passed ACC ω̇ noise, per AF axis.

    From the samples ``outside`` every window's response (:func:`cmoffset.estimator.noise.residual_autocovariance`),
    τ = 0 .. ``max_lag_s``.

    Parameters
    ----------
    omega_dot_f : array_like, shape (n, 3)
        Band-passed ACC ω̇ (rad/s², AF); non-finite samples are left out.
    outside : array_like of bool, shape (n,)
        Samples away from every window's response.
    fs_hz : float
        Sampling rate (Hz).
    max_lag_s : float, optional
        Largest lag (s).

    Returns
    -------
    ndarray, shape (L + 1, 3)
        γ_a(τ) (rad²/s⁴), L = round(``max_lag_s`` fs).
    """
    wd = np.asarray(omega_dot_f, float)
    out = np.asarray(outside, bool) & np.all(np.isfinite(wd), axis=1)
    L = int(round(max_lag_s * fs_hz))
    return np.column_stack([noise.residual_autocovariance(np.where(out, wd[:, a], 0.0), out, L)
                            for a in range(3)])


def acc_window_amplitudes(omega_dot_f, valid, basis_f, gamma):
    """Square-wave amplitude β of the band-passed ACC ω̇ in one window, per AF axis, and its variance.

    Least squares ω̇_f,a(t) = β_a0 b0(t) + β_a1 b1(t) over the usable samples (``basis_f`` from
    :func:`filtered_square_wave_basis`). Var(β) = (XᵀX)⁻¹ M (XᵀX)⁻¹ with
    M = Σ_τ γ_a(τ) Σ_k X_k X_(k+τ)ᵀ and γ_a the noise autocovariance measured outside the windows
    (:func:`acc_noise_autocovariance`): the band-passed noise is correlated over ~1/(2 · 0.14 Hz).
    Not the in-window residuals: they hold the part of the true ω̇ that the two shapes do not
    describe (slowly turning field, gyroscopic and gravity-gradient torques), ~0.7 % of the
    signal, deterministic and orthogonal to the basis, which does not scatter β.

    Parameters
    ----------
    omega_dot_f : array_like, shape (n, 3)
        Band-passed ACC ω̇ of the window's samples (rad/s², AF).
    valid : array_like of bool, shape (n,)
        Usable samples (the others are set to zero).
    basis_f : array_like, shape (n, 2)
        The band-passed unit shapes at those samples.
    gamma : array_like, shape (L + 1, 3)
        Noise autocovariance per AF axis (rad²/s⁴), lags 0 .. L samples.

    Returns
    -------
    beta : ndarray, shape (3,)
        β0, the square-wave amplitude (rad/s², AF).
    var_beta : ndarray, shape (3,)
        Its variance (rad²/s⁴).
    """
    X = np.asarray(basis_f, float)
    wd = np.asarray(omega_dot_f, float)
    v = np.asarray(valid, bool)
    Xv = np.where(v[:, None], X, 0.0)
    XtX_inv = np.linalg.inv(Xv.T @ Xv)
    g = np.asarray(gamma, float)
    G = noise.lagged_gram(Xv, g.shape[0] - 1)
    beta, var = np.zeros(3), np.zeros(3)
    for a in range(3):
        coef = XtX_inv @ (Xv.T @ np.where(v, wd[:, a], 0.0))
        L = min(g.shape[0], G.shape[0])
        Gs = np.tensordot(g[1:L, a], G[1:L], axes=(0, 0))
        M = g[0, a] * G[0] + Gs + Gs.T
        C = XtX_inv @ M @ XtX_inv
        beta[a], var[a] = coef[0], C[0, 0]
    return beta, var


def sca_window_amplitudes_af(window_fit: dict, R) -> tuple[np.ndarray, np.ndarray]:
    """SCA1B square-wave amplitude of one window in AF, and its variance.

    y_AF = Rᵀ α_SRF, its variance (R²)ᵀ σ²_SRF (independent per SRF axis: the attitude fit is per
    axis). A ``None`` amplitude or σ becomes NaN.

    Parameters
    ----------
    window_fit : dict
        One entry of ``sca1b.window_fits`` of estimate.json: ``amp_srf_rad_s2``,
        ``sigma_amp_srf_rad_s2`` (3 values each, SRF).
    R : array_like, shape (3, 3)
        v_SRF = R v_AF (:func:`cmoffset.frames.srf_from_af_matrix`).

    Returns
    -------
    y : ndarray, shape (3,)
        Amplitude (rad/s², AF).
    var_y : ndarray, shape (3,)
        Its variance (rad²/s⁴).
    """
    a = np.array([np.nan if v is None else v for v in window_fit["amp_srf_rad_s2"]], float)
    s = np.array([np.nan if v is None else v for v in window_fit["sigma_amp_srf_rad_s2"]], float)
    R = np.asarray(R, float)
    return R.T @ a, (R.T**2) @ s**2


def window_amplitude_pairs(filtered, estimate: dict, cfg: dict) -> list[dict]:
    """(β_w, C_β, y_w, C_y) of every window of one event: the data of eq. cal-1.

    Only the windows that both the ACC solution (``acc.windows_used``) and the SCA1B attitude model
    (``sca1b.window_fits``) used, with at least 100 samples and a finite, positive SCA1B variance.
    The ACC noise autocovariance comes from the samples more than 90 s from every window, up to
    ``estimate.hac_lag_s``; the cascade is rebuilt from ``filters`` at 10 Hz.

    Parameters
    ----------
    filtered : xarray.Dataset
        The event's filtered.nc (:func:`cmoffset.estimator.prepare.prepare_event`): ``ang_acc_filtered``,
        ``used``, ``window``, attrs ``windows_start`` / ``windows_stop``.
    estimate : dict
        Its estimate.json.
    cfg : dict
        The configuration (``filters``, ``estimate``, ``windows``, ``af_to_srf``).

    Returns
    -------
    list of dict
        Per window: ``event_id``, ``start`` (GPS s), ``kind``, ``beta_af`` (3,) and
        ``var_beta_af`` (3,) (rad/s², rad²/s⁴), ``y_af`` and ``var_y_af`` (SCA1B, AF), ``snr_sca``
        (max over the axes of |y|/σ_y, observed) and ``snr_sca_expected``
        (:func:`cmoffset.mission.angular_scale.sca_snr_expected`, the selection's). Empty when the
        event has no SCA1B window fits or no
        ``ang_acc_filtered``.
    """
    sca = (estimate or {}).get("sca1b") or {}
    acc = (estimate or {}).get("acc") or {}
    fits = sca.get("window_fits") or []
    if not fits or "ang_acc_filtered" not in filtered:
        return []
    ec = with_defaults(cfg, "estimate")
    period = float(with_defaults(cfg, "windows")["period_s"])
    # the filter the event was prepared with (filtered.nc's attrs), not one rebuilt from cfg
    fs = float(filtered.attrs["sampling_hz"])
    sos = np.asarray(filtered.attrs["sos"], float).reshape(-1, 6)
    zp = bool(int(filtered.attrs["zero_phase"]))
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    t = np.asarray(filtered["time"].values, float)
    wd = np.asarray(filtered["ang_acc_filtered"].transpose("time", "axis").values, float)
    used = np.asarray(filtered["used"].values, bool)
    win = np.asarray(filtered["window"].values, int)
    starts = np.atleast_1d(np.asarray(filtered.attrs.get("windows_start", []), float))
    stops = np.atleast_1d(np.asarray(filtered.attrs.get("windows_stop", []), float))
    acc_starts = [float(w["start"]) for w in acc.get("windows_used", [])]
    # noise: samples at least ``response_s`` from every window (the cascade's response to
    # the square wave has decayed by then: its 30 mHz high-pass rings for ~1-2 cycles)
    response_s = 90.0
    outside = np.ones(t.size, bool)
    for a_, b_ in zip(starts, stops):
        outside &= (t < a_ - response_s) | (t > b_ + response_s)
    gamma = acc_noise_autocovariance(wd, outside, fs, float(ec["hac_lag_s"]))
    out = []
    for f in fits:
        i = np.flatnonzero(np.abs(starts - float(f["start"])) < 1e-3)
        if i.size != 1 or not any(abs(s - float(f["start"])) < 1e-3 for s in acc_starts):
            continue
        i = int(i[0])
        sel = np.flatnonzero(win == i)
        if sel.size < 100:
            continue
        sl = slice(sel[0], sel[-1] + 1)
        basis = filtered_square_wave_basis(t[sl], starts[i], stops[i], period, sos, fs, zp)
        beta, var_beta = acc_window_amplitudes(wd[sl], used[sl], basis, gamma)
        y, var_y = sca_window_amplitudes_af(f, R)
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(var_y)) and np.all(var_y > 0)):
            continue
        out.append({"event_id": estimate.get("event_id"), "start": starts[i], "kind": f.get("kind"),
                    "beta_af": beta, "var_beta_af": var_beta, "y_af": y, "var_y_af": var_y,
                    "snr_sca": float(np.max(np.abs(y) / np.sqrt(var_y))),
                    "snr_sca_expected": sca_snr_expected(beta, var_y)})
    return out
