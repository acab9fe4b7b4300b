"""Preparing an event for the estimate: configuration, windows, filtering, non-stationary stretches.

Layer 4 of the estimator (imports :mod:`cmoffset.estimator.filters`, :mod:`cmoffset.estimator.pulses`,
:mod:`cmoffset.estimator.kinematics`, :mod:`cmoffset.estimator.noise`): :func:`prepare_event` turns an event's ACC1A into the prepared
Dataset that is written as filtered.nc and read by every later step; :func:`select_windows`
gives each sub-manoeuvre its samples; :func:`detect_transitions` finds the steps of the linear
accelerations (eclipse entry and exit) that the solution regresses or avoids.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field, replace

import numpy as np
import xarray as xr

from cmoffset.estimator import filters as flt
from cmoffset.estimator import noise
from cmoffset.estimator import pulses as pls
from cmoffset.config import with_defaults
from cmoffset.errors import ConfigError
from cmoffset.frames import AXES, srf_from_af_matrix
from cmoffset.jsonable import finite as _f
from cmoffset.estimator.kinematics import PRODUCTS, angular_rate, omega_products

log = logging.getLogger(__name__)


def estimate_config(cfg: dict) -> dict:
    """The ``estimate`` section, the schema's defaults for the keys it does not set, its choices checked.

    The defaults' only home is the schema (:func:`cmoffset.config.with_defaults`).

    Parameters
    ----------
    cfg : dict
        A configuration holding (or not) an ``estimate`` section.

    Returns
    -------
    dict
        A new dict: the schema's ``estimate`` defaults updated with ``cfg["estimate"]``.

    Raises
    ------
    ConfigError
        When ``sigma`` is not hac | paper, ``pulse_action`` not bridge | drop | none,
        ``step_action`` not regress | drop | none, ``residual_test`` not influence | drop | report, or
        ``hac_taper`` not one of :data:`cmoffset.estimator.noise.TAPERS`.
    """
    e = with_defaults(cfg, "estimate")
    if str(e["sigma"]).lower() not in ("hac", "paper"):
        raise ConfigError(f"estimate.sigma: {e['sigma']!r} (expected hac | paper)")
    if str(e["pulse_action"]).lower() not in ("bridge", "drop", "none"):
        raise ConfigError(f"estimate.pulse_action: {e['pulse_action']!r} (expected bridge | drop | none)")
    if str(e["step_action"]).lower() not in ("regress", "drop", "none"):
        raise ConfigError(f"estimate.step_action: {e['step_action']!r} (expected regress | drop | none)")
    if str(e["residual_test"]).lower() not in ("influence", "drop", "report"):
        raise ConfigError(f"estimate.residual_test: {e['residual_test']!r} (expected influence | drop | report)")
    if str(e["hac_taper"]).lower() not in noise.TAPERS:
        raise ConfigError(f"estimate.hac_taper: {e['hac_taper']!r} (expected one of {noise.TAPERS})")
    return e

def _acc_arrays(acc_ds):
    ds = acc_ds.transpose("time", "axis")
    if "axis" in ds.coords:
        ds = ds.sel(axis=list(AXES))
    t = np.asarray(ds["time"].values, float)
    return t, np.asarray(ds["lin_acc"].values, float), np.asarray(ds["ang_acc"].values, float)

def window_records(windows) -> list[dict]:
    """Windows (DataFrame or records) as dicts sorted by start: kind, axis, start, stop, score.

    Parameters
    ----------
    windows : pandas.DataFrame or iterable of dict or None
        The sub-manoeuvres (``start``, ``stop`` in GPS s; optional ``kind``, ``axis``,
        ``score``), as in windows.csv.

    Returns
    -------
    list of dict
        One per window: ``kind`` and ``axis`` as str ('' when absent), ``start`` and ``stop``
        as float (GPS s), ``score`` (None when absent or not finite); empty for None.
    """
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

def pulse_step(acc_ds, windows, cfg: dict, thruster_intervals=None) -> dict:
    """The first step of :func:`prepare_event`: short gaps bridged, thruster pulses found and bridged.

    Short gaps (<= ``filters.bridge_max_s``) are bridged, the contiguous segments found, the
    attitude-thruster pulses flagged (:func:`thruster_flags`) and, with ``estimate.pulse_action``
    bridge, bridged on the remainder of the torquer square wave (the square wave added back:
    a pulse on a torquer edge is replaced by the edge, not by a straight line across it).
    01_filter shows this step's result and hands it to :func:`prepare_event` (``pulses``).

    Parameters
    ----------
    acc_ds : xarray.Dataset
        ACC1A (``lin_acc``, ``ang_acc`` (time, axis) in AF, ``time`` GPS s past J2000;
        ``gap_starts``, ``gap_stops`` and ``sampling_hz`` in attrs).
    windows : pandas.DataFrame or list of dict or None
        The sub-manoeuvres (:func:`window_records`).
    cfg : dict
        The configuration (``filters``, ``estimate.pulse_action``, ``windows.period_s``).
    thruster_intervals : sequence of (float, float), optional
        (start, stop) GPS s of every thruster activation (THR1B); None: the ACC detector's flags.

    Returns
    -------
    dict
        ``time`` (n,) GPS s on the bridged grid, ``raw`` (n, 6) linear (m/s²) and angular
        (rad/s²) accelerations with the short gaps bridged, ``x`` (n, 6) the same with the
        pulses bridged (``raw`` where nothing is bridged), ``bridged`` (n,) bool the inserted
        samples, ``segments`` (list of slice), ``pulse`` (n,) bool, ``mtq`` (n, 6) the square-wave
        model, ``check`` (the ``check`` of :func:`thruster_flags`), ``pulses`` (list of
        (start, stop) GPS s) and ``fs`` (Hz).

    Raises
    ------
    ConfigError
        For an activation that stops before it starts.
    """
    fc = flt.filter_config(cfg)
    ec = estimate_config(cfg)
    fs = float(acc_ds.attrs.get("sampling_hz", 10.0))
    t, lin, ang = _acc_arrays(acc_ds)
    t, raw, bridged = flt.bridge_short_gaps(t, np.column_stack([lin, ang]), fs, float(fc["bridge_max_s"]))
    segments = flt.contiguous_segments(t, fs, acc_ds.attrs.get("gap_starts", ()), acc_ds.attrs.get("gap_stops", ()))
    pulse, mtq, check = thruster_flags(t, raw, segments, window_records(windows), cfg, thruster_intervals, fs)
    pulses = pls.pulse_intervals(t, pulse)
    if pulses:
        log.info("%d attitude-thruster pulse(s) %s", len(pulses),
                 "from the thruster activations" if check["source"] == "thr1b" else "detected")
    x = raw
    if str(ec["pulse_action"]).lower() == "bridge" and pulse.any():
        x = pls.bridge_flagged(raw - mtq, pulse, segments) + mtq
    return {"time": t, "raw": raw, "x": x, "bridged": bridged, "segments": segments, "pulse": pulse, "mtq": mtq,
            "check": check, "pulses": pulses, "fs": fs}


def _prepare_arrays(acc_ds, cfg: dict, windows=None, thruster_intervals=None, pulses=None) -> dict:
    """Bridge gaps and pulses, band-pass, integrate: everything the estimate needs.

    Returns a dict of arrays on the (bridged) 10 Hz grid: time, lin_f, omega_dot_f, omega,
    products_f, bad (bridged | pulse | filter edge), segments, pulses (list of intervals),
    fs, and ``pulse_check`` (:func:`thruster_flags`). ``pulses``: :func:`pulse_step` already
    run on this event (01_filter shows it before preparing), else it is run here."""
    fc = flt.filter_config(cfg)
    ec = estimate_config(cfg)
    period = float(with_defaults(cfg, "windows")["period_s"])
    if pulses is None:
        pulses = pulse_step(acc_ds, windows or [], cfg, thruster_intervals)
    elif len(pulses["time"]) != acc_ds.sizes["time"] + int(np.count_nonzero(pulses["bridged"])):
        raise ValueError(f"pulses: {len(pulses['time'])} samples for the {acc_ds.sizes['time']} of acc_ds and "
                         f"{int(np.count_nonzero(pulses['bridged']))} bridged (pulse_step of another event?)")
    t, raw, both, bridged, segments = (pulses[k] for k in ("time", "raw", "x", "bridged", "segments"))
    pulse, check, fs = pulses["pulse"], pulses["check"], pulses["fs"]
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
            "bad": bad, "bridged": bridged, "pulse": pulse, "segments": segments, "pulses": pulses["pulses"],
            "fs": fs, "sos": sos, "zero_phase": zp, "lin_raw": raw[:, :3], "ang_raw": raw[:, 3:],
            "pulse_check": check}


def thruster_flags(t, x, segments, windows, cfg: dict, thruster_intervals=None, fs_hz: float = 10.0):
    """The samples a thruster disturbs, from the activations when given, else from the ACC detector.

    The detector (:func:`cmoffset.estimator.pulses.detect_pulses_against_mtq`, per segment) always runs
    unless ``estimate.pulse_action`` is none; a window holding more flagged stretches than
    ``filters.pulse_max_per_window`` is retested against its own remainder's spread (a misfit
    of the square-wave model, not thrusters: ``rescaled`` of
    :func:`cmoffset.estimator.pulses.detect_pulses_against_mtq`). With ``thruster_intervals`` (THR1B: every
    activation) the flags are the activations widened by ``filters.pulse_margin_s`` and the
    detector is the cross-check (:func:`cmoffset.estimator.pulses.cross_check_activations`, within
    ``filters.thruster_match_s``); without them the detector's flags are used.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times (GPS s), gaps bridged.
    x : ndarray, shape (n, 6)
        Linear (m/s²) and angular (rad/s²) accelerations side by side, AF.
    segments : list of slice
        Contiguous segments (:func:`cmoffset.estimator.filters.contiguous_segments`).
    windows : list of dict
        The sub-manoeuvres (:func:`window_records`).
    cfg : dict
        The configuration (``filters``, ``estimate.pulse_action``, ``windows.period_s``).
    thruster_intervals : sequence of (float, float), optional
        (start, stop) GPS s of every thruster activation; None: the detector's flags are used.
    fs_hz : float, optional
        Sampling rate (Hz; default 10).

    Returns
    -------
    pulse : ndarray of bool, shape (n,)
        The samples to bridge (or whose windows to drop).
    mtq : ndarray, shape (n, 6)
        The square-wave model inside the windows (zero elsewhere).
    check : dict
        ``source`` ("thr1b" | "acc_detector" | "none"), ``n_activations`` (within the data),
        ``n_detected`` (the detector's stretches), ``detector_without_activation`` and
        ``activations_missed`` (lists of [start, stop] GPS s; empty without activations),
        ``tolerance_s`` and ``flags_withdrawn`` (the windows retested against their own
        remainder, ``rescaled`` of :func:`cmoffset.estimator.pulses.detect_pulses_against_mtq`).

    Raises
    ------
    ConfigError
        For an activation that stops before it starts.
    """
    fc = flt.filter_config(cfg)
    ec = estimate_config(cfg)
    fs = float(fs_hz)
    det = np.zeros(t.size, bool)
    mtq = np.zeros_like(x)
    period = float(with_defaults(cfg, "windows")["period_s"])
    tol = float(fc["thruster_match_s"])
    check = {"source": "none", "n_activations": 0, "n_detected": 0, "detector_without_activation": [],
             "activations_missed": [], "tolerance_s": tol, "flags_withdrawn": []}
    if str(ec["pulse_action"]).lower() == "none":
        return det, mtq, check
    retested = []
    for seg in segments:
        det[seg], mtq[seg] = pls.detect_pulses_against_mtq(
            t[seg], x[seg], windows, fs, period, float(fc["pulse_k_mad"]),
            float(fc["pulse_median_s"]), float(fc["pulse_margin_s"]), fc["pulse_edge_span_s"],
            int(fc["pulse_trend_degree"]), linear_columns=(0, 1, 2),
            max_per_window=int(fc["pulse_max_per_window"]), rescaled=retested)
    detected = pls.pulse_intervals(t, det)
    check.update(n_detected=len(detected), flags_withdrawn=retested)
    if thruster_intervals is None:
        check["source"] = "acc_detector"
        return det, mtq, check
    acts = []
    for a, b in thruster_intervals:
        if not float(b) >= float(a):
            raise ConfigError(f"thruster_intervals: activation ({a}, {b}) stops before it starts "
                              "(expected start <= stop, GPS s)")
        if t.size and float(b) >= t[0] and float(a) <= t[-1]:
            acts.append((float(a), float(b)))
    pulse = pls.activation_mask(t, acts, float(fc["pulse_margin_s"]))
    unmatched, missed = pls.cross_check_activations(detected, acts, tol)
    check.update(source="thr1b", n_activations=len(acts),
                 detector_without_activation=[[a, b] for a, b in unmatched],
                 activations_missed=[[a, b] for a, b in missed])
    if unmatched or missed:
        log.info("thruster activations vs the ACC detector: %d detected stretch(es) without an activation within "
                 "±%g s, %d activation(s) not detected", len(unmatched), tol, len(missed))
    return pulse, mtq, check

def prepare_event(acc_ds, windows, cfg: dict, thruster_intervals=None, pulses=None) -> xr.Dataset:
    """The prepared event (results/events/<id>/filtered.nc): everything the estimate needs.

    Short gaps bridged, attitude-thruster pulses found against the torquer square wave and
    bridged (``estimate.pulse_action``), linear and angular accelerations detrended and
    band-passed by the cascade (``filters``), ω integrated from the band-passed ω̇
    (:func:`cmoffset.estimator.kinematics.angular_rate`) and the six ω products band-passed like the
    data (so that F(l) = F(A) d holds for any phase response, paper §3.1).

    Parameters
    ----------
    acc_ds : xarray.Dataset
        ACC1A (``lin_acc``, ``ang_acc`` (time, axis) in AF, ``time`` GPS s past J2000), as
        :func:`cmoffset.io.read_acc1a` returns it.
    windows : pandas.DataFrame or list of dict
        The sub-manoeuvres (kind, axis, start, stop[, score]), as in windows.csv.
    cfg : dict
        The parsed configuration (``filters``, ``estimate``, ``windows.period_s``, ``af_to_srf``).
    thruster_intervals : sequence of (float, float), optional
        (start, stop) GPS s of every attitude-thruster activation (THR1B). Given, these
        (± ``filters.pulse_margin_s``) are the pulses bridged or acted on and the ACC detector
        is the cross-check (:func:`thruster_flags`); None: the detector's flags.
    pulses : dict, optional
        :func:`pulse_step` already run on this event with the same ``windows``, ``cfg`` and
        ``thruster_intervals`` (01_filter shows it before it prepares the event); None: run here.

    Returns
    -------
    xarray.Dataset
        On the bridged 10 Hz grid ``time``: ``lin_acc``, ``ang_acc`` (gaps bridged, not
        filtered), ``lin_acc_filtered``, ``ang_acc_filtered``, ``omega``,
        ``omega_products_filtered`` (time, product), the flags ``bridged``, ``pulse``, ``bad``
        (bridged | pulse | filter edge), ``used`` (in a window and not bad), ``segment``
        (contiguous stretch id) and ``window`` (index into ``windows`` or -1); the filter
        (``sos``, ``zero_phase``, ``delay_s``, ``cascade``) and the torquer period
        ``period_s`` (s, ``windows.period_s``) in attrs; ``pulse_source`` ("thr1b" |
        "acc_detector" | "none") and ``pulse_check`` (JSON: the cross-check of the detector
        against the activations and the windows whose flags were withdrawn, :func:`thruster_flags`).
    """
    recs = window_records(windows)
    ec = estimate_config(cfg)
    fc = flt.filter_config(cfg)
    p = _prepare_arrays(acc_ds, cfg, recs, thruster_intervals, pulses)
    t = p["time"]
    seg_id = np.full(t.size, -1, np.int32)
    for k, seg in enumerate(p["segments"]):
        seg_id[seg] = k
    win = np.full(t.size, -1, np.int32)
    for i, w in enumerate(recs):
        win[(t >= w["start"]) & (t < w["stop"])] = i
    used = (win >= 0) & ~p["bad"]
    tv = ("time", "axis")

    def var(dims, x, units, long_name, **kw):
        return (dims, x, {"units": units, "long_name": long_name, **kw})

    ds = xr.Dataset(
        {"lin_acc": var(tv, p["lin_raw"], "m s-2", "linear acceleration, short gaps bridged (AF)"),
         "ang_acc": var(tv, p["ang_raw"], "rad s-2", "angular acceleration, short gaps bridged (AF)"),
         "lin_acc_filtered": var(tv, p["lin_f"], "m s-2", "band-passed linear acceleration (AF)", frame="AF"),
         "ang_acc_filtered": var(tv, p["omega_dot_f"], "rad s-2", "band-passed angular acceleration (AF)",
                                 frame="AF"),
         "omega": var(tv, p["omega"], "rad s-1", "angular rate integrated from the band-passed angular "
                                                  "acceleration (AF)", frame="AF"),
         "omega_products_filtered": var(("time", "product"), p["products_f"], "rad2 s-2",
                                        "band-passed products omega_i omega_j (AF)"),
         "bridged": var(("time",), p["bridged"].astype("int8"), "1", "sample inserted to bridge a short gap"),
         "pulse": var(("time",), p["pulse"].astype("int8"), "1", "attitude-thruster pulse (bridged)"),
         "bad": var(("time",), p["bad"].astype("int8"), "1", "not an observation: bridged, pulse or filter edge"),
         "used": var(("time",), used.astype("int8"), "1", "observation inside a sub-manoeuvre window"),
         "segment": var(("time",), seg_id, "1", "contiguous stretch between long data gaps"),
         "window": var(("time",), win, "1", "index of the sub-manoeuvre window, -1 outside")},
        coords={"time": ("time", t, {"units": "s", "long_name": "GPS time, seconds past 2000-01-01 12:00:00 GPS",
                                     "time_ref": "GPS seconds past J2000"}),
                "axis": ("axis", list(AXES), {"long_name": "accelerometer frame axis"}),
                "product": ("product", list(PRODUCTS), {"long_name": "omega_i omega_j"})},
        attrs={"Conventions": "CF-1.8", "title": "cmoffset prepared calibration event (filtered.nc)",
               "satellite": str(acc_ds.attrs.get("satellite", "C")), "frame": "AF",
               "sampling_hz": float(p["fs"]), "zero_phase": int(p["zero_phase"]), "delay_s": float(p["delay_s"]),
               "guard_s": float(ec["guard_s"]), "sos": np.asarray(p["sos"], float).ravel(),
               "cascade": json.dumps(fc["cascade"]), "pulse_action": str(ec["pulse_action"]),
               "period_s": float(with_defaults(cfg, "windows")["period_s"]),
               "pulse_source": str(p["pulse_check"]["source"]), "pulse_check": json.dumps(p["pulse_check"]),
               "windows_start": np.array([w["start"] for w in recs], float),
               "windows_stop": np.array([w["stop"] for w in recs], float)})
    if acc_ds.attrs.get("event_id") is not None:
        ds.attrs["event_id"] = str(acc_ds.attrs["event_id"])
    return ds


@dataclass(frozen=True)
class PreparedEvent:
    """A prepared event as the solutions use it: the filtered arrays, the masks, the filter and
    the noise model, in AF and GPS time (:func:`prepared_view` of :func:`prepare_event`'s Dataset).

    Parameters
    ----------
    time : ndarray, shape (n,)
        GPS seconds past J2000.
    lin_f, omega_dot_f, omega : ndarray, shape (n, 3)
        Band-passed linear accelerations (m/s²), band-passed angular accelerations (rad/s²) and
        the angular rate integrated from them (rad/s).
    products_f : ndarray, shape (n, 6)
        The band-passed products ω_iω_j (rad²/s², :data:`cmoffset.estimator.kinematics.PRODUCTS`).
    bad, bridged, pulse : ndarray of bool, shape (n,)
        Samples not to use (bridged, pulse, filter edge ± guard), bridged gaps, thruster pulses.
    segments : list of slice
        The contiguous stretches the cascade filtered one by one.
    pulses : list of tuple of float
        (start, stop) GPS s of each pulse.
    fs : float
        Sampling rate (Hz).
    sos : ndarray, shape (n_sections, 6)
        The cascade's second-order sections.
    zero_phase : bool
        Forward-backward filtering.
    delay_s : float
        The cascade's group delay at the manoeuvre line (s; 0 with zero phase).
    lin_raw, ang_raw : ndarray, shape (n, 3)
        Linear (m/s²) and angular (rad/s²) accelerations, gaps bridged, not filtered.
    steps : list of dict
        The steps of the linear accelerations the solution models (``detect_transitions``);
        empty until found.
    noise_psd_fallback : tuple of ndarray or None
        (f_hz, S (f, 3)) of the filtered linear accelerations, for the Cramér–Rao bound where the
        data outside the windows are too short for a Welch estimate; None: none given.
    """

    time: np.ndarray
    lin_f: np.ndarray
    omega_dot_f: np.ndarray
    omega: np.ndarray
    products_f: np.ndarray
    bad: np.ndarray
    bridged: np.ndarray
    pulse: np.ndarray
    segments: list
    pulses: list
    fs: float
    sos: np.ndarray
    zero_phase: bool
    delay_s: float
    lin_raw: np.ndarray
    ang_raw: np.ndarray
    steps: list = field(default_factory=list)
    noise_psd_fallback: tuple | None = None

    def but(self, **changes) -> "PreparedEvent":
        """The same event with ``changes`` (e.g. other masks, or the steps found).

        Parameters
        ----------
        **changes
            Fields and their new values.

        Returns
        -------
        PreparedEvent
            A new event; this one is unchanged.
        """
        return replace(self, **changes)


def prepared_view(prepared) -> PreparedEvent:
    """The arrays of a prepared event as the solutions use them.

    Parameters
    ----------
    prepared : xarray.Dataset or PreparedEvent
        A prepared event (:func:`prepare_event`, or filtered.nc read back); a PreparedEvent is
        returned unchanged.

    Returns
    -------
    PreparedEvent
        Its arrays, masks and filter, in AF.
    """
    if isinstance(prepared, PreparedEvent):
        return prepared
    ds = prepared.transpose("time", "axis", "product")
    if "axis" in ds.coords:
        ds = ds.sel(axis=list(AXES), product=list(PRODUCTS))
    t = np.asarray(ds["time"].values, float)
    seg_id = np.asarray(ds["segment"].values)
    segments = []
    if t.size:
        change = np.nonzero(np.diff(seg_id))[0] + 1
        for a, b in zip(np.r_[0, change], np.r_[change, t.size]):
            if seg_id[a] >= 0:
                segments.append(slice(int(a), int(b)))
    pulse = np.asarray(ds["pulse"].values).astype(bool)

    def arr(name):
        return np.asarray(ds[name].values, float)

    return PreparedEvent(time=t, lin_f=arr("lin_acc_filtered"), omega_dot_f=arr("ang_acc_filtered"),
                         omega=arr("omega"), products_f=arr("omega_products_filtered"),
                         bad=np.asarray(ds["bad"].values).astype(bool),
                         bridged=np.asarray(ds["bridged"].values).astype(bool),
                         pulse=pulse, segments=segments, pulses=pls.pulse_intervals(t, pulse),
                         fs=float(ds.attrs["sampling_hz"]), sos=np.asarray(ds.attrs["sos"], float).reshape(-1, 6),
                         zero_phase=bool(int(ds.attrs["zero_phase"])), delay_s=float(ds.attrs["delay_s"]),
                         lin_raw=arr("lin_acc"), ang_raw=arr("ang_acc"))


def select_windows(prep: PreparedEvent, windows, cfg: dict):
    """Per window: its sample slice and usable mask, or a drop reason; notes on masked samples.

    A causal filter delays the manoeuvre's response by its group delay at f0: the samples are
    taken from the window shifted by ``prep.delay_s`` (zero phase: no shift). A window is
    dropped when it has fewer than 2 samples, when a thruster pulse lies within
    ``estimate.guard_s`` of it and ``estimate.pulse_action`` is drop, or when its usable
    fraction of the nominal (stop - start) fs samples is below
    ``estimate.min_window_fraction``.

    Parameters
    ----------
    prep : PreparedEvent
        The prepared arrays (:func:`prepared_view`).
    windows : list of dict
        The sub-manoeuvres as records (:func:`window_records`).
    cfg : dict
        The configuration (the ``estimate`` section).

    Returns
    -------
    used : list of tuple
        (record, slice into ``prep``'s arrays, valid mask over the slice) per usable window.
    dropped : list of dict
        The records of the dropped windows with a ``reason``.
    masked : list of dict
        The records of used windows with pulses nearby or masked samples, with a ``reason``
        and ``n_masked``.

    Raises
    ------
    ConfigError
        From :func:`estimate_config`, for an invalid ``estimate`` section.
    """
    ec = estimate_config(cfg)
    t = prep.time
    guard = float(ec["guard_s"])
    used, dropped, masked = [], [], []
    # a causal filter delays the manoeuvre's response by its group delay at f0: take the
    # observations from the delayed stretch (zero phase: no shift)
    shift = prep.delay_s
    for w in windows:
        i0 = int(np.searchsorted(t, w["start"] + shift, "left"))
        i1 = int(np.searchsorted(t, w["stop"] + shift, "left"))
        n_nom = int(round((w["stop"] - w["start"]) * prep.fs))
        if i1 - i0 < 2:
            dropped.append({**w, "reason": "no ACC1A data in the window"})
            continue
        sl = slice(i0, i1)
        valid = ~prep.bad[sl] & np.all(np.isfinite(prep.lin_f[sl]), axis=1)
        feed = [p for p in prep.pulses if p[1] >= w["start"] - guard and p[0] <= w["stop"] + guard]
        if feed and str(ec["pulse_action"]).lower() == "drop":
            dropped.append({**w, "reason": f"{len(feed)} thruster pulse(s) within ±{guard:g} s "
                                           f"(first at {feed[0][0]:.1f} s), estimate.pulse_action=drop"})
            continue
        frac = valid.sum() / max(n_nom, 1)
        if frac < float(ec["min_window_fraction"]):
            why = []
            if prep.bridged[sl].any():
                why.append("bridged gap samples")
            if (prep.bad[sl] & ~prep.bridged[sl] & ~prep.pulse[sl]).any():
                why.append(f"filter transients of a data gap within {guard:g} s")
            if prep.pulse[sl].any():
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
    """Least-squares step amplitude over ±``half_width`` samples, as a correlation kernel.

    The row of (XᵀX)⁻¹Xᵀ for the step H(u) (H(0) = 1/2) in the local model a + b u + c H(u),
    u = -n..n (a level and a slope removed: a smooth drag or gravity-gradient variation, even
    with curvature, projects nothing onto the antisymmetric H - 1/2). Applied as a correlation,
    it gives c at every sample.

    Parameters
    ----------
    half_width : int
        n, the half-width of the fit (samples).

    Returns
    -------
    ndarray, shape (2 n + 1,)
        The kernel; its dot product with 2n + 1 samples is the step amplitude c (their unit).
    """
    u = np.arange(-half_width, half_width + 1, dtype=float)
    X = np.column_stack([np.ones_like(u), u / half_width, 0.5 * (1.0 + np.sign(u))])  # H(0) = 1/2
    return np.linalg.solve(X.T @ X, X.T)[2]

def transition_shape(t, t0: float, duration_s: float) -> np.ndarray:
    """A smoothed unit step centred on ``t0``: 0.5 (1 + tanh(2 (t - t0) / duration)).

    The 10-90 % rise takes 1.1 x duration. The sunlit fraction across the penumbra has this
    form: the solar disk is occulted progressively by the Earth's limb; entry and exit differ
    only in sign.

    Parameters
    ----------
    t : array_like
        Times (s, e.g. GPS s).
    t0 : float
        Centre of the step (same scale as ``t``).
    duration_s : float
        Duration (s; floored at 1 ms).

    Returns
    -------
    ndarray
        The step, from 0 to 1, same shape as ``t``.
    """
    return 0.5 * (1.0 + np.tanh(2.0 * (np.asarray(t, float) - t0) / max(duration_s, 1e-3)))

def fit_transition(t, x, t_peak: float, half_s: float, noise_sd) -> dict:
    """Centre, duration and per-axis amplitude of a step of the raw linear accelerations near ``t_peak``.

    Least squares of a + b (t - t_peak) + c transition_shape(t; t0, τ) per axis over
    ±``half_s``, with (t0, τ) on a grid minimising the residual sum of squares weighted by each
    axis's white noise: t0 within ±15 s of ``t_peak`` by 0.5 s and τ from 0.1 to 40 s, then t0
    refined by 0.1 s within ±0.5 s and τ by factors 0.7-1.4.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times (GPS s).
    x : ndarray, shape (n, 3)
        Raw linear accelerations (m/s², AF).
    t_peak : float
        Where the step statistic peaks (GPS s).
    half_s : float
        Half-length of the fit (s; ``estimate.step_window_s``).
    noise_sd : array_like, shape (3,)
        White-noise sd per axis (m/s²), for the weights.

    Returns
    -------
    dict
        ``t0`` (GPS s), ``duration_s`` (s) and ``amp_af_m_s2`` (3,), the step per AF axis (m/s²).
    """
    sel = (t >= t_peak - half_s) & (t <= t_peak + half_s)
    ts, xs = t[sel], x[sel]
    u = (ts - t_peak) / half_s
    w = 1.0 / np.maximum(np.asarray(noise_sd, float), 1e-300) ** 2
    # The offset and the slope are projected out once (an orthonormal basis Q of [1, u]); for
    # each (t0, tau) the step's own least-squares amplitude and residual then follow from its
    # part orthogonal to them, s_perp: c = s_perp . x_perp / |s_perp|^2, and the weighted RSS
    # falls by (s_perp . x_perp)^2 / |s_perp|^2 per axis -- the three-column lstsq, solved in
    # closed form for all candidates of a grid at once.
    Q, _ = np.linalg.qr(np.column_stack([np.ones_like(u), u]))
    x_perp = xs - Q @ (Q.T @ xs)
    rss0 = np.sum(x_perp**2, axis=0)

    def best_of(t0s, taus):
        """(weighted RSS, (t0, tau, c)) of the best candidate; the first one on a tie, in the
        order t0 fastest within each tau."""
        t0s, taus = np.asarray(t0s, float), np.asarray(taus, float)
        S = 0.5 * (1.0 + np.tanh(2.0 * (ts[:, None] - t0s[None, :]) / np.maximum(taus[None, :], 1e-3)))
        S_perp = S - Q @ (Q.T @ S)
        ss = np.sum(S_perp**2, axis=0)
        sx = S_perp.T @ x_perp                                   # (candidates, axes)
        c = sx / ss[:, None]
        val = np.sum((rss0[None, :] - sx * c) * w[None, :], axis=1)
        i = int(np.argmin(val))
        return float(val[i]), (float(t0s[i]), float(taus[i]), c[i])

    taus = (0.1, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 14.0, 20.0, 28.0, 40.0)
    grid_t0 = t_peak + np.arange(-15.0, 15.01, 0.5)
    val, (t0, tau, c) = best_of(np.tile(grid_t0, len(taus)), np.repeat(taus, grid_t0.size))
    t1 = t0 + np.arange(-0.5, 0.51, 0.1)                         # refine the centre and the duration
    tau1 = tau * np.array([0.7, 0.85, 1.0, 1.2, 1.4])
    val1, cand = best_of(np.repeat(t1, tau1.size), np.tile(tau1, t1.size))
    if val1 < val:
        t0, tau, c = cand
    return {"t0": float(t0), "duration_s": float(tau), "amp_af_m_s2": np.asarray(c, float)}

def detect_transitions(prep: PreparedEvent, cfg: dict) -> list[dict]:
    """Steps or ramps of the raw linear accelerations (eclipse entry/exit).

    SRP changes by a few 1e-8 m/s² within ~10 s at an eclipse transition. The search runs on
    the data the filters see (gaps and pulses bridged), low-passed below 1 / (4 T) (21 mHz for
    the 12 s square wave), where the sub-manoeuvres' linear signal has nothing and a step keeps
    its 1/f spectrum. Per segment the step statistic c(t) (:func:`step_kernel` over
    ±``estimate.step_window_s``) is scaled per axis by its robust spread (1.4826 MAD over the
    segment: steps are rare); a transition is a local maximum of z(t) = sqrt(Σ_a (c_a / s_a)²)
    above ``estimate.step_k_sigma`` (a Gaussian z of 3 axes exceeds 8 with probability ~1e-13
    per independent value, ~ T / (2 step_window_s) of them per segment). Each is then fitted for
    centre, duration and amplitude (:func:`fit_transition`) and its band-passed shape (the same
    detrend and cascade as the data) is kept for the nuisance regressor. Segments shorter than
    4 step windows are not searched.

    Parameters
    ----------
    prep : PreparedEvent
        The prepared arrays (:func:`prepared_view`).
    cfg : dict
        The configuration (``estimate``, ``filters``, ``windows.period_s``).

    Returns
    -------
    list of dict
        Sorted by ``t0``: the fit of :func:`fit_transition` with ``z`` (the statistic at the
        peak) and ``shape_f`` (n,), the band-passed unit transition on ``prep.time``.

    Raises
    ------
    ConfigError
        From :func:`estimate_config` or :func:`cmoffset.estimator.filters.detrend`, for an invalid
        configuration.
    """
    ec = estimate_config(cfg)
    fc = flt.filter_config(cfg)
    fs = prep.fs
    t = prep.time
    lin = np.array(prep.lin_raw, float)  # gaps bridged linearly, pulses not
    if prep.pulse.any():
        lin = pls.bridge_flagged(lin, prep.pulse, prep.segments)
    half = int(round(float(ec["step_window_s"]) * fs))
    k = step_kernel(half)
    # the search runs below f_lp = 1 / (4 T) (21 mHz for the 12 s square wave): the sub-
    # manoeuvres' linear signal (a square wave at 1/T and its harmonics, with sidebands
    # 1/180 s from them) has nothing there, a step keeps its 1/f spectrum
    from scipy.signal import butter, fftconvolve, sosfiltfilt

    period = float(with_defaults(cfg, "windows")["period_s"])
    lp = butter(4, 1.0 / (4.0 * period), btype="lowpass", output="sos", fs=fs)
    out = []
    for seg in prep.segments:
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
            g_f[seg] = flt.filter_segments(g[seg][:, None], [slice(0, n)], prep.sos, fc["detrend"],
                                           prep.zero_phase)[:, 0]
            out.append({**fit, "z": float(z[i]), "shape_f": g_f})
            cand = cand[np.abs(cand - i) > 2 * half]
    if out:
        log.info("%d step(s) of the linear accelerations (eclipse transitions?) at %s", len(out),
                 ", ".join(f"{o['t0']:.1f}" for o in out))
    return sorted(out, key=lambda o: o["t0"])

def noise_runs(prep, windows, guard):
    """Contiguous runs of good filtered samples away from all windows and steps.

    A sample is left out within ± ``guard`` of a window, and within ± (guard + duration) of a
    step of the linear accelerations (``prep.steps``: its band-passed transient is not
    noise), or when it is bad or its filtered value is not finite.

    Parameters
    ----------
    prep : PreparedEvent
        The prepared arrays (:func:`prepared_view`), optionally with ``steps``
        (:func:`detect_transitions`).
    windows : list of dict
        The sub-manoeuvres as records (:func:`window_records`).
    guard : float
        Guard (s).

    Returns
    -------
    list of slice
        The runs, segment by segment.
    """
    t = prep.time
    ok = ~prep.bad & np.all(np.isfinite(prep.lin_f), axis=1)
    for w in windows:
        ok &= ~((t >= w["start"] - guard) & (t <= w["stop"] + guard))
    for st in prep.steps:
        ok &= ~(np.abs(t - st["t0"]) <= guard + st["duration_s"])
    runs = []
    for seg in prep.segments:
        o = ok[seg]
        if not o.any():
            continue
        d = np.diff(np.concatenate([[0], o.astype(int), [0]]))
        for a, b in zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]):
            runs.append(slice(seg.start + a, seg.start + b))
    return runs


def noise_psd_outside_windows(prepared, windows, cfg: dict):
    """PSD of the unfiltered linear accelerations outside the windows (the Cramér–Rao fallback).

    The good samples away from every window (± ``estimate.guard_s``, :func:`noise_runs`),
    each run detrended (linear), averaged by Welch over the runs
    (:func:`cmoffset.estimator.noise.psd_from_runs`, segments of ``estimate.psd_nperseg``).
    What 02_spectra writes as ``noise_psd`` and :func:`cmoffset.event.solve_event` takes as
    ``noise_psd``.

    Parameters
    ----------
    prepared : xarray.Dataset
        The prepared event (:func:`prepare_event`, or filtered.nc read back): ``lin_acc``
        (short gaps bridged, unfiltered, AF), the flags and attrs ``sampling_hz``.
    windows : pandas.DataFrame or list of dict
        The sub-manoeuvres (:func:`window_records`).
    cfg : dict
        The configuration (``estimate.guard_s``, ``estimate.psd_nperseg``).

    Returns
    -------
    f_hz : ndarray or None
        Frequencies (Hz); None when no run is as long as one Welch segment.
    psd : ndarray, shape (f, 3) or None
        One-sided PSD (m² s⁻⁴ Hz⁻¹, AF); None as ``f_hz``.
    n_segments : int
        Welch segments averaged.
    runs : list of slice
        The runs of samples used.
    """
    ec = estimate_config(cfg)
    runs = noise_runs(prepared_view(prepared), window_records(windows), float(ec["guard_s"]))
    x = np.array(prepared["lin_acc"].values, float, copy=True)
    for r in runs:
        x[r] = flt.detrend(x[r], "linear")
    f_hz, psd, n_segments = noise.psd_from_runs(x, runs, float(prepared.attrs["sampling_hz"]),
                                                int(ec["psd_nperseg"]))
    return f_hz, psd, n_segments, runs
