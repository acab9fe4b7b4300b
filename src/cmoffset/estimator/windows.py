"""Sub-manoeuvre detection from the ACC1A angular accelerations alone.

Inside each CoM calibration campaign (its span in the SCE, :mod:`cmoffset.io.sce`) the MTQ square wave (period ``windows.period_s`` = 12 s,
83 mHz) drives the satellite about one axis for ``windows.duration_s`` = 180 s. Detection:

1. the angular accelerations are band-passed with the cascade of :mod:`cmoffset.estimator.filters`
   (per contiguous segment) and demodulated at f0 = 1/period (lock-in: multiply by
   exp(-2πi f0 t), average over two periods); the envelope 2|z| per AF axis;
2. the noise scale of the envelope is taken from its 25 % quantile over all the data
   (a Rayleigh variable: q25 = 0.7585 σ), so it is robust whether a bracket holds one
   sub-manoeuvre or seven; a sub-manoeuvre holds its amplitude for the whole duration,
   a thruster pulse or a filter transient for about one lock-in average, so the
   combined SNR is first passed through a grey opening over ``windows.min_duration_s``
   - 2 periods (sub-manoeuvres from that length on survive it, whatever their nominal
   length; pulses neither form windows nor raise the half-of-local-maximum threshold
   that masks a neighbouring sub-manoeuvre); samples inside a bracket with that steady
   SNR > ``windows.min_snr`` σ (and > half its maximum within ± 4 periods, so that a weak
   burst a couple of minutes from a strong one is kept) form candidate windows, split
   where the dominant axis changes for longer than min(0.3 ``duration_s``, 0.9
   ``min_duration_s``) (shorter stretches, where a cross-coupled axis leads, stay with
   their neighbour);
3. edges are refined on the raw ω̇ minus a local cubic trend (slow torques and biases
   removed, the burst's sharp edges intact), all three axes together (the
   cross-coupled axes follow the slowly turning field and may change sign within a
   window): the square wave's switching phase t0 by a matched-filter grid search (0.02 s),
   then the burst as the run of half-cycles on the grid t0 + k T/2 whose mean amplitude
   vector is large — of the nominal length ``windows.duration_s`` when the run is within
   two half-cycles of it; a half-cycle emptied by a data gap does not end the run; a
   candidate is refined as a whole (a burst of any length is one run) and what its run
   leaves over on either side is refined in turn;
4. a window shorter than ``min_duration_s`` (less half a period), whose half-cycles do
   not keep the square wave's sign above their noise (``refine_edges`` with ``min_snr``),
   or whose envelope is not steady (q25/q75 of the envelope inside it < 1/2, see
   ``envelope_steadiness``) is rejected as a transient.

The AF axis of the dominant angular acceleration gives the kind through the AF->SRF mapping
(``af_to_srf``): roll = SRF X, pitch = SRF Y, yaw = SRF Z. The windows are counted per SOE
bracket (logged, ``attrs["windows_per_bracket"]``); when MAG1B is given, the square-wave
bursts of its torquer currents are found the same way (:func:`mag1b_bursts`) and compared
with the ACC windows -- counts, edge differences, either side's unmatched ones -- in the log
and ``attrs["mag1b"]`` (:func:`compare_with_mag1b`); the windows themselves come from the
ACC alone.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd
from scipy import ndimage

from cmoffset.estimator import filters as flt
from cmoffset.estimator.signal_model import square_wave_phase
from cmoffset.config import with_defaults
from cmoffset.frames import AXES, srf_from_af_matrix

log = logging.getLogger(__name__)

KINDS_SRF = ("roll", "pitch", "yaw")  # rotation about SRF X, Y, Z
COLUMNS = ["kind", "axis", "start", "stop", "score"]


def kind_of_af_axis(af_axis: str, af_to_srf: dict | None = None) -> str:
    """roll | pitch | yaw for a rotation about the given AF axis (via the frame mapping).

    The kind is that of the SRF axis (X roll, Y pitch, Z yaw) the AF axis maps to.

    Parameters
    ----------
    af_axis : {"x", "y", "z"}
        The AF axis of the rotation.
    af_to_srf : dict, optional
        The AF->SRF mapping (config ``af_to_srf``, :func:`cmoffset.frames.srf_from_af_matrix`);
        default the GRACE convention (X_AF = Y_SRF: AF x is pitch).

    Returns
    -------
    str
        "roll", "pitch" or "yaw".
    """
    R = srf_from_af_matrix(af_to_srf)
    j = AXES.index(af_axis)
    return KINDS_SRF[int(np.argmax(np.abs(R[:, j])))]


def lockin_envelope(x, t, f0_hz: float, fs_hz: float, avg_s: float) -> np.ndarray:
    """Amplitude of the f0 component of ``x``: 2 |moving average of x e^(-2πi f0 t)|.

    The phase is taken from ``t[0]``; the moving average runs over round(avg_s fs) samples,
    ends padded by the nearest value.

    Parameters
    ----------
    x : array_like, shape (time, n)
        Data on a uniform grid (e.g. band-passed angular accelerations, rad/s²).
    t : array_like, shape (time,)
        Sample times (s).
    f0_hz : float
        Demodulation frequency (Hz; 1/period, 83 mHz).
    fs_hz : float
        Sampling rate (Hz).
    avg_s : float
        Length of the moving average (s; two periods in :func:`detect_windows`).

    Returns
    -------
    ndarray, shape (time, n)
        The envelope: the amplitude of a sinusoid at f0 (unit of ``x``).

    Raises
    ------
    ValueError
        When ``x`` is not two-dimensional with one row per epoch of ``t``.
    """
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[0] != np.size(t):
        raise ValueError(f"lockin_envelope: x has shape {x.shape}; expected (time, n) with time = {np.size(t)}")
    ph = np.exp(-2j * np.pi * f0_hz * (np.asarray(t) - t[0]))[:, None]
    z = x * ph
    n = max(1, int(round(avg_s * fs_hz)))
    zr = ndimage.uniform_filter1d(z.real, n, axis=0, mode="nearest")
    zi = ndimage.uniform_filter1d(z.imag, n, axis=0, mode="nearest")
    return 2.0 * np.hypot(zr, zi)


def _runs(mask):
    d = np.diff(np.concatenate([[0], np.asarray(mask, int), [0]]))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def refine_edges(t, x, start0: float, stop0: float, period_s: float, search_s: float = 30.0,
                 duration_s: float | None = None, min_snr: float | None = None):
    """Onset and end of a square-wave burst in ``x`` near the coarse [start0, stop0].

    The MTQ square wave switches sharply, and the burst begins and ends with a switch, so
    its edges lie on the grid t0 + k T/2 of the square wave's switching times. A local cubic
    trend (slow torques, biases) over the stretch ± (search_s + T) is removed first. The phase t0
    is found by a 0.02 s grid search of Σ (x·sq)² over the burst's interior (matched filter, all
    axes together: insensitive to an axis changing sign within the window); then every
    half-cycle of the grid gets its mean amplitude h_k = |mean(x·sq)|, and the burst is the
    contiguous run of half-cycles with h_k above half the interior's median (a half-cycle
    emptied by a data gap does not end it). When the run's length is within two half-cycles of
    ``duration_s``, the run of exactly that length with the largest summed amplitude is taken.
    With ``min_snr``, a run is no burst (amplitude NaN) when the median over it of |d_k|, d_k the
    mean of two neighbouring sign-corrected half-cycle means (a level alternating with the square
    wave's sign cancels in it), is not above ``min_snr`` / 2 times that of noise, 1.54 σ_h / √2
    (σ_h from the lower quartile of the half-cycles outside the run).

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (GPS s).
    x : array_like, shape (time,) or (time, n)
        Data holding the burst (e.g. raw angular accelerations, rad/s², or MAG1B currents).
    start0, stop0 : float
        Coarse start and stop of the burst (GPS s).
    period_s : float
        Period T of the square wave (s).
    search_s : float, optional
        How far beyond [start0, stop0] the edges are searched (s; default 30).
    duration_s : float, optional
        Nominal burst length (s; ``windows.duration_s``); None: no snapping to it.
    min_snr : float, optional
        The square-wave test above; None: no test.

    Returns
    -------
    start, stop : float
        The burst's first and last switch (GPS s); ``start0``, ``stop0`` when no burst is found.
    amplitude : float
        The median half-cycle amplitude over the interior (unit of ``x``); NaN when there is no
        burst.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    half = period_s / 2
    # local cubic trend (slow torques, biases) from the stretch around the burst; the
    # square wave over whole periods is nearly orthogonal to it
    loc = (t >= start0 - search_s - period_s) & (t < stop0 + search_s + period_s)
    t, x = t[loc], x[loc]
    tc = (t - t.mean()) / max(np.ptp(t), 1.0)
    V = np.vander(tc, 4)
    x = x - V @ np.linalg.lstsq(V, x, rcond=None)[0]
    inner = (t >= start0 + period_s) & (t < stop0 - period_s)
    if inner.sum() < 10:
        inner = (t >= start0) & (t < stop0)
    ti, xi = t[inner], x[inner]
    grid = np.arange(0.0, half, 0.02)
    # sum over axes of the squared correlations: insensitive to an axis changing sign
    # within the window (cross-coupled axes follow the slowly turning field)
    corr = np.array([np.sum((square_wave_phase(ti, g, period_s) @ xi) ** 2) for g in grid])
    # the sampled square wave is the same for every t0 between two samples: take the middle
    # of the plateau of maximal correlation (the edge to within half a sample)
    i = int(np.argmax(corr))
    top = corr >= corr[i] * (1.0 - 1e-9)
    a_, b_ = i, i
    while a_ > 0 and top[a_ - 1]:
        a_ -= 1
    while b_ < grid.size - 1 and top[b_ + 1]:
        b_ += 1
    t0 = float(0.5 * (grid[a_] + grid[b_]))
    k0 = int(np.floor((start0 - search_s - t0) / half))
    k1 = int(np.ceil((stop0 + search_s - t0) / half))
    edges = t0 + half * np.arange(k0, k1 + 1)
    sq = square_wave_phase(t, t0, period_s)
    h = np.full(edges.size - 1, np.nan)
    a_vec = np.full((edges.size - 1, x.shape[1]), np.nan)
    for k in range(edges.size - 1):
        m = (t >= edges[k]) & (t < edges[k + 1])
        if m.sum() >= 0.5 * half * (1.0 / np.median(np.diff(t))):
            a_vec[k] = np.mean(x[m] * sq[m][:, None], axis=0)
            h[k] = np.linalg.norm(a_vec[k])
    mid = 0.5 * (edges[:-1] + edges[1:])
    interior = (mid > start0 + period_s) & (mid < stop0 - period_s) & np.isfinite(h)
    if not interior.any():
        interior = (mid > start0) & (mid < stop0) & np.isfinite(h)
    if not interior.any():
        return start0, stop0, float("nan")
    ref = float(np.median(h[interior]))
    on = np.nan_to_num(h, nan=-np.inf) > 0.5 * ref
    # the run of "on" half-cycles that holds the interior's centre
    centre = int(np.argmin(np.abs(mid - 0.5 * (start0 + stop0))))
    if not on[centre]:
        cands = np.nonzero(on & interior)[0]
        if cands.size == 0:
            return start0, stop0, float("nan")
        centre = int(cands[np.argmin(np.abs(cands - centre))])
    # a half-cycle without enough samples (a data gap) is unknown, not "off": the run goes
    # on across it when an "on" half-cycle follows (the burst does not stop for a gap)
    gap = ~np.isfinite(h)
    a = centre
    while a > 0 and (on[a - 1] or gap[a - 1]):
        a -= 1
    b = centre
    while b < on.size - 1 and (on[b + 1] or gap[b + 1]):
        b += 1
    while a < centre and gap[a]:
        a += 1
    while b > centre and gap[b]:
        b -= 1
    n_run = b - a + 1
    # the run must be a square wave: its sign-corrected half-cycle means a_k keep their sign,
    # so the mean of two neighbours d_k = (a_k + a_k+1) / 2 keeps the amplitude, while a level
    # (e.g. the pointing control reacting to a thruster pulse) alternates with the square
    # wave's sign and cancels in it. Noise: σ_h per component of a_k, from the half-cycles
    # outside the run (|a_k| there the norm of 3 Gaussian means: a Maxwell variable, lower
    # quartile 1.10 σ_h), so |d_k| of noise has the median 1.54 σ_h / √2. A burst's median
    # |d_k| over the run (robust to the few half-cycles a pulse spoils) stands min_snr / 2
    # times above that (the envelope's SNR min_snr averages 2 periods = 4 half-cycles)
    out = np.isfinite(h) & ((np.arange(h.size) < a) | (np.arange(h.size) > b))
    if min_snr is not None and out.sum() >= 4 and b > a:
        sigma_h = float(np.quantile(h[out], 0.25)) / 1.10
        d = np.linalg.norm(0.5 * (a_vec[a:b] + a_vec[a + 1:b + 1]), axis=1)
        d = d[np.isfinite(d)]
        if d.size and not np.median(d) > 0.5 * float(min_snr) * 1.54 * sigma_h / np.sqrt(2.0):
            return start0, stop0, float("nan")
    if duration_s and abs(n_run - round(duration_s / half)) <= 2:
        # nominal length (paper Table 1): the run of that many half-cycles with the largest
        # summed amplitude (a matched filter on the half-cycle amplitudes)
        n = int(round(duration_s / half))
        hh = np.nan_to_num(h, nan=0.0)
        c = np.concatenate([[0.0], np.cumsum(hh)])
        lo, hi = max(0, a - 3), min(h.size - n, a + 3)
        if hi >= lo:
            a = lo + int(np.argmax([c[i + n] - c[i] for i in range(lo, hi + 1)]))
            b = a + n - 1
    return float(edges[a]), float(edges[b + 1]), ref


def _bracket_records(brackets):
    if brackets is None:
        return []
    if hasattr(brackets, "to_dict"):
        return [(float(r["start"]), float(r["stop"])) for r in brackets.to_dict("records")]
    return [(float(a), float(b)) for a, b in brackets]


def envelope_steadiness(t, env, start: float, stop: float, period_s: float) -> float:
    """q25 / q75 of the lock-in envelope over the window without its two-period flanks.

    The envelope of a square-wave burst is flat over the burst (lock-in ramps of one average
    = 2 periods at each end): ≈ 1. A pulse or a filter transient is a peak on its own
    skirts: ≪ 1.

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (GPS s).
    env : array_like, shape (time,)
        The envelope or its SNR (:func:`lockin_envelope`).
    start, stop : float
        The window (GPS s).
    period_s : float
        Period of the square wave (s).

    Returns
    -------
    float
        The ratio in [0, 1]; NaN when the interior holds no finite sample or q75 is not positive.
    """
    t = np.asarray(t, float)
    m = (t >= start + 2 * period_s) & (t < stop - 2 * period_s)
    e = np.asarray(env, float)[m]
    e = e[np.isfinite(e)]
    if e.size == 0:
        return float("nan")
    q25, q75 = np.quantile(e, [0.25, 0.75])
    return float(q25 / q75) if q75 > 0 else float("nan")


def _merge_short_pieces(pieces, t, min_len_s: float):
    """Merge every piece (i0, i1) shorter than ``min_len_s`` into its shorter neighbour."""
    pieces = [list(p) for p in pieces]
    while len(pieces) > 1:
        lens = [t[p1 - 1] - t[p0] for p0, p1 in pieces]
        k = int(np.argmin(lens))
        if lens[k] >= min_len_s:
            break
        if k == 0:
            j = 1
        elif k == len(pieces) - 1:
            j = k - 1
        else:
            j = k - 1 if lens[k - 1] <= lens[k + 1] else k + 1
        lo, hi = min(k, j), max(k, j)
        pieces[lo:hi + 1] = [[pieces[lo][0], pieces[hi][1]]]
    return [tuple(p) for p in pieces]


def _lockin_snr(acc_ds, cfg: dict, period: float):
    """Step 1-2: the band-passed ω̇ and its lock-in SNR at 1/period.

    Short gaps bridged, the cascade per contiguous segment (zero phase), the envelope per AF
    axis, its noise scale from the 25 % quantile (Rayleigh: q25 = 0.7585 σ). Returns
    (t, ang, snr (time, 3), snr_max (time,) combined over the axes, dom (time,) the dominant
    axis), or None when too few samples have a finite envelope."""
    fc = flt.filter_config(cfg)
    fs = float(acc_ds.attrs.get("sampling_hz", 10.0))
    ds = acc_ds.transpose("time", "axis").sel(axis=list(AXES))
    t = np.asarray(ds["time"].values, float)
    ang = np.asarray(ds["ang_acc"].values, float)
    t, ang, bridged = flt.bridge_short_gaps(t, ang, fs, float(fc["bridge_max_s"]))
    segs = flt.contiguous_segments(t, fs, acc_ds.attrs.get("gap_starts", ()), acc_ds.attrs.get("gap_stops", ()))
    sos = flt.butterworth_cascade(fc["cascade"], fs)
    bp = flt.filter_segments(ang, segs, sos, fc["detrend"], True)

    env = np.full_like(bp, np.nan)
    for s in segs:
        if s.stop - s.start > 2:
            env[s] = lockin_envelope(bp[s], t[s], 1.0 / period, fs, 2 * period)
    good = np.all(np.isfinite(env), axis=1)
    if good.sum() < 10 * period * fs:
        log.warning("too little ACC1A data (%d usable samples) to detect sub-manoeuvres", int(good.sum()))
        return None
    sigma = np.nanquantile(env[good], 0.25, axis=0) / 0.7585
    snr = env / sigma[None, :]
    # combined over the axes (the cross-coupled axes share the burst's time profile)
    snr_max = np.sqrt(np.sum(np.where(np.isfinite(snr), snr, 0.0) ** 2, axis=1))
    dom = np.argmax(np.where(np.isfinite(snr), snr, 0.0), axis=1)
    return t, ang, snr, snr_max, dom


def _bracket_runs(t, steady, b0: float, b1: float, period: float, fs: float, min_snr: float):
    """Step 2: the runs (i0, i1) of samples of one bracket whose steady SNR exceeds
    ``min_snr`` and half its local maximum, holes shorter than one period closed."""
    inb = (t >= b0 - period) & (t <= b1 + period)
    # half of the local maximum: the lock-in average of a burst crosses it at the burst's
    # edges (and the filters' ringing of a strong burst stays below it)
    # the local maximum over ± 4 periods: enough to reach a burst's plateau from its
    # lock-in ramp (2 T) and past a strong burst's filter ringing, short enough that a
    # weak burst a couple of minutes from a strong one is not masked by it
    local_max = ndimage.maximum_filter1d(np.where(inb, steady, 0.0), int(8 * period * fs), mode="constant")
    det = inb & (steady > np.maximum(min_snr, 0.5 * local_max))
    # close holes shorter than one period
    det = ndimage.binary_closing(det, np.ones(int(period * fs), bool)) & inb
    return _runs(det)


def _split_at_axis_changes(dom, a: int, b: int, t, period: float, fs: float, min_piece: float):
    """Step 2: the run [a, b) split where the dominant axis changes for longer than one
    period, pieces shorter than ``min_piece`` (s) merged into their shorter neighbour."""
    # split where the dominant axis changes (smoothed over two periods)
    d = dom[a:b]
    pieces = []
    start = a
    for k in range(1, d.size):
        if d[k] != d[k - 1]:
            # accept a change only if it persists for > one period
            nxt = d[k: k + int(period * fs)]
            if nxt.size and np.all(nxt == d[k]):
                pieces.append((start, a + k))
                start = a + k
    pieces.append((start, b))
    # an axis change marks two sub-manoeuvres only if both sides are long enough to be
    # one: a short stretch where a cross-coupled axis leads (it follows the slowly
    # turning field) belongs to its neighbour
    return _merge_short_pieces(pieces, t, min_piece)


def _refined_windows(t, ang, snr, snr_max, s0: float, s1: float, ax: int, period: float, duration: float,
                     min_duration: float, min_snr: float, af_to_srf) -> list[dict]:
    """Steps 3-4: the windows of the candidate stretch [s0, s1] on AF axis ``ax``.

    The stretch is refined as a whole (:func:`refine_edges`); what it leaves over on either
    side, if long enough to be a sub-manoeuvre of its own (two bursts whose envelopes merged),
    is refined next. A result too short, not a square wave or not steady
    (:func:`envelope_steadiness` < 1/2) is rejected as a transient (logged)."""
    rows = []
    todo = [(s0, s1)]
    while todo:
        e0, e1 = todo.pop()
        st, sp, amp = refine_edges(t, ang, e0, e1, period, search_s=min(60.0, duration / 3),
                                   duration_s=duration, min_snr=min_snr)
        if np.isfinite(amp) and sp > st:
            if st - e0 >= min_duration + period:
                todo.append((e0, st - period))
            if e1 - sp >= min_duration + period:
                todo.append((sp + period, e1))
        inwin = (t >= st) & (t < sp)
        steadiness = envelope_steadiness(t, snr_max, st, sp, period)
        if not np.isfinite(amp) or sp - st < min_duration - 0.5 * period or not steadiness >= 0.5:
            # a pulse or a transient (its envelope a peak on its own skirts), not a
            # sub-manoeuvre (steady over the whole duration)
            log.info("candidate %.1f-%.1f rejected: %.0f s long, envelope steadiness %.2f",
                     st, sp, sp - st, steadiness)
            continue
        score = float(np.median(snr[inwin, ax])) if inwin.any() else float("nan")
        rows.append({"kind": kind_of_af_axis(AXES[ax], af_to_srf), "axis": AXES[ax],
                     "start": st, "stop": sp, "score": score})
    return rows


def _report_windows(out: pd.DataFrame, brs, period: float, duration: float, min_snr: float,
                    min_duration: float, mag_ds) -> None:
    """What the SOE brackets and MAG1B say about the windows: logged and in ``out.attrs``
    (``windows_per_bracket``; ``mag1b`` with ``mag_ds``). Reported, never required."""
    log.info("%d sub-manoeuvre window(s): %s", len(out), ", ".join(out["kind"]) if len(out) else "none")
    per_bracket = [int(((out["start"] >= b0 - period) & (out["stop"] <= b1 + period)).sum()) for b0, b1 in brs]
    for (b0, b1), n_in in zip(brs, per_bracket):
        log.info("SOE bracket %.1f-%.1f (%.1f h): %d window(s) from the ACC", b0, b1, (b1 - b0) / 3600.0, n_in)
    out.attrs["windows_per_bracket"] = per_bracket
    if mag_ds is not None:
        try:
            out.attrs["mag1b"] = compare_with_mag1b(out, mag1b_bursts(mag_ds, brs, period, duration, min_snr,
                                                                      min_duration), period)
        except (KeyError, ValueError, IndexError) as exc:   # an optional cross-check: say so, go on
            log.warning("MAG1B comparison not made: %s: %s", type(exc).__name__, exc)


def detect_windows(acc_ds, brackets, cfg: dict, mag_ds=None) -> pd.DataFrame:
    """Sub-manoeuvre windows from the ACC1A angular accelerations alone (module docstring, steps 1-4).

    Short gaps are bridged, the angular accelerations band-passed per segment (zero phase) and
    demodulated at 1/period; the candidates of each bracket are refined
    (:func:`refine_edges`) and rejected as transients when too short, not a square wave, or
    not steady (:func:`envelope_steadiness` < 1/2).

    Parameters
    ----------
    acc_ds : xarray.Dataset
        ACC1A (``ang_acc`` (time, axis) in AF, rad/s²; ``time`` GPS s; attrs ``sampling_hz``,
        ``gap_starts``, ``gap_stops``).
    brackets : pandas.DataFrame or sequence of (start, stop) or None
        The event's campaign spans (GPS s; the events index's ``brackets``, from
        :func:`cmoffset.io.sce.sce_events`); None = the whole dataset.
    cfg : dict
        The configuration (``windows``: period_s, duration_s, min_snr, min_duration_s;
        ``filters``; ``af_to_srf``).
    mag_ds : xarray.Dataset, optional
        MAG1B (``time``, ``mtq_current``) for the cross-check of :func:`compare_with_mag1b`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`: kind (roll | pitch | yaw), axis (AF axis of the dominant
        angular acceleration), start, stop (GPS s) and score (median lock-in SNR, envelope /
        noise σ, in the window), sorted by start; empty when there is too little data. attrs
        ``windows_per_bracket`` (list of int) and, with ``mag_ds``, ``mag1b``.

    Raises
    ------
    ConfigError
        From :func:`cmoffset.estimator.filters.butterworth_cascade` or :func:`cmoffset.estimator.filters.detrend`,
        for an invalid ``filters`` section.
    """
    wc = with_defaults(cfg, "windows")
    period = float(wc["period_s"])
    duration = float(wc["duration_s"])
    min_snr = float(wc["min_snr"])
    # sub-manoeuvres of any length from min_duration_s on (paper Table 1: 180 s; shorter and
    # longer ones must not vanish): the steady level is held over min_duration - 2 periods
    # (the lock-in average of a burst of length L is flat over L - 2T), still longer than
    # the envelope of a pulse or a filter transient (about one average, 2 T)
    min_duration = float(wc["min_duration_s"])
    fs = float(acc_ds.attrs.get("sampling_hz", 10.0))
    steady_n = max(1, int(round(max(min_duration - 2 * period, 2 * period) * fs)))
    lockin = _lockin_snr(acc_ds, cfg, period)
    if lockin is None:
        return pd.DataFrame(columns=COLUMNS)
    t, ang, snr, snr_max, dom = lockin
    # a sub-manoeuvre holds its 83 mHz amplitude for the whole duration; a thruster pulse or a
    # filter transient lasts about one lock-in average (2 periods). The grey opening over
    # half the duration (the largest level held for that long around each sample) keeps
    # the burst's plateau and flanks and removes the short spikes before any threshold
    steady = ndimage.grey_opening(snr_max, size=steady_n, mode="nearest")
    brs = _bracket_records(brackets) or [(t[0], t[-1])]
    min_piece = min(0.3 * duration, 0.9 * min_duration)
    rows = []
    for b0, b1 in brs:
        for a, b in _bracket_runs(t, steady, b0, b1, period, fs, min_snr):
            for p0, p1 in _split_at_axis_changes(dom, a, b, t, period, fs, min_piece):
                if (t[p1 - 1] - t[p0]) < min_piece:
                    continue
                ax = int(np.bincount(dom[p0:p1], minlength=3).argmax())
                rows += _refined_windows(t, ang, snr, snr_max, t[p0], t[p1 - 1], ax, period, duration,
                                         min_duration, min_snr, cfg.get("af_to_srf"))
    out = pd.DataFrame(rows, columns=COLUMNS)
    if len(out):
        out = out.sort_values("start").drop_duplicates(subset=["start"]).reset_index(drop=True)
    _report_windows(out, brs, period, duration, min_snr, min_duration, mag_ds)
    return out


def mag1b_bursts(mag_ds, brackets, period_s: float, duration_s: float, min_snr: float,
                 min_duration_s: float) -> list[tuple[float, float]]:
    """The MTQ square-wave bursts in the MAG1B torquer currents (2 Hz in flight MAG1B; any rate).

    The currents carry the commanded square wave itself, so the same two steps as for the
    ACC serve: the lock-in envelope at 1/period (noise from its lower quartile, a Rayleigh
    variable) over ``min_snr`` and half its maximum within ± 4 periods, then the edges on the
    switching grid (:func:`refine_edges`, to within the 1 s sampling).

    Parameters
    ----------
    mag_ds : xarray.Dataset
        MAG1B: ``time`` (GPS s), ``mtq_current`` (time, torquer; mA).
    brackets : sequence of (start, stop)
        The event's campaign spans (GPS s); only bursts within ± one period of them count.
    period_s : float
        Period of the square wave (s).
    duration_s : float
        Nominal burst length (s).
    min_snr : float
        Detection threshold (envelope / noise σ).
    min_duration_s : float
        Shortest burst (s): a run shorter than half of it is not refined, a refined burst
        shorter than it less half a period is left out.

    Returns
    -------
    list of tuple of float
        (start, stop) of each burst (GPS s), sorted; empty for fewer than 10 periods of data.
    """
    t = np.asarray(mag_ds["time"].values, float)
    cur = np.asarray(mag_ds["mtq_current"].values, float)
    if t.size < 2 or t[-1] - t[0] < 10 * period_s:
        return []
    fs = 1.0 / float(np.median(np.diff(t)))
    cur = cur - np.median(cur, axis=0)
    env = lockin_envelope(cur, t, 1.0 / period_s, fs, 2 * period_s)
    sigma = np.quantile(env, 0.25, axis=0) / 0.7585
    # A torquer that is off most of the time reads exactly 0 mA outside its bursts (flight MAG1B
    # writes the unused torquers so; the simulator writes the commanded levels): its envelope has
    # no noise floor (q25 = 0, or float round-off). That is no reason to ignore it: a millionth of
    # its largest current stands for the floor, so its bursts count and the zeros do not.
    peak = np.max(np.abs(cur), axis=0)
    sigma = np.where(sigma > 1e-9 * peak, sigma, 1e-6 * peak)
    sigma = np.where(sigma > 0, sigma, np.inf)
    snr = np.sqrt(np.sum((env / sigma) ** 2, axis=1))
    local_max = ndimage.maximum_filter1d(snr, max(1, int(8 * period_s * fs)), mode="constant")
    det = (snr > np.maximum(min_snr, 0.5 * local_max))
    inb = np.zeros(t.size, bool)
    for b0, b1 in brackets:
        inb |= (t >= b0 - period_s) & (t <= b1 + period_s)
    det = ndimage.binary_closing(det, np.ones(max(1, int(period_s * fs)), bool)) & inb
    out = []
    for a, b in _runs(det):
        if t[b - 1] - t[a] < 0.5 * min_duration_s:
            continue
        st, sp, amp = refine_edges(t, cur, t[a], t[b - 1], period_s, search_s=min(60.0, duration_s / 3),
                                   duration_s=duration_s)
        if np.isfinite(amp) and sp - st >= min_duration_s - 0.5 * period_s:
            out.append((float(st), float(sp)))
    return sorted(set(out))


def compare_with_mag1b(windows: pd.DataFrame, bursts, period_s: float) -> dict:
    """ACC windows against the MAG1B bursts (logged; a warning when they disagree).

    A window and a burst are matched when they overlap by more than one period, each burst at
    most once, the largest overlap first.

    Parameters
    ----------
    windows : pandas.DataFrame
        The ACC windows (:func:`detect_windows`: start, stop in GPS s).
    bursts : list of tuple of float
        The MAG1B bursts (:func:`mag1b_bursts`: (start, stop) GPS s).
    period_s : float
        Period of the square wave (s).

    Returns
    -------
    dict
        ``n_windows``, ``n_mag1b``; ``matched``: list of {window, mag1b_start, mag1b_stop,
        d_start_s, d_stop_s} (ACC - MAG1B, s); ``acc_only``: the unmatched window positions;
        ``mag1b_only``: the unmatched bursts as [start, stop].
    """
    pairs, used = [], set()
    for i, w in windows.iterrows():
        best = None
        for j, (b0, b1) in enumerate(bursts):
            overlap = min(w["stop"], b1) - max(w["start"], b0)
            if overlap > period_s and j not in used and (best is None or overlap > best[1]):
                best = (j, overlap)
        if best is not None:
            used.add(best[0])
            b0, b1 = bursts[best[0]]
            pairs.append({"window": int(i), "mag1b_start": b0, "mag1b_stop": b1,
                          "d_start_s": float(w["start"] - b0), "d_stop_s": float(w["stop"] - b1)})
    res = {"n_windows": int(len(windows)), "n_mag1b": len(bursts), "matched": pairs,
           "acc_only": [int(i) for i in range(len(windows)) if i not in {p["window"] for p in pairs}],
           "mag1b_only": [list(b) for j, b in enumerate(bursts) if j not in used]}
    if pairs:
        ds = np.array([[p["d_start_s"], p["d_stop_s"]] for p in pairs])
        log.info("MAG1B: %d torquer burst(s), ACC: %d window(s), %d matched; ACC - MAG1B edges: "
                 "start %+.2f..%+.2f s, stop %+.2f..%+.2f s", len(bursts), len(windows), len(pairs),
                 ds[:, 0].min(), ds[:, 0].max(), ds[:, 1].min(), ds[:, 1].max())
    else:
        log.info("MAG1B: %d torquer burst(s), ACC: %d window(s), none matched", len(bursts), len(windows))
    if res["acc_only"] or res["mag1b_only"]:
        log.warning("MAG1B and ACC disagree: ACC windows without a torquer burst %s; torquer bursts "
                    "without an ACC window %s", res["acc_only"], res["mag1b_only"])
    return res


#: the first line of windows.csv: the time scale of its time columns
CSV_NOTE = ("# start, stop: GPS time, seconds past 2000-01-01 12:00:00 GPS (J2000; not UTC); "
            "kind roll|pitch|yaw, axis of the rocking (AF), score: detection strength")


def write_windows_csv(path, windows: pd.DataFrame):
    """windows.csv, atomically: the note :data:`CSV_NOTE` (its time scale), then :data:`COLUMNS`.

    Parameters
    ----------
    path : str or Path
    windows : pandas.DataFrame
        The sub-manoeuvres (:func:`detect_windows`).

    Returns
    -------
    Path
    """
    from cmoffset.atomic import write_text_atomic

    return write_text_atomic(path, CSV_NOTE + "\n" + pd.DataFrame(windows)[COLUMNS].to_csv(index=False))


def read_windows_csv(path) -> pd.DataFrame:
    """windows.csv as a DataFrame (its ``#`` note line skipped; a file without it reads the same).

    Parameters
    ----------
    path : str or Path
        The file (:func:`write_windows_csv`).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS` (start, stop in GPS s).
    """
    return pd.read_csv(path, comment="#")
