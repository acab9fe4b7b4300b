"""The windowed least-squares solution of one method (paper §3.1, eq. 5-10), with its statistics.

Layer 5 of the estimator: used by the ACC solution (:mod:`cmoffset.event`) and by the SCA1B
solutions (:mod:`cmoffset.attitude.solution`), on a prepared event (:func:`cmoffset.estimator.prepare.prepared_view`).
"""

from __future__ import annotations

import logging

import numpy as np

from cmoffset.estimator import filters as flt
from cmoffset.estimator import noise
from cmoffset.errors import ConfigError
from cmoffset.frames import srf_from_af_matrix
from cmoffset.jsonable import finite as _f
from cmoffset.jsonable import finite_list as _fl
from cmoffset.jsonable import finite_matrix as _fm
from cmoffset.estimator.kinematics import design_matrix
from cmoffset.estimator.lsq import (
    covariance,
    huber_weights,
    identifiability,
    information_identifiability,
    normal_matrix,
    unit_weight_sigma,
    weighted_least_squares,
)
from cmoffset.estimator.prepare import PreparedEvent, estimate_config, noise_runs, select_windows

log = logging.getLogger(__name__)


def solve(prep: PreparedEvent, lin_f, omega_dot_f, products_f, windows, cfg: dict, residual_test: bool = False,
          _drop: dict | None = None, _downweight: dict | None = None) -> dict:
    """WLS solution and its statistics for one method (acc or sca1b) on prepared data.

    Non-stationary stretches: each step of the linear accelerations in ``prep.steps``
    (:func:`detect_transitions`) is weighed by the bias it would leave in d if ignored,
    δd = N⁻¹ Σ Aᵀ P (c g_f) over each window (c its fitted amplitude, g_f its band-passed
    shape), in units of the Cramér–Rao σ; above ``estimate.step_max_bias_sigma`` the step is a
    nuisance regressor (``estimate.step_action: regress``: three columns c_a g_f e_a, fitted
    with d, so σ includes it) or the window is dropped (``drop``). ``residual_test`` (the ACC
    solution): a window whose residual variance on an axis is inconsistent with the noise
    PSD outside the windows (χ²_ν / ν, ν = 2 T (∫S)² / ∫S² independent values, p below
    ``estimate.residual_p_value`` / (3 n_windows)) is dropped and the solution redone once
    (``estimate.residual_test: drop``) or only reported (``report``).

    The steps, each a function of this module: :func:`_windows_in_use`, :func:`_axis_weights`,
    :func:`_window_blocks` (eq. 5), :func:`_stacked_normal_equations` (eq. 7),
    :func:`_outside_noise_psd`, :func:`_passband`, :func:`_identifiability`,
    :func:`_step_bias_tests`, :func:`_huber_wls` (eq. 7), :func:`unit_weight_sigma` and
    :func:`covariance` (eq. 9-10), :func:`_window_residuals`, :func:`_hac_meat`,
    :func:`_scale_factor_jacobians`, :func:`_residual_tests`, :func:`_extended_fisher`,
    :func:`_residual_drops`, :func:`_srf_solution` (with the CRB and the HAC σ raised to it, :func:`raise_to_bound`).

    Parameters
    ----------
    prep : PreparedEvent
        The prepared event (:func:`cmoffset.estimator.prepare.prepared_view`): ``fs`` (Hz), ``sos``, masks, ``steps``.
    lin_f, omega_dot_f : ndarray, shape (n, 3)
        Band-passed linear accelerations (m/s²) and angular accelerations (rad/s²), AF.
    products_f : ndarray, shape (n, 6)
        Band-passed angular-rate products of eq. 5 (rad²/s²).
    windows : list of dict
        The sub-manoeuvre windows as records (:func:`cmoffset.estimator.prepare.window_records`
        of :func:`cmoffset.estimator.windows.detect_windows`).
    cfg : dict
        The validated configuration (``estimate`` section, ``af_to_srf``).
    residual_test : bool, optional
        Test each window's residuals against the noise outside the windows (the ACC solution).
    _drop : dict, optional
        Internal: {window start (GPS s): reason} of the windows a previous pass dropped (a step
        that would bias d, a failed residual test); the solution recurses with them left out.
    _downweight : dict, optional
        Internal: {window start (GPS s): record with ``variance_factor_af`` (3,)} of the windows a
        previous pass down-weighted (``estimate.residual_test: influence``): their weights P
        are divided per AF axis by these factors.

    Returns
    -------
    dict
        d (µm, AF and SRF), its σ (HAC / paper eq. 9-10 / scale factor / total), covariance,
        CRB, identifiability, windows used / dropped / masked, transitions, residuals, status.

    Raises
    ------
    ConfigError
        If ``estimate.weights_af`` is not three positive weights."""
    ec = estimate_config(cfg)
    R = srf_from_af_matrix(cfg.get("af_to_srf"))
    fs = prep.fs
    _drop = dict(_drop or {})
    used, dropped, masked = _windows_in_use(prep, windows, cfg, _drop)
    p_diag = _axis_weights(ec)
    out = empty_solution(dropped, masked)
    if len(used) < int(ec["min_windows"]) or not used:
        out["status"] = f"failed: {len(used)} usable window(s) (estimate.min_windows={ec['min_windows']})"
        return out
    blocks = _window_blocks(used, lin_f, omega_dot_f, products_f)
    _downweight = dict(_downweight or {})
    A_all, l_all, Pk, N = _stacked_normal_equations(blocks, p_diag, _downweight)
    n_samples = A_all.shape[0]
    runs, f_psd, S_psd, n_psd_seg = _outside_noise_psd(prep, lin_f, blocks, dropped, ec)
    band = _passband(prep.sos, fs, float(ec["crb_min_gain"]))
    F, lam, V, undet, r_noise, ident_basis = _identifiability(blocks, omega_dot_f, runs, f_psd, S_psd, fs,
                                                              band, N, ec)
    det_idx = np.nonzero(~undet)[0]
    out["identifiability"] = _identifiability_report(blocks, p_diag, N, lam, V, undet, R,
                                                     float(ec["min_rel_info"]), ident_basis)
    if r_noise is not None:
        out["identifiability"]["regressor_noise_fraction"] = _fl(r_noise)
    if det_idx.size == 0:
        out["status"] = "underdetermined: x, y, z"
        return out
    m = det_idx.size
    transitions, nuis, win_steps, drop_now = _step_bias_tests(prep.steps, blocks, N, F, S_psd,
                                                              det_idx, p_diag, fs, ec)
    if drop_now:
        sol = solve(prep, lin_f, omega_dot_f, products_f, windows, cfg, residual_test, {**_drop, **drop_now},
                    _downweight)
        sol["transitions"] = transitions
        return sol
    q = 3 * len(nuis)
    Ad = np.concatenate([A_all[:, :, det_idx],
                         np.concatenate([_nuisance_columns(nuis, b[1])[b[2]] for b in blocks])], axis=2)
    d_sub, N_sub, Pk = _huber_wls(Ad, l_all, Pk, p_diag, ec)
    sigma0 = unit_weight_sigma(Ad, l_all, Pk, d_sub)
    cov_paper_sub = covariance(N_sub, sigma0)
    per_window = _window_residuals(blocks, det_idx, nuis, Pk, d_sub)
    meat = _hac_meat(per_window, N_sub, int(round(float(ec["hac_lag_s"]) * fs)), ec["hac_taper"])
    J_lin, J_ang = _scale_factor_jacobians(blocks, per_window, det_idx, q, d_sub)
    var_out = _outside_variance(lin_f, runs)
    res_rms, chi_num, resid_tests = _residual_tests(blocks, per_window, var_out, f_psd, S_psd, fs)
    F_ext = (_extended_fisher(blocks, per_window, f_psd, S_psd, fs, band) if S_psd is not None and q
             else np.zeros((m + q, m + q)))
    influence = (_influence_tests(blocks, per_window, resid_tests, Ad, l_all, Pk, N_sub, d_sub, F, det_idx, q, ec,
                                  set(win_steps))
                 if residual_test and S_psd is not None and str(ec["residual_test"]).lower() == "influence" else {})
    more = _residual_drops(resid_tests, len(blocks), ec, influence) if residual_test else {}
    weigh = {k: r for k, r in influence.items() if r.get("action") == "down-weight"}
    if more or weigh:
        sol = solve(prep, lin_f, omega_dot_f, products_f, windows, cfg, False, {**_drop, **more},
                    {**_downweight, **weigh})
        sol["transitions"] = transitions or sol.get("transitions", [])
        return sol
    N_inv = np.linalg.inv(N_sub)
    cov_hac_sub = (N_inv @ meat @ N_inv)[:m, :m]
    cov_paper_sub = cov_paper_sub[:m, :m]
    sf_sig = float(ec["scale_factor_sigma"])
    J_lin, J_ang = (N_inv @ J_lin)[:m], (N_inv @ J_ang)[:m]
    cov_sf_sub = sf_sig**2 * (J_lin @ J_lin.T + J_ang @ J_ang.T)
    crb_sub = _crb(F, F_ext, det_idx, q) if S_psd is not None else None
    out.update(_srf_solution(d_sub[:m], cov_paper_sub, cov_hac_sub, cov_sf_sub, crb_sub, det_idx, undet, R,
                             str(ec["sigma"]).lower()))
    nuis_sub = d_sub[m:]
    out.update({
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
        "windows_misfit": [rec for rec in influence.values() if rec.get("action") == "kept"],
        "windows_downweighted": list(_downweight.values()),
    })
    for b in blocks:
        b[0].pop("_fisher_af", None)
    for rec in out["windows_used"]:
        rec.pop("_fisher_af", None)
    if S_psd is not None:
        out["information"] = information_report(prep, omega_dot_f, products_f, windows, out["windows_dropped"],
                                                f_psd, S_psd, band, R, out["crb_srf_um"], _downweight, nuis)
    return out


def _windows_in_use(prep, windows, cfg, drop):
    """The windows the solution uses, those it drops (with their reasons) and those masked:
    :func:`cmoffset.estimator.prepare.select_windows`, then the windows ``drop`` names (start → reason)."""
    used, dropped, masked = select_windows(prep, windows, cfg)
    if drop:
        for w, sl, valid in [u for u in used if u[0]["start"] in drop]:
            dropped.append({**w, "reason": drop[w["start"]]})
        used = [u for u in used if u[0]["start"] not in drop]
    return used, dropped, masked


def _axis_weights(ec):
    """The diagonal of the weight matrix P of eq. 7 (per AF axis), ``estimate.weights_af``."""
    p_diag = np.asarray(ec["weights_af"], float)
    if p_diag.shape != (3,) or np.any(p_diag <= 0):
        raise ConfigError(f"estimate.weights_af: {ec['weights_af']} (expected three positive weights)")
    return p_diag


def _window_blocks(used, lin_f, omega_dot_f, products_f):
    """Per window: (window, slice, valid mask, design matrix A of eq. 5, l, ω̇), all band-passed."""
    blocks = []
    for w, sl, valid in used:
        A = design_matrix(None, omega_dot_f[sl], products_f[sl])
        blocks.append((w, sl, valid, A, lin_f[sl], omega_dot_f[sl]))
    return blocks


def _stacked_normal_equations(blocks, p_diag, downweight=None):
    """The valid samples of all windows stacked: A (n, 3, 3), l (n, 3), P (n, 3, 3) and the
    normal matrix N = Σ Aᵀ P A of eq. 7; P of a window in ``downweight`` (start → record with
    ``variance_factor_af``) divided per AF axis by its factors."""
    A_all = np.concatenate([b[3][b[2]] for b in blocks])
    l_all = np.concatenate([b[4][b[2]] for b in blocks])
    Pk = np.concatenate([np.broadcast_to(np.diag(p_diag / np.asarray(
        (downweight or {}).get(b[0]["start"], {}).get("variance_factor_af", [1.0, 1.0, 1.0]), float)),
        (int(b[2].sum()), 3, 3)) for b in blocks]).copy()
    return A_all, l_all, Pk, normal_matrix(A_all, Pk)


def _outside_noise_psd(prep, lin_f, blocks, dropped, ec):
    """The noise PSD of the band-passed l outside the windows (Welch over the runs at least
    ``estimate.guard_s`` away from any window), or the given fallback PSD: (runs, f, S, n_segments)."""
    runs = noise_runs(prep, [b[0] for b in blocks] + [d for d in dropped], float(ec["guard_s"]))
    f_psd, S_psd, n_psd_seg = noise.psd_from_runs(lin_f, runs, prep.fs, int(ec["psd_nperseg"]))
    if S_psd is None and prep.noise_psd_fallback is not None:
        f_psd, S_psd = prep.noise_psd_fallback
        log.info("CRB from the given noise PSD (too little filtered data outside the windows)")
    return runs, f_psd, S_psd, n_psd_seg


def _passband(sos, fs, gain_min):
    """The CRB band: a function of the DFT frequencies f (Hz) giving where the cascade's gain is
    at least ``estimate.crb_min_gain``.

    The Whittle information of the strongly attenuated skirts (the square wave's 3rd harmonic, gain
    0.04) is not reachable in a 180 s window: the rectangular window leaks the in-band noise there
    (sidelobes ~ -33 dB); a Whittle GLS that uses it scattered 2x its own bound by Monte Carlo,
    while the band-passed WLS meets the passband bound."""
    band_cache = {}

    def band(f):  # the DFT grids repeat (one per window length): cache the cascade's gain
        key = (f.size, float(f[-1]) if f.size else 0.0)
        if key not in band_cache:
            g = np.abs(flt.cascade_response(sos, np.maximum(f, 1e-6), fs, zero_phase=True))
            band_cache[key] = g >= gain_min
        return band_cache[key]

    return band


def _identifiability(blocks, omega_dot_f, runs, f_psd, S_psd, fs, band, N, ec):
    """Which components of d the data determine: from the Whittle Fisher information F of the
    windows in the passband, less the regressors' own noise (errors in variables), against
    ``estimate.max_sigma_um``; without a noise PSD, from the relative eigenvalues of N (eq. 7).
    Returns (F, eigenvalues, eigenvectors, undetermined mask, regressor noise fraction, basis)."""
    F = np.zeros((3, 3))
    if S_psd is not None:
        # the regressors' own noise (ACC angular channels outside the windows, band-passed)
        # would count as information: subtract its expectation (errors in variables)
        F_reg = np.zeros((3, 3))
        for w, sl, valid, A, l_w, wd_w in blocks:
            F_w = noise.whittle_fisher(A, valid, f_psd, S_psd, fs, band)
            w["_fisher_af"] = F_w   # internal, for the leave-one-out test (removed from the output)
            F += F_w
            Fr = noise.regressor_noise_fisher(omega_dot_f, runs, valid, f_psd, S_psd, fs, band)
            if Fr is not None:
                F_reg += Fr
        lam, V, undet, r_noise = information_identifiability(F, float(ec["max_sigma_um"]) * 1e-6, F_reg)
        return F, lam, V, undet, r_noise, "fisher"
    lam, V, undet = identifiability(N, float(ec["min_rel_eig"]))
    return F, lam, V, undet, None, "relative_eigenvalue"


def _step_bias_tests(steps, blocks, N, F, S_psd, det_idx, p_diag, fs, ec):
    """The eclipse (step) transitions: the bias each would leave in d if ignored, per window,
    δd = N⁻¹ Σ Aᵀ P (c g_f) in units of the Cramér–Rao σ (or, without a noise PSD, the
    transient's RMS over the window's signal RMS). Returns (transition records, the nuisance
    shapes to regress, the transitions per window start, the windows to drop with reasons)."""
    step_action = str(ec["step_action"]).lower()
    nuis, transitions, win_steps, drop_now = [], [], {}, {}
    if not steps or step_action == "none":
        return transitions, nuis, win_steps, drop_now
    Ns = N[np.ix_(det_idx, det_idx)]
    sig_ref = None
    if S_psd is not None:
        try:
            sig_ref = np.sqrt(np.diag(np.linalg.inv(F[np.ix_(det_idx, det_idx)])))
        except np.linalg.LinAlgError:
            sig_ref = None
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
    return transitions, nuis, win_steps, drop_now


def _nuisance_columns(nuis, sl):
    """The step regressors over a slice, (time, 3 axes, q): column 3 j + a is g_f of step j on axis a."""
    X = np.zeros((sl.stop - sl.start, 3, 3 * len(nuis)))
    for j, g in enumerate(nuis):
        for a in range(3):
            X[:, a, 3 * j + a] = g[sl]
    return X


def _huber_wls(Ad, l_all, Pk, p_diag, ec):
    """The WLS of eq. 7, then, with ``estimate.robust``, Huber re-weighting (IRLS on the per-axis
    residuals, scale 1.4826 MAD, at most 10 passes). Returns (x, its normal matrix, the final P)."""
    d_sub, N_sub = weighted_least_squares(Ad, l_all, Pk)
    if ec["robust"]:
        for _ in range(10):
            e = l_all - np.einsum("kaj,j->ka", Ad, d_sub)
            scale = 1.4826 * np.median(np.abs(e - np.median(e, axis=0)), axis=0)
            hw = huber_weights(e, scale[None, :], float(ec["huber_k"]))
            Pk = np.einsum("ka,ab->kab", hw, np.diag(p_diag))
            d_new, N_sub = weighted_least_squares(Ad, l_all, Pk)
            if np.allclose(d_new, d_sub, rtol=1e-8, atol=1e-12):
                d_sub = d_new
                break
            d_sub = d_new
    return d_sub, N_sub, Pk


def _window_residuals(blocks, det_idx, nuis, Pk, d_sub):
    """Per window: (design matrix with the nuisance columns, P on every sample (0 where invalid),
    the residuals e = l - A x of eq. 7 (0 where invalid), the valid mask)."""
    per = []
    off = 0
    for w, sl, valid, A, l, wd in blocks:
        Aw = np.concatenate([A[:, :, det_idx], _nuisance_columns(nuis, sl)], axis=2)
        pw = Pk[off: off + int(valid.sum())]
        off += int(valid.sum())
        e = l - np.einsum("kaj,j->ka", Aw, d_sub)
        e = np.where(valid[:, None], e, 0.0)
        Pfull = np.zeros((Aw.shape[0], 3, 3))
        Pfull[valid] = pw
        per.append((Aw, Pfull, e, valid))
    return per


def _hac_meat(per_window, N_sub, lag, taper):
    """The meat Σ Bᵀ Γ B of the HAC sandwich covariance N⁻¹ meat N⁻¹ (B = A^T P per sample),
    summed over the windows (:func:`cmoffset.estimator.noise.sandwich_meat`, ``lag`` in samples)."""
    meat = np.zeros_like(N_sub)
    for Aw, Pfull, e, valid in per_window:
        B = np.einsum("kai,kab->kbi", Aw, Pfull)  # (time, axis b, m): column b of A^T P
        meat += noise.sandwich_meat(B, e, valid, lag, taper)
    return meat


def _scale_factor_jacobians(blocks, per_window, det_idx, q, d_sub):
    """The first-order sensitivities Aᵀ P ∂l (before N⁻¹) of x to a relative scale-factor error
    of each linear axis a (it scales l_a) and of each angular axis b (it scales the ω̇_b terms
    of A, eq. 5): two (m + q, 3) matrices."""
    J_lin = np.zeros((d_sub.size, 3))
    J_ang = np.zeros((d_sub.size, 3))
    for (w, sl, valid, A, l, wd), (Aw, Pfull, e, _) in zip(blocks, per_window):
        Av, pv = Aw[valid], Pfull[valid]
        fit = np.einsum("kaj,j->ka", Av, d_sub)
        for a in range(3):
            dl = np.zeros_like(fit)
            dl[:, a] = fit[:, a]
            J_lin[:, a] += np.einsum("kai,ka->i", Av, np.einsum("kab,kb->ka", pv, dl))
            wd_b = np.zeros((int(valid.sum()), 3))
            wd_b[:, a] = wd[valid, a]
            zeros6 = np.zeros((wd_b.shape[0], 6))
            dA = np.concatenate([design_matrix(None, wd_b, zeros6)[:, :, det_idx],
                                 np.zeros((wd_b.shape[0], 3, q))], axis=2)
            # contracted right to left (dA d, then P, then Aᵀ): per sample 3 + 9 + 3 m products
            # instead of the 9 m² of the four-operand product taken at once
            J_ang[:, a] -= np.einsum("kai,ka->i", Av, np.einsum("kab,kb->ka", pv, dA @ d_sub))
    return J_lin, J_ang


def _outside_variance(lin_f, runs):
    """The per-axis variance of the band-passed l outside the windows (None below 11 samples)."""
    if runs:
        xs = np.concatenate([lin_f[r] for r in runs])
        if xs.shape[0] > 10:
            return np.var(xs, axis=0)
    return None


def _residual_tests(blocks, per_window, var_out, f_psd, S_psd, fs):
    """Per window: the residual RMS and, against the noise outside the windows, the residual
    variance ratio χ²_ν / ν with ν = 2 T (∫S)² / ∫S² independent values and its p-value.
    Returns (the per-window records, Σ e² / var_out per axis, (window, p, ratio, ν) per window)."""
    res_rms = []
    chi_num = np.zeros(3)
    resid_tests = []
    for (w, sl, valid, A, l, wd), (Aw, Pfull, e, _) in zip(blocks, per_window):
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
                from scipy.stats import chi2 as _chi2  # scipy.stats is slow to import: only here

                pv = _chi2.sf(nu * ratio, nu)
                rr.update({"chi2_over_dof_af": _fl(ratio), "dof_af": _fl(nu), "p_value": _f(float(np.min(pv)))})
                resid_tests.append((w, float(np.min(pv)), ratio, nu))
        res_rms.append(rr)
    return res_rms, chi_num, resid_tests


def _extended_fisher(blocks, per_window, f_psd, S_psd, fs, band):
    """The Whittle Fisher information in the passband of d and the step amplitudes together."""
    n = per_window[0][0].shape[2]
    F_ext = np.zeros((n, n))
    for (w, sl, valid, A, l, wd), (Aw, Pfull, e, _) in zip(blocks, per_window):
        F_ext += noise.whittle_fisher(Aw, valid, f_psd, S_psd, fs, band)
    return F_ext


def _residual_drops(resid_tests, n_blocks, ec, influence=None):
    """The windows to drop (start → reason) for residuals inconsistent with the noise outside the
    windows (p below ``estimate.residual_p_value`` / (3 n_windows)), if enough windows remain;
    empty otherwise. ``estimate.residual_test: drop`` drops on the χ² test alone; ``influence``
    only those of them whose omission moves d beyond its noise (``influence``, start → record
    of :func:`_influence_tests` with ``action`` "drop"); ``report`` none."""
    p_thr = float(ec["residual_p_value"]) / max(3 * n_blocks, 1)
    mode = str(ec["residual_test"]).lower()
    flagged = [(w, pv, ratio, nu) for w, pv, ratio, nu in resid_tests if pv < p_thr]
    if mode == "influence":
        flagged = [f for f in flagged if (influence or {}).get(f[0]["start"], {}).get("action") == "drop"]
    if not (flagged and mode in ("drop", "influence") and n_blocks - len(flagged) >= int(ec["min_windows"])):
        return {}
    out = {}
    for w, pv, ratio, nu in flagged:
        why = (f"residuals inconsistent with the noise outside the windows (chi2/dof "
               f"{', '.join(f'{r:.2f}' for r in ratio)} for dof {', '.join(f'{v:.0f}' for v in nu)}, "
               f"p = {pv:.1e} < {p_thr:.1e})")
        rec = (influence or {}).get(w["start"])
        if rec is not None and "why" in rec and "delta_d_over_sigma_max" not in rec:
            why += f" with {rec['why']}"
        elif rec is not None:
            why += (f" and leaving it out moves d by {rec['delta_d_over_sigma_max']:.1f} sigma of that change "
                    f"(chi2 {rec['chi2']:.1f} for {rec['dof']} dof, p = {rec['p_value']:.1e})")
        out[w["start"]] = why + ": a non-stationary stretch"
    return out


def _influence_tests(blocks, per_window, resid_tests, Ad, l_all, Pk, N_sub, d_sub, F, det_idx, q, ec,
                     with_steps=frozenset()):
    """What each window with excess residuals does to d: the leave-one-out change against its noise.

    A misfit proportional to the signal (scale factors, an edge shape the model does not
    hold) fails a χ² test against the noise alone first in the strongest windows, while what
    it does to d can be a fraction of σ. For each window whose residual test fails (p below
    ``estimate.residual_p_value`` / (3 n_windows)) the solution without it,
    d₋w = (N - N_w)⁻¹ (b - b_w) from the same normal equations, is compared with d: under the
    noise alone Δd = d₋w - d has the covariance F₋w⁻¹ - F⁻¹ (the Whittle information of the
    other windows and of all: Hausman's difference of an efficient and a consistent estimator);
    χ² = Δdᵀ (F₋w⁻¹ - F⁻¹)⁺ Δd with the rank as dof. The window is dropped (``action`` "drop")
    when p < ``estimate.residual_p_value`` / n_windows, its variance is inflated per AF axis
    by its residual χ²/dof (``down-weight``, ``variance_factor_af``: the misfit counted as
    noise of that window, the window keeps the rest of its information); otherwise it is kept
    at full weight (``kept``: the excess residuals are in its HAC σ). Windows without which d
    is not determined are kept. No window is dropped here: a drop needs a stated cause in its
    data (a gap, pulses, a step that would bias d, :func:`_step_bias_tests`); ``with_steps``
    (the window starts a step was acted on) is recorded (``step_within_reach``). Returns
    {window start: record}."""
    from scipy.stats import chi2 as _chi2

    p_thr = float(ec["residual_p_value"]) / max(3 * len(blocks), 1)
    out = {}
    m = det_idx.size
    Fd = F[np.ix_(det_idx, det_idx)]
    try:
        C_all = np.linalg.inv(Fd)
    except np.linalg.LinAlgError:
        return out
    b_all = np.einsum("kai,kab,kb->i", Ad, Pk, l_all)
    for (w, pv, ratio, nu), (Aw, Pfull, e, valid) in zip(resid_tests, per_window):
        if pv >= p_thr:
            continue
        A_w = Aw[valid]
        l_w = (e + np.einsum("kaj,j->ka", Aw, d_sub))[valid]
        P_w = Pfull[valid]
        N_w = np.einsum("kai,kab,kbj->ij", A_w, P_w, A_w)
        b_w = np.einsum("kai,kab,kb->i", A_w, P_w, l_w)
        rec = {"kind": w["kind"], "start": w["start"], "stop": w["stop"], "residual_p_value": _f(pv),
               "chi2_over_dof_af": _fl(ratio), "step_within_reach": w["start"] in with_steps}
        F_w = w.get("_fisher_af")
        # the step regressors that only this window informs leave with it
        cols = np.ones(N_sub.shape[0], bool)
        cols[m:] = np.diag(N_sub - N_w)[m:] > 1e-9 * np.maximum(np.diag(N_sub)[m:], 1e-300)
        N_rest = (N_sub - N_w)[np.ix_(cols, cols)]
        if F_w is None or np.linalg.cond(N_rest) > 1e12:
            out[w["start"]] = {**rec, "action": "kept", "why": "d is not determined without it"}
            continue
        F_rest = Fd - F_w[np.ix_(det_idx, det_idx)]
        try:
            C_rest = np.linalg.inv(F_rest)
        except np.linalg.LinAlgError:
            out[w["start"]] = {**rec, "action": "kept", "why": "d is not determined without it"}
            continue
        dd = np.linalg.solve(N_rest, (b_all - b_w)[cols])[:m] - d_sub[:m]
        V = 0.5 * ((C_rest - C_all) + (C_rest - C_all).T)
        lam, U = np.linalg.eigh(V)
        keep = lam > 1e-9 * max(lam.max(), 1e-300)
        z = (U[:, keep].T @ dd) / np.sqrt(lam[keep])
        c2 = float(np.sum(z**2))
        dof = int(keep.sum())
        p_inf = float(_chi2.sf(c2, dof)) if dof else 1.0
        dsig = np.abs(dd) / np.sqrt(np.maximum(np.diag(V), 1e-300))
        moved = p_inf < float(ec["residual_p_value"]) / max(len(blocks), 1)
        factor = np.maximum(np.asarray(ratio, float), 1.0)
        out[w["start"]] = {**rec, "delta_d_af_um": _fl(dd * 1e6), "delta_d_over_sigma": _fl(dsig),
                           "delta_d_over_sigma_max": _f(float(np.max(dsig))), "chi2": _f(c2), "dof": dof,
                           "p_value": _f(p_inf), "action": "down-weight" if moved else "kept",
                           **({"variance_factor_af": _fl(factor)} if moved else {}),
                           "why": ("leaving it out moves d beyond its noise: its variance inflated per AF axis by "
                                   "its residual chi2/dof (no cause in its data to drop it)" if moved else
                                   "its misfit moves d within its noise: kept at full weight, the excess "
                                   "residuals in its HAC sigma")}
    return out


def information_report(prep, omega_dot_f, products_f, windows, dropped, f_psd, S_psd, band, R, crb_used_srf_um,
                       downweighted=None, nuisance=None):
    """What the dropped windows took away: each window's share of the Fisher information per SRF
    axis, and the Cramér–Rao bound of all windows beside that of those used.

    Every window counts with all its samples that are data (bridged gap samples excepted; pulses
    and filter transients included, as the paper's plain method would use them), in the
    passband (``band``) against the noise PSD outside the windows. The bound of all windows is
    that of the model the solution fits: d and, where steps of the linear accelerations are
    regressed (``nuisance``), their amplitudes, which any estimator must estimate with d and
    which raise its bound; the bound of the windows used (``crb_used_srf_um``) holds the same
    nuisance parameters. With every window used and no nuisance, the two are the same bound.

    Parameters
    ----------
    prep : PreparedEvent
        The prepared arrays (:func:`cmoffset.estimator.prepare.prepared_view`).
    omega_dot_f, products_f : ndarray
        The band-passed regressors (n, 3) and (n, 6) of the solution.
    windows : list of dict
        All the event's windows as records (:func:`cmoffset.estimator.prepare.window_records`).
    dropped : list of dict
        The dropped windows (``start``, ``reason``).
    f_psd, S_psd : ndarray
        The noise PSD outside the windows (Hz; (m/s²)²/Hz per AF axis).
    band : callable
        The CRB band (:func:`_passband`).
    R : ndarray, shape (3, 3)
        SRF from AF.
    crb_used_srf_um : list of float
        The CRB of the windows used (µm, SRF).
    downweighted : dict, optional
        {window start: record with ``variance_factor_af``} of the down-weighted windows.
    nuisance : list of ndarray, optional
        The band-passed step shapes (n,) regressed with d (three amplitudes each, one per AF
        axis, as in the solution); None or empty: d alone.

    Returns
    -------
    dict
        ``crb_all_windows_srf_um`` and ``crb_used_srf_um`` (µm, SRF; None where singular),
        ``crb_model`` ("d" or "d and N step amplitudes (nuisance)"),
        ``lost_share_srf`` (per SRF axis: the dropped windows' shares, and of each down-weighted
        window the share 1 - 1/factor of its information, AF factors taken to SRF through |R|)
        and ``per_window``: kind, start, ``used`` (bool), ``reason`` (dropped ones),
        ``variance_factor_af`` (down-weighted ones) and ``share_srf`` (the window's diagonal
        information per SRF axis over that of all windows).
    """
    t = prep.time
    shift = prep.delay_s
    why = {d["start"]: d.get("reason", "") for d in dropped}
    nuis = list(nuisance or [])
    q = 3 * len(nuis)
    per, Fs = [], []
    F_ext = np.zeros((3 + q, 3 + q))   # d (AF) and the nuisance amplitudes, all windows
    for w in windows:
        i0 = int(np.searchsorted(t, w["start"] + shift, "left"))
        i1 = int(np.searchsorted(t, w["stop"] + shift, "left"))
        if i1 - i0 < 2:
            F_w = np.zeros((3, 3))
        else:
            sl = slice(i0, i1)
            valid = ~prep.bridged[sl] & np.all(np.isfinite(prep.lin_f[sl]), axis=1) \
                & np.all(np.isfinite(omega_dot_f[sl]), axis=1)
            A = design_matrix(None, np.nan_to_num(omega_dot_f[sl]), np.nan_to_num(products_f[sl]))
            if q:
                A = np.concatenate([A, np.nan_to_num(_nuisance_columns(nuis, sl))], axis=2)
            F_wx = noise.whittle_fisher(A, valid, f_psd, S_psd, prep.fs, band)
            F_ext += F_wx
            F_w = F_wx[:3, :3]
        Fs.append(R @ F_w @ R.T)
        per.append({"kind": w["kind"], "start": w["start"], "used": w["start"] not in why,
                    **({"reason": why[w["start"]]} if w["start"] in why else {})})
    F_all = sum(Fs, np.zeros((3, 3)))
    diag = np.maximum(np.diag(F_all), 1e-300)
    for rec, F_w in zip(per, Fs):
        rec["share_srf"] = _fl(np.diag(F_w) / diag)
    lost = np.zeros(3)
    for rec, F_w in zip(per, Fs):
        share = np.diag(F_w) / diag
        if not rec["used"]:
            lost += share
        elif rec["start"] in (downweighted or {}):
            fac = np.asarray(downweighted[rec["start"]]["variance_factor_af"], float)
            rec["variance_factor_af"] = _fl(fac)
            lost += share * (1.0 - 1.0 / (np.abs(R) @ fac))
    # a nuisance amplitude that no window informs (its step beyond every window) leaves the model
    keep = np.ones(3 + q, bool)
    keep[3:] = np.diag(F_ext)[3:] > 1e-12 * max(float(np.max(np.diag(F_ext)[3:], initial=0.0)), 1e-300)
    F_m = F_ext[np.ix_(keep, keep)]
    try:
        crb_all = np.sqrt(np.diag(R @ np.linalg.inv(F_m)[:3, :3] @ R.T)) * 1e6
    except np.linalg.LinAlgError:
        crb_all = np.full(3, np.nan)
    n_nuis = int(keep[3:].sum())
    return {"crb_all_windows_srf_um": _fl(crb_all), "crb_used_srf_um": crb_used_srf_um,
            "crb_model": "d" if not n_nuis else f"d and {n_nuis} step amplitudes (nuisance)",
            "lost_share_srf": _fl(lost), "per_window": per}


def _crb(F, F_ext, det_idx, q):
    """The Cramér–Rao bound on the determined components (AF, m²): the inverse Whittle Fisher
    information, with the step amplitudes as nuisance parameters when there are any; None if singular."""
    try:
        return np.linalg.inv(F_ext)[:det_idx.size, :det_idx.size] if q else np.linalg.inv(F[np.ix_(det_idx, det_idx)])
    except np.linalg.LinAlgError:
        return None


def _embed(C, det_idx):
    """A covariance of the determined components as a 3×3 matrix (NaN elsewhere)."""
    full = np.full((3, 3), np.nan)
    full[np.ix_(det_idx, det_idx)] = C
    return full


def _srf_solution(d_sub, cov_paper_sub, cov_hac_sub, cov_sf_sub, crb_sub, det_idx, undet, R, sigma_method) -> dict:
    """d and its σ in AF and SRF (µm): the reported covariance (the paper's eq. 9-10 or HAC), the
    scale-factor σ, the CRB, and the HAC σ raised to the CRB where below it (:func:`raise_to_bound`)."""
    d_af = np.full(3, np.nan)
    d_af[det_idx] = d_sub
    cov_paper = _embed(cov_paper_sub, det_idx)
    cov_hac = _embed(cov_hac_sub, det_idx)
    cov_rep = cov_hac if sigma_method == "hac" else cov_paper
    to_srf = lambda C: R @ np.nan_to_num(C) @ R.T  # noqa: E731
    und_srf = np.abs(R) @ undet.astype(float) > 0.5
    cov_srf = to_srf(cov_rep)
    cov_srf[und_srf, :] = np.nan
    cov_srf[:, und_srf] = np.nan
    sig_srf = np.sqrt(np.diag(cov_srf))
    sig_sf_srf = np.sqrt(np.diag(to_srf(_embed(cov_sf_sub, det_idx))))
    sig_sf_srf[und_srf] = np.nan
    sig_tot_srf = np.sqrt(sig_srf**2 + sig_sf_srf**2)
    sig_paper_srf = np.sqrt(np.diag(to_srf(cov_paper)))
    sig_paper_srf[und_srf] = np.nan
    crb_srf = np.full(3, np.nan)
    if crb_sub is not None:
        crb_srf = np.sqrt(np.diag(to_srf(_embed(crb_sub, det_idx))))
        crb_srf[und_srf] = np.nan
    sig_hac_srf = sig_srf.copy()
    if sigma_method == "hac" and np.any(np.isfinite(crb_srf)):
        cov_srf, sig_srf = raise_to_bound(cov_srf, sig_srf, crb_srf)
        sig_tot_srf = np.sqrt(sig_srf**2 + sig_sf_srf**2)
    d_srf = R @ np.nan_to_num(d_af)
    d_srf[und_srf] = np.nan
    und_af = np.abs(R).T @ und_srf.astype(float) > 0.5
    d_af[und_af] = np.nan
    sig_af = np.sqrt(np.diag(cov_rep))
    sig_af[und_af] = np.nan
    return {
        "d_af_um": _fl(d_af * 1e6), "d_srf_um": _fl(d_srf * 1e6),
        "sigma_srf_um": _fl(sig_srf * 1e6), "sigma_paper_srf_um": _fl(sig_paper_srf * 1e6),
        "sigma_hac_srf_um": _fl(sig_hac_srf * 1e6),
        "sigma_af_um": _fl(sig_af * 1e6),
        "sigma_scale_srf_um": _fl(sig_sf_srf * 1e6), "sigma_total_srf_um": _fl(sig_tot_srf * 1e6),
        "cov_srf_um2": _fm(cov_srf * 1e12), "crb_srf_um": _fl(crb_srf * 1e6),
        "status": "ok" if not und_srf.any() else
        "underdetermined: " + ", ".join("XYZ"[i].lower() for i in np.nonzero(und_srf)[0]) + " (SRF)",
    }


def raise_to_bound(cov_srf, sig_srf, crb_srf):
    """σ raised to the Cramér–Rao bound where below it, the covariance scaled alike.

    No unbiased estimator scatters less than the Cramér–Rao bound. The ACC's band-passed WLS meets
    its passband bound (Monte Carlo over noise draws of single events, within 5-15 %), while the
    HAC σ of one realisation scatters by 10-25 % about its expectation (7 windows of ~50
    independent values): a HAC σ below the bound is known to be too small. The SCA1B
    solution's σ is raised to the joint ACC-linear + SCA1B bound alike: a σ below it comes from a
    draw whose attitude amplitudes came out large, or from the time-domain least squares kept when
    the errors-in-variables correction was not positive definite (that σ holds the linear noise
    only).

    Parameters
    ----------
    cov_srf : ndarray, shape (3, 3)
        The covariance (m², SRF); NaN rows and columns for undetermined components.
    sig_srf : ndarray, shape (3,)
        Its σ (m, SRF).
    crb_srf : ndarray, shape (3,)
        The Cramér–Rao bound (m, SRF); NaN where there is none (that component is left as is).

    Returns
    -------
    cov : ndarray, shape (3, 3)
        The covariance with row and column i scaled by g_i = max(crb_i / σ_i, 1) (correlations
        kept).
    sig : ndarray, shape (3,)
        σ_i g_i.
    """
    cov_srf = np.asarray(cov_srf, float)
    sig_srf = np.asarray(sig_srf, float)
    crb_srf = np.asarray(crb_srf, float)
    ok = np.isfinite(crb_srf) & np.isfinite(sig_srf) & (sig_srf > 0)
    g = np.where(ok, np.maximum(crb_srf / np.where(ok, sig_srf, 1.0), 1.0), 1.0)
    return cov_srf * np.outer(g, g), sig_srf * g


def empty_solution(dropped, masked) -> dict:
    """The solution record of a failed solve: every value None, status ``failed``.

    Parameters
    ----------
    dropped, masked : list of dict
        The windows dropped (with a reason) and masked.

    Returns
    -------
    dict
        The keys of :func:`solve`'s result, with no estimate."""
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
