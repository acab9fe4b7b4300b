"""Centre-of-mass offset of one calibration event (paper section 3.1, eq. 5-10): the ACC solution.

Result of :func:`estimate_event_from_datasets` (estimate.json), per method ("acc", "sca1b"): d_af_um,
d_srf_um; sigma_srf_um (honest: sandwich/HAC from the residuals' autocovariance, raised to the CRB where below it (sigma_hac_srf_um: unraised), noise
only), sigma_paper_srf_um (eq. 9-10, as in the paper), sigma_scale_srf_um (systematic
budget of ACC scale-factor errors, ``estimate.scale_factor_sigma``), sigma_total_srf_um
(both), cov_srf_um2, crb_srf_um (Cramér–Rao bound), chi2 (residuals over the noise variance
outside the windows), dof, sigma0, n_samples, status ("ok" | "underdetermined: x (SRF)" |
"failed: ..."), identifiability (from the Fisher information less the share that the ACC
angular noise alone would give: ``basis``, ``sigma_eigen_af_um``, ``regressor_noise_fraction``),
windows_used / windows_dropped (with reason) / windows_masked (with reason),
windows_misfit (windows whose residuals fail the test against the noise but whose omission
moves d within its noise: kept at full weight, with the leave-one-out change of d in σ of that
change), information (each window's share of the Fisher information per SRF axis, the share the
dropped ones took away, the CRB of all windows beside that of those used), pulse_check (the
thruster source, THR1B activations or the ACC detector, the detector's flags without an
activation within ±``filters.thruster_match_s`` and the activations it missed, the windows whose
flags were withdrawn as a model misfit),
residual_rms_per_window (with the residual test against the noise outside the windows:
chi2_over_dof_af, dof_af, p_value), transitions (steps of the linear accelerations: t0,
duration, amplitude, the bias each would leave if ignored, the action: nuisance regressor,
windows dropped or none needed; the affected windows_used entries carry them too); sca1b also
time_lag_s, method, window_fits, the per-window weighted, EIV-corrected d (d_uncorrected_srf_um: time-domain LS),
crb_srf_um (joint ACC linear + SCA1B bound; σ raised to it where below, sigma_raised_to_crb) and convention_check (lag, per AF axis gain,
correlation, expected correlation, checked). The event: status "convention_mismatch" and a
reason naming the axis when the ACC angular channels and SCA1B disagree in sign, axis or
timing; angular_gain_acc_over_sca1b per AF axis.

Model (eq. 1-4): the linear acceleration caused by the calibration manoeuvre is
``l = -ω̇ × d - ω × (ω × d) = A(ω, ω̇) d`` (eq. 5), in AF. Processing of one event:

1. Short gaps (<= ``filters.bridge_max_s``) bridged, longer gaps split the data into
   segments (:mod:`cmoffset.estimator.filters`); attitude-thruster pulses detected as robust outliers
   of the linear and angular accelerations (:mod:`cmoffset.estimator.pulses`) and, by default (``estimate.pulse_action:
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

import json
import logging
import time as _time
from pathlib import Path

import numpy as np

from cmoffset.attitude.rates import sca_config
from cmoffset.attitude.solution import sca1b_solution
from cmoffset.estimator import filters as flt
from cmoffset.jsonable import finite as _f
from cmoffset.estimator.prepare import (
    detect_transitions,
    estimate_config,
    prepare_event,
    prepared_view,
    window_records,
)
from cmoffset.estimator.solution import empty_solution, solve

log = logging.getLogger(__name__)


def solve_event(prepared, windows, cfg: dict, sca_ds=None, event_id: str | None = None,
                noise_psd=None) -> dict:
    """CoM offset of one calibration event from its prepared ACC1A (and from SCA1B, if given).

    Parameters
    ----------
    prepared : xarray.Dataset
        The prepared event, :func:`cmoffset.estimator.prepare.prepare_event` (or filtered.nc read back).
    windows : pandas.DataFrame or list of dict
        The sub-manoeuvres [kind, axis, start, stop, score] (:func:`cmoffset.estimator.windows.detect_windows`).
    cfg : dict
        The parsed configuration.
    sca_ds : xarray.Dataset, optional
        SCA1B, for the attitude-based solution (paper §2.2).
    event_id : str, optional
        Defaults to the prepared Dataset's ``event_id`` attribute or ``<sat>_<first day>``.
    noise_psd : tuple of arrays, optional
        (f_hz, S (f, 3)) one-sided PSD of the UNFILTERED linear accelerations (AF) outside the
        windows, used for the Cramér–Rao bound only when the filtered data outside the windows
        are too short for a Welch estimate of their own.

    Returns
    -------
    dict
        JSON-serialisable (see the module docstring and docs/outputs.md).
    """
    t0 = _time.perf_counter()
    recs = window_records(windows)
    prep = prepared_view(prepared)
    sat = str(prepared.attrs.get("satellite", "C")) if hasattr(prepared, "attrs") else "C"
    if event_id is None and hasattr(prepared, "attrs"):
        event_id = prepared.attrs.get("event_id")
    if event_id is None and recs:
        from cmoffset.timeutil import utc_day
        event_id = f"{sat}_{utc_day(recs[0]['start']).isoformat()}"
    epoch = 0.5 * (recs[0]["start"] + recs[-1]["stop"]) if recs else float(np.mean(prep.time))
    if noise_psd is not None:
        f_in, S_in = (np.asarray(v, float) for v in noise_psd)
        g = flt.cascade_response(prep.sos, np.maximum(f_in, 1e-9), prep.fs, prep.zero_phase)
        prep = prep.but(noise_psd_fallback=(f_in, S_in * (np.abs(g) ** 2)[:, None]))
    ec = estimate_config(cfg)
    prep = prep.but(steps=detect_transitions(prep, cfg) if str(ec["step_action"]).lower() != "none" else [])
    acc = solve(prep, prep.lin_f, prep.omega_dot_f, prep.products_f, recs, cfg, residual_test=True)
    acc["pulses"] = [[a, b] for a, b in prep.pulses]
    attrs = getattr(prepared, "attrs", None) or {}
    if "pulse_check" in attrs:
        # the thruster source (THR1B activations or the ACC detector) and their cross-check
        acc["pulse_check"] = json.loads(attrs["pulse_check"])
    # the SCA1B solution shares the linear accelerations: the steps the ACC solution fitted
    # (in band, from the linear channels alone) are taken out of them, and the windows it
    # found non-stationary are left out
    prep_sca = prep
    fitted = acc.pop("_nuisance_fit_f", None)
    if fitted is not None:
        prep_sca = prep.but(lin_f=prep.lin_f - fitted, steps=[])
    nonstat = {d["start"] for d in acc.get("windows_dropped", [])
               if "non-stationary" in d.get("reason", "") or "eclipse" in d.get("reason", "")}
    recs_sca = [w for w in recs if w["start"] not in nonstat]
    result = {"event_id": event_id, "satellite": sat, "epoch": _f(epoch), "acc": acc, "sca1b": None}
    if sca_ds is not None and sca_config(cfg)["enabled"]:
        try:
            result["sca1b"] = sca1b_solution(prep_sca, sca_ds, recs_sca, cfg)
        except Exception as exc:  # a bad SCA1B stretch must not kill the ACC solution
            log.warning("event %s: SCA1B solution failed: %s", event_id, exc)
            result["sca1b"] = {**empty_solution([], []), "status": f"failed: {exc}"}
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


def estimate_event_from_datasets(acc_ds, windows, cfg: dict, sca_ds=None, event_id: str | None = None,
                   noise_psd=None) -> dict:
    """CoM offset of one calibration event from its ACC1A (and SCA1B) Datasets and its windows.

    :func:`cmoffset.estimator.prepare.prepare_event` then :func:`solve_event`; from the files,
    finding the windows too: :func:`cmoffset.estimate_event`.

    Parameters
    ----------
    acc_ds : xarray.Dataset
        The event's ACC1A (:func:`cmoffset.io.read_acc1a`); its ``event_id`` attribute is used when
        ``event_id`` is None.
    windows : pandas.DataFrame or list of dict
        The sub-manoeuvres [kind, axis, start, stop, score] (:func:`cmoffset.estimator.windows.detect_windows`).
    cfg : dict
        The parsed configuration.
    sca_ds : xarray.Dataset, optional
        SCA1B, for the attitude-based solution (paper §2.2).
    event_id : str, optional
        As in :func:`solve_event`.
    noise_psd : tuple of arrays, optional
        (f_hz, S (f, 3)) one-sided PSD of the unfiltered linear accelerations (AF) outside the
        windows, as in :func:`solve_event`.

    Returns
    -------
    dict
        JSON-serialisable (see the module docstring and docs/outputs.md).
    """
    if event_id is None:
        event_id = acc_ds.attrs.get("event_id")
    return solve_event(prepare_event(acc_ds, windows, cfg), windows, cfg, sca_ds=sca_ds, event_id=event_id,
                       noise_psd=noise_psd)


def write_estimate_json(path, result: dict) -> Path:
    """Write an event's result as JSON atomically; NaN becomes null.

    Parameters
    ----------
    path : str or Path
        Target file (estimate.json).
    result : dict
        :func:`estimate_event_from_datasets` / :func:`solve_event`.

    Returns
    -------
    Path
        ``path``.
    """
    from cmoffset.atomic import write_json_atomic

    return write_json_atomic(path, result)
