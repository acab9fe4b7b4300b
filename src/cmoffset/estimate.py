"""Centre-of-mass offset from the filtered accelerations (paper section 3.1, eq. 5-10).

Result of :func:`estimate_event` (estimate.json), per method ("acc", "sca1b"): d_af_um,
d_srf_um; sigma_srf_um (honest: sandwich/HAC from the residuals' autocovariance, noise
only), sigma_paper_srf_um (eq. 9-10, as in the paper), sigma_scale_srf_um (systematic
budget of ACC scale-factor errors, ``estimate.scale_factor_sigma``), sigma_total_srf_um
(both), cov_srf_um2, crb_srf_um (Cramér–Rao bound), chi2 (residuals over the noise variance
outside the windows), dof, sigma0, n_samples, status ("ok" | "underdetermined: x (SRF)" |
"failed: ..."), identifiability (from the Fisher information less the share that the ACC
angular noise alone would give: ``basis``, ``sigma_eigen_af_um``, ``regressor_noise_fraction``),
windows_used / windows_dropped (with reason) / windows_masked (with reason),
residual_rms_per_window (with the residual test against the noise outside the windows:
chi2_over_dof_af, dof_af, p_value), transitions (steps of the linear accelerations: t0,
duration, amplitude, the bias each would leave if ignored, the action: nuisance regressor,
windows dropped or none needed; the affected windows_used entries carry them too); sca1b also
time_lag_s, method, window_fits, the EIV-corrected d with sigma_linear_noise / sigma_attitude,
crb_srf_um (joint ACC linear + SCA1B bound) and convention_check (lag, per AF axis gain,
correlation, expected correlation, checked). The event: status "convention_mismatch" and a
reason naming the axis when the ACC angular channels and SCA1B disagree in sign, axis or
timing; angular_gain_acc_over_sca1b per AF axis.

Model (eq. 1-4): the linear acceleration caused by the calibration manoeuvre is
``l = -ω̇ × d - ω × (ω × d) = A(ω, ω̇) d`` (eq. 5), in AF. Processing of one event:

1. Short gaps (<= ``filters.bridge_max_s``) bridged, longer gaps split the data into
   segments (:mod:`cmoffset.filters`); attitude-thruster pulses detected as robust outliers
   of the linear and angular accelerations and, by default (``estimate.pulse_action:
   bridge``), replaced by interpolation in the raw data before filtering, so that they do
   not ring through the filters into any window; ``drop`` drops every window whose
   feeding stretch (window ± ``estimate.guard_s``) holds a pulse instead.
2. Linear and angular accelerations detrended and band-passed (the same cascade);
   ω = running integral of the band-passed ω̇ per segment, detrended (zero mean within the
   band; :func:`angular_rate`), optionally plus the orbital rate about SRF Y.
3. Columns of A: the ω̇ terms are the band-passed ω̇ themselves, the quadratic ω terms
   are products of ω that are passed through the same cascade — so that, the filter being
   linear and time-invariant, ``F(a) = F(A) d`` holds for any phase response.
4. Weighted least squares over all samples of all windows (eq. 7, P from
   ``estimate.weights_af``), σ0 (eq. 10), the paper's covariance (eq. 9), the sandwich
   (HAC) covariance that accounts for the residuals' correlation (reported as sigma), the
   Cramér–Rao bound from the noise PSD outside the windows, and identifiability checks.
"""

from __future__ import annotations

import logging
import math
import time as _time
from pathlib import Path

import numpy as np
import xarray as xr

from . import filters as flt
from . import noise
from .errors import ConfigError
from .frames import AXES, srf_from_af_matrix

log = logging.getLogger(__name__)

_PAIRS = {(0, 0): 0, (1, 1): 1, (2, 2): 2, (0, 1): 3, (0, 2): 4, (1, 2): 5}
ORBITAL_RATE_RAD_S = 2 * math.pi / 5650.0  # ~ GRACE-FO at ~490 km


# ---------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------
def estimate_config(cfg: dict) -> dict:
    """The ``estimate`` section with defaults."""
    e = dict(cfg.get("estimate", {}) or {})
    e.setdefault("weights_af", [0.01, 1.0, 1.0])
    e.setdefault("sigma", "hac")
    e.setdefault("robust", False)
    e.setdefault("huber_k", 1.345)
    e.setdefault("guard_s", 120.0)
    e.setdefault("min_windows", 1)
    e.setdefault("hac_lag_s", 60.0)
    e.setdefault("hac_taper", "parzen")
    e.setdefault("pulse_action", "bridge")  # bridge | drop | none
    e.setdefault("min_window_fraction", 0.5)
    e.setdefault("min_rel_eig", 1e-6)
    e.setdefault("max_sigma_um", 100.0)
    e.setdefault("step_action", "regress")  # regress | drop | none
    e.setdefault("step_window_s", 60.0)
    e.setdefault("step_k_sigma", 8.0)
    e.setdefault("step_max_bias_sigma", 0.1)
    e.setdefault("step_shape_terms", 3)
    e.setdefault("residual_test", "drop")  # drop | report
    e.setdefault("residual_p_value", 1e-3)
    e.setdefault("min_rel_info", 1e-3)
    e.setdefault("orbital_rate_srf_y_rad_s", 0.0)
    e.setdefault("psd_nperseg", 2048)
    e.setdefault("crb_min_gain", 0.01)
    e.setdefault("scale_factor_sigma", 0.006)
    if str(e["sigma"]).lower() not in ("hac", "paper"):
        raise ConfigError(f"estimate.sigma: {e['sigma']!r} (expected hac | paper)")
    if str(e["pulse_action"]).lower() not in ("bridge", "drop", "none"):
        raise ConfigError(f"estimate.pulse_action: {e['pulse_action']!r} (expected bridge | drop | none)")
    if str(e["step_action"]).lower() not in ("regress", "drop", "none"):
        raise ConfigError(f"estimate.step_action: {e['step_action']!r} (expected regress | drop | none)")
    if str(e["residual_test"]).lower() not in ("drop", "report"):
        raise ConfigError(f"estimate.residual_test: {e['residual_test']!r} (expected drop | report)")
    if str(e["hac_taper"]).lower() not in noise.TAPERS:
        raise ConfigError(f"estimate.hac_taper: {e['hac_taper']!r} (expected one of {noise.TAPERS})")
    return e


# ---------------------------------------------------------------------------------------
# the equations
# ---------------------------------------------------------------------------------------
def angular_rate(omega_dot_filtered, fs_hz: float, detrend_kind: str = "linear") -> np.ndarray:
    """ω from the band-passed ω̇ (time, 3) of one contiguous segment.

    Trapezoidal running integral (relative error (π f Δt)²/3 ≈ 2e-4 at 83 mHz, 10 Hz), then
    detrended: the band-passed ω̇ has no power below ~30 mHz, so the integration constant
    and any drift are not part of the manoeuvre signal (ω zero-mean within the band). The
    ACC's ω̇ carries no orbital rate (see :func:`estimate_event` for the option)."""
    wd = np.asarray(omega_dot_filtered, float)
    dt = 1.0 / fs_hz
    w = np.zeros_like(wd)
    if wd.shape[0] > 1:
        w[1:] = np.cumsum(0.5 * (wd[1:] + wd[:-1]) * dt, axis=0)
    return flt.detrend(w, detrend_kind, axis=0)


def omega_products(omega) -> np.ndarray:
    """The six products ω_i ω_j (time, 6) in the order xx, yy, zz, xy, xz, yz."""
    w = np.asarray(omega, float)
    return np.column_stack([w[:, i] * w[:, j] for (i, j) in _PAIRS])


def design_matrix(omega, omega_dot, products=None) -> np.ndarray:
    """Design matrix A of eq. 5 per sample, (time, 3, 3), with l = A d = -ω̇×d - ω×(ω×d).

    ``omega``, ``omega_dot``: (time, 3) in one frame. ``products`` (time, 6; xx, yy, zz, xy,
    xz, yz) replaces ω_i ω_j when given — the band-passed products, so that the columns of A
    are the filtered regressors."""
    wd = np.atleast_2d(np.asarray(omega_dot, float))
    W = omega_products(np.atleast_2d(omega)) if products is None else np.atleast_2d(np.asarray(products, float))
    xx, yy, zz, xy, xz, yz = (W[:, i] for i in range(6))
    dx, dy, dz = wd[:, 0], wd[:, 1], wd[:, 2]
    A = np.empty((wd.shape[0], 3, 3))
    A[:, 0, 0] = yy + zz
    A[:, 0, 1] = dz - xy
    A[:, 0, 2] = -(xz + dy)
    A[:, 1, 0] = -(xy + dz)
    A[:, 1, 1] = xx + zz
    A[:, 1, 2] = dx - yz
    A[:, 2, 0] = dy - xz
    A[:, 2, 1] = -(yz + dx)
    A[:, 2, 2] = xx + yy
    return A


def _weights(P, n: int) -> np.ndarray:
    P = np.asarray(P, float)
    if P.ndim == 1:
        P = np.diag(P)
    if P.ndim == 2:
        P = np.broadcast_to(P, (n, 3, 3))
    if P.shape != (n, 3, 3):
        raise ValueError(f"weights: shape {P.shape} (expected (3,), (3, 3) or ({n}, 3, 3))")
    return P


def normal_matrix(A, P) -> np.ndarray:
    """N = Aᵀ P A summed over the per-sample 3x3 blocks (eq. 7)."""
    A = np.asarray(A, float)
    return np.einsum("kai,kab,kbj->ij", A, _weights(P, A.shape[0]), A)


def weighted_least_squares(A, l, P):
    """d = (Aᵀ P A)⁻¹ Aᵀ P l (eq. 7) over stacked per-sample blocks.

    ``A`` (time, 3, m), ``l`` (time, 3), ``P`` diag weights (3,), a (3, 3) or per-sample
    (time, 3, 3) matrix (eq. 8). Returns (d (m,), N (m, m))."""
    A = np.asarray(A, float)
    l = np.asarray(l, float)
    Pk = _weights(P, A.shape[0])
    N = np.einsum("kai,kab,kbj->ij", A, Pk, A)
    b = np.einsum("kai,kab,kb->i", A, Pk, l)
    return np.linalg.solve(N, b), N


def unit_weight_sigma(A, l, P, d) -> float:
    """σ0 = sqrt((l - A d)ᵀ P (l - A d) / (n - m)) (eq. 10), n observations, m unknowns."""
    A = np.asarray(A, float)
    e = np.asarray(l, float) - np.einsum("kaj,j->ka", A, d)
    Pk = _weights(P, A.shape[0])
    n = e.size
    m = A.shape[2]
    return float(np.sqrt(np.einsum("ka,kab,kb->", e, Pk, e) / max(n - m, 1)))


def covariance(N, sigma0: float) -> np.ndarray:
    """σ_d² = (Aᵀ P A)⁻¹ σ0² (eq. 9)."""
    return np.linalg.inv(N) * sigma0**2


def information_identifiability(F, max_sigma_m: float, F_noise=None):
    """Eigen-decomposition of the Fisher information F (1/m², Whittle, noise PSD outside the
    windows): (eigenvalues, eigenvectors, undetermined, noise_fraction).

    Along eigenvector v_k the data give σ_k = 1/sqrt(λ_k). ``F_noise``: the part of F that the
    regressors' own noise would produce (:func:`cmoffset.noise.regressor_noise_fisher`);
    r_k = v_kᵀ F_noise v_k / λ_k is the errors-in-variables attenuation of the estimate along
    v_k. A direction is undetermined when more than half of its information is regressor
    noise (r_k > 1/2: the estimate along it would be shrunk by more than half) or when the
    manoeuvre's own information leaves σ > ``max_sigma_m`` (``estimate.max_sigma_um``: the
    a priori knowledge of the CoM, which the trims keep within ~100 µm of the proof mass —
    data that know less add nothing); a component is undetermined when more than half of its
    unit vector lies in such directions. Information, not window kinds: a roll-only event
    leaves the roll axis undetermined because the data hold no manoeuvre information along
    it; a weak but real ω̇ about another axis determines it."""
    F = 0.5 * (np.asarray(F, float) + np.asarray(F, float).T)
    lam, V = np.linalg.eigh(F)
    Fn = np.zeros_like(F) if F_noise is None else np.asarray(F_noise, float)
    noise_part = np.einsum("ik,ij,jk->k", V, Fn, V)
    r = noise_part / np.maximum(lam, 1e-300)
    signal = lam - noise_part
    null = (r > 0.5) | (signal < 1.0 / max_sigma_m**2)
    frac = (V[:, null] ** 2).sum(axis=1) if null.any() else np.zeros(F.shape[0])
    return lam, V, frac > 0.5, r


def identifiability(N, min_rel_eig: float = 1e-6):
    """Eigen-decomposition of the normal matrix: (eigenvalues, eigenvectors, undetermined).

    A direction is undetermined when its eigenvalue is below ``min_rel_eig`` times the
    largest; a component is undetermined when more than half of its unit vector lies in
    those directions. Never inverts N."""
    N = 0.5 * (np.asarray(N, float) + np.asarray(N, float).T)
    lam, V = np.linalg.eigh(N)
    lmax = lam.max() if lam.size and lam.max() > 0 else 1.0
    null = lam < min_rel_eig * lmax
    frac = (V[:, null] ** 2).sum(axis=1) if null.any() else np.zeros(N.shape[0])
    return lam, V, frac > 0.5


# ---------------------------------------------------------------------------------------
# preparing an event's data
# ---------------------------------------------------------------------------------------
def _acc_arrays(acc_ds):
    ds = acc_ds.transpose("time", "axis")
    if "axis" in ds.coords:
        ds = ds.sel(axis=list(AXES))
    t = np.asarray(ds["time"].values, float)
    return t, np.asarray(ds["lin_acc"].values, float), np.asarray(ds["ang_acc"].values, float)


def _window_records(windows) -> list[dict]:
    if windows is None:
        return []
    if hasattr(windows, "to_dict"):
        recs = windows.to_dict("records")
    else:
        recs = list(windows)
    out = []
    for r in recs:
        out.append({"kind": str(r.get("kind", "")), "axis": str(r.get("axis", "")),
                    "start": float(r["start"]), "stop": float(r["stop"]),
                    "score": _f(r.get("score", float("nan")))})
    return sorted(out, key=lambda r: r["start"])


def prepare_acc(acc_ds, cfg: dict, windows=None) -> dict:
    """Bridge gaps and pulses, band-pass, integrate: everything the estimate needs.

    Returns a dict of arrays on the (bridged) 10 Hz grid: time, lin_f, omega_dot_f, omega,
    products_f, bad (bridged | pulse | filter edge), segments, pulses (list of intervals),
    fs."""
    fc = flt.filter_config(cfg)
    ec = estimate_config(cfg)
    fs = float(acc_ds.attrs.get("sampling_hz", 10.0))
    t, lin, ang = _acc_arrays(acc_ds)
    t, both, bridged = flt.bridge_short_gaps(t, np.column_stack([lin, ang]), fs, float(fc["bridge_max_s"]))
    segments = flt.contiguous_segments(t, fs, acc_ds.attrs.get("gap_starts", ()), acc_ds.attrs.get("gap_stops", ()))
    pulse = np.zeros(t.size, bool)
    mtq = np.zeros_like(both)   # the MTQ square-wave model inside the windows (pulses are found on the rest)
    action = str(ec["pulse_action"]).lower()
    period = float((cfg.get("windows", {}) or {}).get("period_s", 12.0))
    if action != "none":
        for seg in segments:
            pulse[seg], mtq[seg] = flt.detect_pulses_against_mtq(
                t[seg], both[seg], windows or [], fs, period, float(fc["pulse_k_mad"]),
                float(fc["pulse_median_s"]), float(fc["pulse_margin_s"]), fc["pulse_edge_span_s"],
                int(fc["pulse_trend_degree"]), linear_columns=(0, 1, 2))
    pulses = flt.pulse_intervals(t, pulse)
    if pulses:
        log.info("%d attitude-thruster pulse(s) detected", len(pulses))
    if action == "bridge" and pulse.any():
        # bridged on the remainder, the square wave added back: a pulse on a torquer edge is
        # replaced by the edge, not by a straight line across it
        both = flt.bridge_flagged(both - mtq, pulse, segments) + mtq
    sos = flt.butterworth_cascade(fc["cascade"], fs)
    zp = bool(fc["zero_phase"])
    filt = flt.filter_segments(both, segments, sos, fc["detrend"], zp)
    lin_f, wd_f = filt[:, :3], filt[:, 3:]
    omega = np.full_like(wd_f, np.nan)
    for seg in segments:
        omega[seg] = angular_rate(wd_f[seg], fs)
    rate = float(ec["orbital_rate_srf_y_rad_s"])
    if rate:
        omega = omega + np.array([0.0, rate, 0.0]) @ srf_from_af_matrix(cfg.get("af_to_srf"))
    prod_f = flt.filter_segments(omega_products(omega), segments, sos, fc["detrend"], zp)
    bad = bridged | pulse | flt.edge_mask(t, segments, float(ec["guard_s"]))
    delay = 0.0 if zp else flt.group_delay_s(sos, 1.0 / period, fs)
    return {"delay_s": delay, "time": t, "lin_f": lin_f, "omega_dot_f": wd_f, "omega": omega, "products_f": prod_f,
            "bad": bad, "bridged": bridged, "pulse": pulse, "segments": segments, "pulses": pulses,
            "fs": fs, "sos": sos, "zero_phase": zp}


def _f(x):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return None if not np.isfinite(x) else x


def _fl(a):
    return [_f(v) for v in np.asarray(a, float).ravel()]


def _fm(a):
    return [[_f(v) for v in row] for row in np.asarray(a, float)]


def select_windows(prep: dict, windows, cfg: dict):
    """Per window: its sample slice and usable mask, or a drop reason; masked notes.

    Returns (used, dropped, masked): used = list of (record, slice, valid)."""
    ec = estimate_config(cfg)
    t = prep["time"]
    guard = float(ec["guard_s"])
    used, dropped, masked = [], [], []
    # a causal filter delays the manoeuvre's response by its group delay at f0: take the
    # observations from the delayed stretch (zero phase: no shift)
    shift = prep.get("delay_s", 0.0)
    for w in _window_records(windows):
        i0 = int(np.searchsorted(t, w["start"] + shift, "left"))
        i1 = int(np.searchsorted(t, w["stop"] + shift, "left"))
        n_nom = int(round((w["stop"] - w["start"]) * prep["fs"]))
        if i1 - i0 < 2:
            dropped.append({**w, "reason": "no ACC1A data in the window"})
            continue
        sl = slice(i0, i1)
        valid = ~prep["bad"][sl] & np.all(np.isfinite(prep["lin_f"][sl]), axis=1)
        feed = [p for p in prep["pulses"] if p[1] >= w["start"] - guard and p[0] <= w["stop"] + guard]
        if feed and str(ec["pulse_action"]).lower() == "drop":
            dropped.append({**w, "reason": f"{len(feed)} thruster pulse(s) within ±{guard:g} s "
                                           f"(first at {feed[0][0]:.1f} s), estimate.pulse_action=drop"})
            continue
        frac = valid.sum() / max(n_nom, 1)
        if frac < float(ec["min_window_fraction"]):
            why = []
            if prep["bridged"][sl].any():
                why.append("bridged gap samples")
            if (prep["bad"][sl] & ~prep["bridged"][sl] & ~prep["pulse"][sl]).any():
                why.append(f"filter transients of a data gap within {guard:g} s")
            if prep["pulse"][sl].any():
                why.append("thruster pulses")
            if i1 - i0 < n_nom * float(ec["min_window_fraction"]):
                why.append("missing data")
            dropped.append({**w, "reason": f"only {100 * frac:.0f}% usable samples ("
                                           + ", ".join(why or ["data gap"]) + ")"})
            continue
        notes = []
        if feed:
            offs = []
            for p in feed:
                if p[1] < w["start"]:
                    offs.append(f"{w['start'] - p[1]:.1f} s before")
                elif p[0] > w["stop"]:
                    offs.append(f"{p[0] - w['stop']:.1f} s after")
                else:
                    offs.append("inside")
            notes.append(f"{len(feed)} thruster pulse(s) bridged before filtering ({', '.join(offs)})")
        nbad = int((~valid).sum())
        if nbad:
            notes.append(f"{nbad} samples masked (pulses, bridged gaps or filter transients)")
        if notes:
            masked.append({**w, "reason": "; ".join(notes), "n_masked": nbad})
        used.append((w, sl, valid))
    for d in dropped:
        log.warning("window %s %.1f-%.1f dropped: %s", d["kind"], d["start"], d["stop"], d["reason"])
    for m in masked:
        log.info("window %s %.1f-%.1f: %s", m["kind"], m["start"], m["stop"], m["reason"])
    return used, dropped, masked


# ---------------------------------------------------------------------------------------
# non-stationary stretches: steps of the linear accelerations (eclipse transitions)
# ---------------------------------------------------------------------------------------
def step_kernel(half_width: int) -> np.ndarray:
    """Least-squares step amplitude over ±``half_width`` samples: the row of (XᵀX)⁻¹Xᵀ for the
    step H(u) (H(0) = 1/2) in the local model a + b u + c H(u), u = -n..n (a level and a slope
    removed: a smooth drag or gravity-gradient variation, even with curvature, projects
    nothing onto the antisymmetric H - 1/2). Applied as a correlation, it gives c at every sample."""
    u = np.arange(-half_width, half_width + 1, dtype=float)
    X = np.column_stack([np.ones_like(u), u / half_width, 0.5 * (1.0 + np.sign(u))])  # H(0) = 1/2
    return np.linalg.solve(X.T @ X, X.T)[2]


def transition_shape(t, t0: float, duration_s: float) -> np.ndarray:
    """A smoothed unit step centred on ``t0``: 0.5 (1 + tanh(2 (t - t0) / duration)) (10-90 %
    in 1.1 x duration). The sunlit fraction across the penumbra has this form: the solar disk
    is occulted progressively by the Earth's limb; entry and exit differ only in sign."""
    return 0.5 * (1.0 + np.tanh(2.0 * (np.asarray(t, float) - t0) / max(duration_s, 1e-3)))


def fit_transition(t, x, t_peak: float, half_s: float, noise_sd) -> dict:
    """Centre, duration and per-axis amplitude of a step of the raw linear accelerations ``x``
    (time, 3) near ``t_peak``: least squares of a + b (t - t_peak) + c transition_shape(t; t0, τ)
    per axis over ±``half_s``, (t0, τ) on a grid (t0 within ±15 s by 0.1 s, τ 0.1-40 s),
    minimising the residual sum of squares weighted by each axis's white noise."""
    sel = (t >= t_peak - half_s) & (t <= t_peak + half_s)
    ts, xs = t[sel], x[sel]
    u = (ts - t_peak) / half_s
    w = 1.0 / np.maximum(np.asarray(noise_sd, float), 1e-300) ** 2
    best = (np.inf, None)

    def rss(t0, tau):
        X = np.column_stack([np.ones_like(u), u, transition_shape(ts, t0, tau)])
        coef, *_ = np.linalg.lstsq(X, xs, rcond=None)
        r = xs - X @ coef
        return float(np.sum(np.sum(r**2, axis=0) * w)), coef[2]

    for tau in (0.1, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 14.0, 20.0, 28.0, 40.0):
        for t0 in t_peak + np.arange(-15.0, 15.01, 0.5):
            val, c = rss(t0, tau)
            if val < best[0]:
                best = (val, (t0, tau, c))
    t0, tau, c = best[1]
    for t1 in t0 + np.arange(-0.5, 0.51, 0.1):  # refine the centre, then the duration
        for tau1 in tau * np.array([0.7, 0.85, 1.0, 1.2, 1.4]):
            val, c1 = rss(t1, tau1)
            if val < best[0]:
                best = (val, (t1, tau1, c1))
    t0, tau, c = best[1]
    return {"t0": float(t0), "duration_s": float(tau), "amp_af_m_s2": np.asarray(c, float)}


def detect_transitions(prep: dict, acc_ds, cfg: dict) -> list[dict]:
    """Steps or ramps of the raw linear accelerations (eclipse entry/exit: SRP changes by a few
    1e-8 m/s² within ~10 s), found on the data the filters see (gaps and pulses bridged).

    Per segment the step statistic c(t) (:func:`step_kernel` over ±``estimate.step_window_s``,
    on the data low-passed below the manoeuvre band) is scaled per axis by its robust spread (1.4826 MAD over the segment: steps are rare); a
    transition is a local maximum of z(t) = sqrt(Σ_a (c_a / s_a)²) above
    ``estimate.step_k_sigma`` (a Gaussian z of 3 axes exceeds 8 with probability ~1e-13 per
    independent value, ~ T / (2 step_window_s) of them per segment). Each is then fitted for
    centre, duration and amplitude (:func:`fit_transition`) and its band-passed shape (the
    same detrend and cascade as the data) is kept for the nuisance regressor."""
    ec = estimate_config(cfg)
    fc = flt.filter_config(cfg)
    fs = prep["fs"]
    t = prep["time"]
    _, lin_raw, _ = _acc_arrays(acc_ds)
    t_raw = np.asarray(acc_ds.transpose("time", "axis")["time"].values, float)
    lin = np.column_stack([np.interp(t, t_raw, lin_raw[:, a]) for a in range(3)])
    if prep["pulse"].any():
        lin = flt.bridge_flagged(lin, prep["pulse"], prep["segments"])
    half = int(round(float(ec["step_window_s"]) * fs))
    k = step_kernel(half)
    # the search runs below f_lp = 1 / (4 T) (21 mHz for the 12 s square wave): the sub-
    # manoeuvres' linear signal (a square wave at 1/T and its harmonics, with sidebands
    # 1/180 s from them) has nothing there, a step keeps its 1/f spectrum
    from scipy.signal import butter, fftconvolve, sosfiltfilt

    period = float((cfg.get("windows", {}) or {}).get("period_s", 12.0))
    lp = butter(4, 1.0 / (4.0 * period), btype="lowpass", output="sos", fs=fs)
    out = []
    for seg in prep["segments"]:
        n = seg.stop - seg.start
        if n < 4 * half:
            continue
        x = lin[seg]
        x_lp = sosfiltfilt(lp, flt.detrend(x, "linear", axis=0), axis=0)
        c = np.column_stack([fftconvolve(x_lp[:, a], k[::-1], mode="same") for a in range(3)])
        c[:half] = 0.0
        c[-half:] = 0.0
        core = c[half:-half]
        s = 1.4826 * np.median(np.abs(core - np.median(core, axis=0)), axis=0)
        s = np.where(s > 0, s, np.inf)
        z = np.sqrt(np.sum((c / s) ** 2, axis=1))
        cand = np.nonzero(z > float(ec["step_k_sigma"]))[0]
        noise_sd = 1.4826 * np.median(np.abs(np.diff(x, axis=0)), axis=0) / np.sqrt(2.0)
        while cand.size:
            i = cand[np.argmax(z[cand])]
            tt = t[seg]
            fit = fit_transition(tt, x, float(tt[i]), float(ec["step_window_s"]), noise_sd)
            g = transition_shape(t, fit["t0"], fit["duration_s"])
            g_f = np.zeros(t.size)
            g_f[seg] = flt.filter_segments(g[seg][:, None], [slice(0, n)], prep["sos"], fc["detrend"],
                                           prep["zero_phase"])[:, 0]
            out.append({**fit, "z": float(z[i]), "shape_f": g_f})
            cand = cand[np.abs(cand - i) > 2 * half]
    if out:
        log.info("%d step(s) of the linear accelerations (eclipse transitions?) at %s", len(out),
                 ", ".join(f"{o['t0']:.1f}" for o in out))
    return sorted(out, key=lambda o: o["t0"])


# ---------------------------------------------------------------------------------------
# the solution of one method
# ---------------------------------------------------------------------------------------
def _noise_runs(prep, windows, guard):
    """Contiguous runs of good filtered samples away from all windows (± guard) and from every
    step of the linear accelerations (± guard + its duration: its band-passed transient is
    not noise)."""
    t = prep["time"]
    ok = ~prep["bad"] & np.all(np.isfinite(prep["lin_f"]), axis=1)
    for w in _window_records(windows):
        ok &= ~((t >= w["start"] - guard) & (t <= w["stop"] + guard))
    for st in prep.get("steps") or []:
        ok &= ~(np.abs(t - st["t0"]) <= guard + st["duration_s"])
    runs = []
    for seg in prep["segments"]:
        o = ok[seg]
        if not o.any():
            continue
        d = np.diff(np.concatenate([[0], o.astype(int), [0]]))
        for a, b in zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]):
            runs.append(slice(seg.start + a, seg.start + b))
    return runs


def _huber_weights(e, scale, k):
    r = np.abs(e) / np.where(scale > 0, scale, np.inf)
    return np.where(r <= k, 1.0, k / np.maximum(r, 1e-300))


def solve(prep: dict, lin_f, omega_dot_f, products_f, windows, cfg: dict, residual_test: bool = False,
          _drop: dict | None = None) -> dict:
    """WLS solution and its statistics for one method (acc or sca1b) on prepared data.

    Non-stationary stretches: each step of the linear accelerations in ``prep["steps"]``
    (:func:`detect_transitions`) is weighed by the bias it would leave in d if ignored,
    δd = N⁻¹ Σ Aᵀ P (c g_f) over each window (c its fitted amplitude, g_f its band-passed
    shape), in units of the Cramér–Rao σ; above ``estimate.step_max_bias_sigma`` the step is a
    nuisance regressor (``estimate.step_action: regress``: three columns c_a g_f e_a, fitted
    with d, so σ includes it) or the window is dropped (``drop``). ``residual_test`` (the ACC
    solution): a window whose residual variance on an axis is inconsistent with the noise
    PSD outside the windows (χ²_ν / ν, ν = 2 T (∫S)² / ∫S² independent values, p below
    ``estimate.residual_p_value`` / (3 n_windows)) is dropped and the solution redone once
    (``estimate.residual_test: drop``) or only reported (``report``)."""
    ec = estimate_config(cfg)
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    fs = prep["fs"]
    used, dropped, masked = select_windows(prep, windows, cfg)
    _drop = dict(_drop or {})
    if _drop:
        for w, sl, valid in [u for u in used if u[0]["start"] in _drop]:
            dropped.append({**w, "reason": _drop[w["start"]]})
        used = [u for u in used if u[0]["start"] not in _drop]
    p_diag = np.asarray(ec["weights_af"], float)
    if p_diag.shape != (3,) or np.any(p_diag <= 0):
        raise ConfigError(f"estimate.weights_af: {ec['weights_af']} (expected three positive weights)")
    out = _empty_solution(dropped, masked)
    if len(used) < int(ec["min_windows"]) or not used:
        out["status"] = f"failed: {len(used)} usable window(s) (estimate.min_windows={ec['min_windows']})"
        return out
    blocks = []
    for w, sl, valid in used:
        A = design_matrix(None, omega_dot_f[sl], products_f[sl])
        blocks.append((w, sl, valid, A, lin_f[sl], omega_dot_f[sl]))
    A_all = np.concatenate([b[3][b[2]] for b in blocks])
    l_all = np.concatenate([b[4][b[2]] for b in blocks])
    n_samples = A_all.shape[0]
    Pk = np.broadcast_to(np.diag(p_diag), (n_samples, 3, 3)).copy()
    N = normal_matrix(A_all, Pk)
    # the noise PSD outside the windows: the information in the data (Whittle Fisher) decides
    # what is determined, and gives the Cramér–Rao bound
    runs = _noise_runs(prep, [b[0] for b in blocks] + [d for d in dropped], float(ec["guard_s"]))
    f_psd, S_psd, n_psd_seg = noise.psd_from_runs(lin_f, runs, fs, int(ec["psd_nperseg"]))
    if S_psd is None and prep.get("noise_psd_fallback") is not None:
        f_psd, S_psd = prep["noise_psd_fallback"]
        log.info("CRB from the given noise PSD (too little filtered data outside the windows)")
    gain_min = float(ec["crb_min_gain"])
    band_cache = {}

    def band(f):  # the DFT grids repeat (one per window length): cache the cascade's gain
        key = (f.size, float(f[-1]) if f.size else 0.0)
        if key not in band_cache:
            g = np.abs(flt.cascade_response(prep["sos"], np.maximum(f, 1e-6), fs, zero_phase=True))
            band_cache[key] = g >= gain_min
        return band_cache[key]

    F = np.zeros((3, 3))
    if S_psd is not None:
        # the regressors' own noise (ACC angular channels outside the windows, band-passed)
        # would count as information: subtract its expectation (errors in variables)
        F_reg = np.zeros((3, 3))
        for w, sl, valid, A, l_w, wd_w in blocks:
            F += noise.whittle_fisher(A, valid, f_psd, S_psd, fs, band)
            Fr = noise.regressor_noise_fisher(omega_dot_f, runs, valid, f_psd, S_psd, fs, band)
            if Fr is not None:
                F_reg += Fr
        lam, V, undet, r_noise = information_identifiability(F, float(ec["max_sigma_um"]) * 1e-6, F_reg)
        ident_basis = "fisher"
    else:
        lam, V, undet = identifiability(N, float(ec["min_rel_eig"]))
        r_noise = None
        ident_basis = "relative_eigenvalue"
    det_idx = np.nonzero(~undet)[0]
    out["identifiability"] = _identifiability_report(blocks, p_diag, N, lam, V, undet, R,
                                                     float(ec["min_rel_info"]), ident_basis)
    if r_noise is not None:
        out["identifiability"]["regressor_noise_fraction"] = _fl(r_noise)
    if det_idx.size == 0:
        out["status"] = "underdetermined: x, y, z"
        return out
    m = det_idx.size
    # eclipse transitions: the bias each would leave in d if ignored, per window
    steps = prep.get("steps") or []
    step_action = str(ec["step_action"]).lower()
    nuis, transitions, win_steps = [], [], {}
    if steps and step_action != "none":
        Ns = N[np.ix_(det_idx, det_idx)]
        sig_ref = None
        if S_psd is not None:
            try:
                sig_ref = np.sqrt(np.diag(np.linalg.inv(F[np.ix_(det_idx, det_idx)])))
            except np.linalg.LinAlgError:
                sig_ref = None
        drop_now = {}
        for st in steps:
            rec = {"t0": st["t0"], "duration_s": st["duration_s"], "amp_af_m_s2": _fl(st["amp_af_m_s2"]),
                   "z": st["z"], "windows": []}
            relevant = False
            max_ratio = 0.0
            for w, sl, valid, A, l_w, wd_w in blocks:
                r_w = np.asarray(st["amp_af_m_s2"])[None, :] * st["shape_f"][sl][:, None]
                if sig_ref is not None:
                    Av = A[valid][:, :, det_idx]
                    bias = np.linalg.solve(Ns, np.einsum("kai,a,ka->i", Av, p_diag, r_w[valid]))
                    ratio = float(np.max(np.abs(bias) / sig_ref))
                else:  # no noise PSD: weigh the transient against the window's own signal
                    ratio = float(np.sqrt(np.mean(r_w[valid] ** 2)) / max(np.sqrt(np.mean(l_w[valid] ** 2)), 1e-300))
                max_ratio = max(max_ratio, ratio)
                if ratio > float(ec["step_max_bias_sigma"]):
                    relevant = True
                    rec["windows"].append({"start": w["start"], "kind": w["kind"], "bias_if_ignored_sigma": ratio})
                    if step_action == "drop":
                        drop_now[w["start"]] = (f"eclipse-like step of the linear accelerations at {st['t0']:.1f} s "
                                                f"({st['duration_s']:.1f} s): would bias d by {ratio:.1f} sigma, "
                                                "estimate.step_action=drop")
            rec["max_bias_if_ignored_sigma"] = _f(max_ratio)
            rec["action"] = ("none needed (no window within reach)" if not relevant else
                             "nuisance regressor" if step_action == "regress" else "windows dropped")
            if relevant and step_action == "regress":
                # the fitted shape and its first time derivatives (band-passed): their
                # amplitudes absorb, to first order, errors of the fitted centre and duration
                # and the real profile's difference from a tanh
                g = st["shape_f"]
                for _ in range(int(ec["step_shape_terms"])):
                    nuis.append(g)
                    g = np.gradient(g) * fs
            for wr in rec["windows"]:
                win_steps.setdefault(wr["start"], []).append({"t0": st["t0"], "action": rec["action"],
                                                             "bias_if_ignored_sigma": wr["bias_if_ignored_sigma"]})
            transitions.append(rec)
        if drop_now:
            sol = solve(prep, lin_f, omega_dot_f, products_f, windows, cfg, residual_test, {**_drop, **drop_now})
            sol["transitions"] = transitions
            return sol
    q = 3 * len(nuis)

    def nuisance(sl):  # (time, 3 axes, q): column 3 j + a is g_f of step j on axis a
        X = np.zeros((sl.stop - sl.start, 3, q))
        for j, g in enumerate(nuis):
            for a in range(3):
                X[:, a, 3 * j + a] = g[sl]
        return X

    Ad = np.concatenate([A_all[:, :, det_idx], np.concatenate([nuisance(b[1])[b[2]] for b in blocks])], axis=2)
    d_sub, N_sub = weighted_least_squares(Ad, l_all, Pk)
    # optional Huber re-weighting (IRLS on the per-axis residuals)
    if ec["robust"]:
        for _ in range(10):
            e = l_all - np.einsum("kaj,j->ka", Ad, d_sub)
            scale = 1.4826 * np.median(np.abs(e - np.median(e, axis=0)), axis=0)
            hw = _huber_weights(e, scale[None, :], float(ec["huber_k"]))
            Pk = np.einsum("ka,ab->kab", hw, np.diag(p_diag))
            d_new, N_sub = weighted_least_squares(Ad, l_all, Pk)
            if np.allclose(d_new, d_sub, rtol=1e-8, atol=1e-12):
                d_sub = d_new
                break
            d_sub = d_new
    sigma0 = unit_weight_sigma(Ad, l_all, Pk, d_sub)
    cov_paper_sub = covariance(N_sub, sigma0)
    # sandwich (HAC) covariance
    N_inv = np.linalg.inv(N_sub)
    meat = np.zeros_like(N_sub)
    lag = int(round(float(ec["hac_lag_s"]) * fs))
    res_rms = []
    chi_num = np.zeros(3)
    var_out = None
    if runs:
        xs = np.concatenate([lin_f[r] for r in runs])
        if xs.shape[0] > 10:
            var_out = np.var(xs, axis=0)
    off = 0
    J_lin = np.zeros((m + q, 3))
    J_ang = np.zeros((m + q, 3))
    zeros6 = None
    F_ext = np.zeros((m + q, m + q))
    resid_tests = []
    for w, sl, valid, A, l, wd in blocks:
        Aw = np.concatenate([A[:, :, det_idx], nuisance(sl)], axis=2)
        pw = Pk[off: off + int(valid.sum())]
        off += int(valid.sum())
        e = l - np.einsum("kaj,j->ka", Aw, d_sub)
        e = np.where(valid[:, None], e, 0.0)
        Pfull = np.zeros((Aw.shape[0], 3, 3))
        Pfull[valid] = pw
        B = np.einsum("kai,kab->kbi", Aw, Pfull)  # (time, axis b, m): column b of A^T P
        meat += noise.sandwich_meat(B, e, valid, lag, ec["hac_taper"])
        # scale-factor sensitivities: a relative error s_a of the linear axis a scales l_a,
        # one of the angular axis b scales the ω̇_b terms of A (first order)
        Av, pv = Aw[valid], Pfull[valid]
        fit = np.einsum("kaj,j->ka", Av, d_sub)
        for a in range(3):
            dl = np.zeros_like(fit)
            dl[:, a] = fit[:, a]
            J_lin[:, a] += np.einsum("kai,kab,kb->i", Av, pv, dl)
            wd_b = np.zeros((int(valid.sum()), 3))
            wd_b[:, a] = wd[valid, a]
            if zeros6 is None or zeros6.shape[0] != wd_b.shape[0]:
                zeros6 = np.zeros((wd_b.shape[0], 6))
            dA = np.concatenate([design_matrix(None, wd_b, zeros6)[:, :, det_idx],
                                 np.zeros((wd_b.shape[0], 3, q))], axis=2)
            J_ang[:, a] -= np.einsum("kai,kab,kbj,j->i", Av, pv, dA, d_sub)
        rms = np.sqrt(np.sum(e**2, axis=0) / max(valid.sum(), 1))
        rr = {"kind": w["kind"], "start": w["start"], "stop": w["stop"],
              "rms_af_m_s2": _fl(rms), "n_samples": int(valid.sum())}
        if var_out is not None:
            chi_num += np.sum(e**2, axis=0) / var_out
            if S_psd is not None:
                # residual variance against the noise outside the windows: ν = 2 T (∫S)² / ∫S²
                T_w = valid.sum() / fs
                nu = 2.0 * T_w * np.trapezoid(S_psd, f_psd, axis=0) ** 2 / np.trapezoid(S_psd**2, f_psd, axis=0)
                ratio = np.sum(e**2, axis=0) / max(valid.sum(), 1) / var_out
                from scipy.stats import chi2 as _chi2

                pv = _chi2.sf(nu * ratio, nu)
                rr.update({"chi2_over_dof_af": _fl(ratio), "dof_af": _fl(nu), "p_value": _f(float(np.min(pv)))})
                resid_tests.append((w, float(np.min(pv)), ratio, nu))
        res_rms.append(rr)
        if S_psd is not None and q:
            F_ext += noise.whittle_fisher(Aw, valid, f_psd, S_psd, fs, band)
    # a window inconsistent with the noise (a transient the step search missed): drop, redo once
    p_thr = float(ec["residual_p_value"]) / max(3 * len(blocks), 1)
    flagged = [(w, pv, ratio, nu) for w, pv, ratio, nu in resid_tests if pv < p_thr]
    if (residual_test and flagged and str(ec["residual_test"]).lower() == "drop"
            and len(blocks) - len(flagged) >= int(ec["min_windows"])):
        more = {w["start"]: (f"residuals inconsistent with the noise outside the windows (chi2/dof "
                             f"{', '.join(f'{r:.2f}' for r in ratio)} for dof {', '.join(f'{v:.0f}' for v in nu)}, "
                             f"p = {pv:.1e} < {p_thr:.1e}): a non-stationary stretch")
                for w, pv, ratio, nu in flagged}
        sol = solve(prep, lin_f, omega_dot_f, products_f, windows, cfg, False, {**_drop, **more})
        sol["transitions"] = transitions or sol.get("transitions", [])
        return sol
    cov_hac_sub = (N_inv @ meat @ N_inv)[:m, :m]
    cov_paper_sub = cov_paper_sub[:m, :m]
    sf_sig = float(ec["scale_factor_sigma"])
    J_lin, J_ang = (N_inv @ J_lin)[:m], (N_inv @ J_ang)[:m]
    cov_sf_sub = sf_sig**2 * (J_lin @ J_lin.T + J_ang @ J_ang.T)
    nuis_sub = d_sub[m:]
    d_sub = d_sub[:m]

    def embed(C):
        full = np.full((3, 3), np.nan)
        full[np.ix_(det_idx, det_idx)] = C
        return full

    d_af = np.full(3, np.nan)
    d_af[det_idx] = d_sub
    cov_paper = embed(cov_paper_sub)
    cov_hac = embed(cov_hac_sub)
    cov_rep = cov_hac if str(ec["sigma"]).lower() == "hac" else cov_paper
    to_srf = lambda C: R @ np.nan_to_num(C) @ R.T  # noqa: E731
    und_srf = np.abs(R) @ undet.astype(float) > 0.5
    cov_srf = to_srf(cov_rep)
    cov_srf[und_srf, :] = np.nan
    cov_srf[:, und_srf] = np.nan
    sig_srf = np.sqrt(np.diag(cov_srf))
    sig_sf_srf = np.sqrt(np.diag(to_srf(embed(cov_sf_sub))))
    sig_sf_srf[und_srf] = np.nan
    sig_tot_srf = np.sqrt(sig_srf**2 + sig_sf_srf**2)
    sig_paper_srf = np.sqrt(np.diag(to_srf(cov_paper)))
    sig_paper_srf[und_srf] = np.nan
    crb_srf = np.full(3, np.nan)
    if S_psd is not None:
        Fs = F[np.ix_(det_idx, det_idx)]
        try:
            crb_sub = np.linalg.inv(F_ext)[:m, :m] if q else np.linalg.inv(Fs)
            crb_srf = np.sqrt(np.diag(to_srf(embed(crb_sub))))
            crb_srf[und_srf] = np.nan
        except np.linalg.LinAlgError:
            pass
    d_srf = R @ np.nan_to_num(d_af)
    d_srf[und_srf] = np.nan
    und_af = np.abs(R).T @ und_srf.astype(float) > 0.5
    d_af[und_af] = np.nan
    sig_af = np.sqrt(np.diag(cov_rep))
    sig_af[und_af] = np.nan
    out.update({
        "d_af_um": _fl(d_af * 1e6), "d_srf_um": _fl(d_srf * 1e6),
        "sigma_srf_um": _fl(sig_srf * 1e6), "sigma_paper_srf_um": _fl(sig_paper_srf * 1e6),
        "sigma_af_um": _fl(sig_af * 1e6),
        "sigma_scale_srf_um": _fl(sig_sf_srf * 1e6), "sigma_total_srf_um": _fl(sig_tot_srf * 1e6),
        "cov_srf_um2": _fm(cov_srf * 1e12), "crb_srf_um": _fl(crb_srf * 1e6),
        "chi2": _f(chi_num.sum()) if var_out is not None else None,
        "dof": int(3 * n_samples - m - q), "sigma0": _f(sigma0), "n_samples": int(n_samples),
        "sigma_method": str(ec["sigma"]).lower(), "n_psd_segments": int(n_psd_seg),
        "windows_used": [{**b[0], "n_samples": int(b[2].sum()),
                          **({"transitions": win_steps[b[0]["start"]]} if b[0]["start"] in win_steps else {})}
                         for b in blocks],
        "transitions": transitions,
        "step_amplitudes_in_band_af_m_s2": [_fl(nuis_sub[3 * j: 3 * j + 3]) for j in range(len(nuis))],
        # the fitted step transients (time, 3), band-passed: internal, removed before writing
        "_nuisance_fit_f": sum((np.outer(g, nuis_sub[3 * j: 3 * j + 3]) for j, g in enumerate(nuis)),
                               np.zeros_like(lin_f)) if nuis else None,
        "residual_rms_per_window": res_rms,
        "status": "ok" if not und_srf.any() else
        "underdetermined: " + ", ".join("XYZ"[i].lower() for i in np.nonzero(und_srf)[0]) + " (SRF)",
    })
    return out


def _empty_solution(dropped, masked) -> dict:
    nan3 = [None, None, None]
    return {"d_af_um": nan3, "d_srf_um": nan3, "sigma_srf_um": nan3, "sigma_paper_srf_um": nan3,
            "sigma_scale_srf_um": nan3, "sigma_total_srf_um": nan3,
            "sigma_af_um": nan3, "cov_srf_um2": [nan3, nan3, nan3], "crb_srf_um": nan3, "chi2": None,
            "dof": 0, "sigma0": None, "n_samples": 0, "status": "failed", "identifiability": {},
            "windows_used": [], "windows_dropped": dropped, "windows_masked": masked,
            "residual_rms_per_window": []}


def _identifiability_report(blocks, p_diag, N, lam, V, undet, R, thr, basis) -> dict:
    """Which components each window constrains: the diagonal information of its normal
    matrix (in SRF) relative to the largest diagonal element of the event's."""
    N_srf = R @ N @ R.T
    ref = max(np.max(np.diag(N_srf)), 1e-300)
    per = []
    for w, sl, valid, A, l, _ in blocks:
        Aw = A[valid]
        Nw = np.einsum("kai,a,kaj->ij", Aw, p_diag, Aw)
        Nw_srf = R @ Nw @ R.T
        rel = np.diag(Nw_srf) / ref
        per.append({"kind": w["kind"], "start": w["start"],
                    "rel_info_srf": _fl(rel),
                    "constrains_srf": [c for c, r in zip("xyz", rel) if r > thr]})
    und_srf = np.abs(R) @ undet.astype(float) > 0.5
    out = {"basis": basis, "eigenvalues_af": _fl(lam), "eigenvectors_af": _fm(V),
            "rel_eigenvalues_af": _fl(lam / max(lam.max(), 1e-300)),
            "condition_number": _f(lam.max() / lam.min()) if lam.min() > 0 else None,
            "undetermined_srf": [c for c, u in zip("xyz", und_srf) if u],
            "per_window": per}
    if basis == "fisher":  # eigenvalues of the Fisher information (1/m²): σ along each direction
        out["sigma_eigen_af_um"] = _fl(1e6 / np.sqrt(np.maximum(lam, 1e-300)))
    return out


# ---------------------------------------------------------------------------------------
# the event
# ---------------------------------------------------------------------------------------
def estimate_event(acc_ds, windows, cfg: dict, sca_ds=None, event_id: str | None = None,
                   noise_psd=None) -> dict:
    """CoM offset of one calibration event from ACC1A alone (and from SCA1B, if given).

    ``acc_ds``: ACC1A dataset (cmoffset.io.read_acc1a shape, AF); ``windows``: DataFrame
    [kind, axis, start, stop, score] (cmoffset.windows.detect_windows); ``cfg``: the parsed
    config.yaml; ``sca_ds``: SCA1B dataset for the attitude-based solution (paper §2.2);
    ``noise_psd``: optional (f_hz, S (f, 3)) one-sided PSD of the UNFILTERED linear
    accelerations (AF) outside the windows, used for the Cramér–Rao bound only when the
    filtered data outside the windows are too short for a Welch estimate of their own.
    Returns a JSON-serialisable dict (see module docstring and DESIGN.md §6)."""
    t0 = _time.perf_counter()
    recs = _window_records(windows)
    sat = str(acc_ds.attrs.get("satellite", "C"))
    if event_id is None:
        event_id = acc_ds.attrs.get("event_id")
    if event_id is None and recs:
        from .timeutil import utc_day
        event_id = f"{sat}_{utc_day(recs[0]['start']).isoformat()}"
    epoch = 0.5 * (recs[0]["start"] + recs[-1]["stop"]) if recs else float(np.mean(acc_ds["time"].values))
    prep = prepare_acc(acc_ds, cfg, recs)
    if noise_psd is not None:
        f_in, S_in = (np.asarray(v, float) for v in noise_psd)
        g = flt.cascade_response(prep["sos"], np.maximum(f_in, 1e-9), prep["fs"], prep["zero_phase"])
        prep["noise_psd_fallback"] = (f_in, S_in * (np.abs(g) ** 2)[:, None])
    ec = estimate_config(cfg)
    prep["steps"] = detect_transitions(prep, acc_ds, cfg) if str(ec["step_action"]).lower() != "none" else []
    acc = solve(prep, prep["lin_f"], prep["omega_dot_f"], prep["products_f"], recs, cfg, residual_test=True)
    acc["pulses"] = [[a, b] for a, b in prep["pulses"]]
    # the SCA1B solution shares the linear accelerations: the steps the ACC solution fitted
    # (in band, from the linear channels alone) are taken out of them, and the windows it
    # found non-stationary are left out
    prep_sca = prep
    fitted = acc.pop("_nuisance_fit_f", None)
    if fitted is not None:
        prep_sca = dict(prep, lin_f=prep["lin_f"] - fitted, steps=[])
    nonstat = {d["start"] for d in acc.get("windows_dropped", [])
               if "non-stationary" in d.get("reason", "") or "eclipse" in d.get("reason", "")}
    recs_sca = [w for w in recs if w["start"] not in nonstat]
    result = {"event_id": event_id, "satellite": sat, "epoch": _f(epoch), "acc": acc, "sca1b": None}
    sca_cfg = cfg.get("sca1b", {}) or {}
    if sca_ds is not None and sca_cfg.get("enabled", True):
        from . import attitude
        try:
            result["sca1b"] = attitude.sca1b_solution(prep_sca, sca_ds, recs_sca, cfg)
        except Exception as exc:  # a bad SCA1B stretch must not kill the ACC solution
            log.warning("event %s: SCA1B solution failed: %s", event_id, exc)
            result["sca1b"] = {**_empty_solution([], []), "status": f"failed: {exc}"}
        check = (result["sca1b"] or {}).get("convention_check") or {}
        result["angular_gain_acc_over_sca1b"] = {r["axis_af"]: r["gain"] for r in check.get("per_axis", [])}
        if check.get("mismatch"):
            # frames or signs disagree between the ACC angular channels and SCA1B: say so
            # loudly, naming the axis, instead of letting the lag search absorb it
            result["status"] = "convention_mismatch"
            result["reason"] = "; ".join(check["mismatch"])
            # which side is wrong the data cannot tell: neither solution enters the statistics
            for m in ("acc", "sca1b"):
                result[m]["status_before_check"] = result[m]["status"]
                result[m]["status"] = "convention_mismatch"
            log.error("event %s: convention_mismatch: %s", event_id, result["reason"])
    result["runtime_s"] = round(_time.perf_counter() - t0, 3)
    return result


def filter_event(acc_ds, windows, cfg: dict) -> xr.Dataset:
    """Filtered data of an event for results/events/<id>/filtered.nc: lin_acc_filtered,
    ang_acc_filtered, omega (time, axis) on the windows' stretches (± estimate.guard_s),
    plus ``used`` (sample feeds the estimate) and ``window`` (index or -1)."""
    ec = estimate_config(cfg)
    recs = _window_records(windows)
    prep = prepare_acc(acc_ds, cfg, recs)
    t = prep["time"]
    guard = float(ec["guard_s"])
    keep = np.zeros(t.size, bool)
    win = np.full(t.size, -1, int)
    for i, w in enumerate(recs):
        keep |= (t >= w["start"] - guard) & (t <= w["stop"] + guard)
        win[(t >= w["start"]) & (t < w["stop"])] = i
    if not recs:
        keep[:] = True
    keep &= ~prep["bridged"]  # only the ACC1A's own epochs
    used = (win >= 0) & ~prep["bad"]
    ds = xr.Dataset(
        {"lin_acc_filtered": (("time", "axis"), prep["lin_f"][keep], {"units": "m/s2", "frame": "AF"}),
         "ang_acc_filtered": (("time", "axis"), prep["omega_dot_f"][keep], {"units": "rad/s2", "frame": "AF"}),
         "omega": (("time", "axis"), prep["omega"][keep], {"units": "rad/s", "frame": "AF"}),
         "used": (("time",), used[keep].astype("int8")),
         "window": (("time",), win[keep].astype("int32"))},
        coords={"time": ("time", t[keep], {"units": "s", "time_ref": "GPS seconds past J2000"}),
                "axis": list(AXES)},
        attrs={"satellite": str(acc_ds.attrs.get("satellite", "C")), "frame": "AF",
               "zero_phase": int(prep["zero_phase"]), "guard_s": guard,
               "windows_start": np.array([w["start"] for w in recs], float),
               "windows_stop": np.array([w["stop"] for w in recs], float)})
    return ds


def write_estimate_json(path, result: dict) -> Path:
    """Write an event's result as JSON atomically; NaN becomes null."""
    from .atomic import write_json_atomic

    return write_json_atomic(path, result)
