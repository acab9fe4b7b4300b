"""Band-pass filtering of the ACC1A accelerations to the manoeuvre band (paper section 2.1).

The paper extracts the 83 mHz calibration signal with a cascade of Butterworth filters: a
3rd-order high-pass at 30 mHz (gravity gradient), a 5th-order high-pass at 40 mHz
(non-gravitational forces) and a 4th-order low-pass at 166 mHz. Here the cascade is built
from ``config.yaml`` (``filters.cascade``) as second-order sections and applied either
zero-phase (``sosfiltfilt``, default, the response is then |H|^2) or causally (``sosfilt``).
Because the very same linear time-invariant filter is applied to the linear accelerations
and to every column of the design matrix, ``l = A d`` holds for the filtered quantities
whatever the filter's phase.

Data gaps (ACC1A attrs ``gap_starts``/``gap_stops``, gaps > 0.2 s): gaps up to
``filters.bridge_max_s`` are bridged by linear interpolation on the 10 Hz grid and the
bridged samples are flagged (never used as observations); longer gaps split the series into
contiguous segments that are detrended and filtered separately; the filter transients at
the segment edges are flagged over ``estimate.guard_s``.

Attitude-thruster pulses are found and bridged before any filtering, so that they never ring
through the filters into a window: :mod:`cmoffset.estimator.pulses`.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy import signal

from cmoffset.config import with_defaults
from cmoffset.errors import ConfigError

log = logging.getLogger(__name__)

_BTYPES = ("highpass", "lowpass", "bandpass", "bandstop")


def butterworth_cascade(cascade_cfg, fs_hz: float) -> np.ndarray:
    """Second-order sections of the Butterworth cascade of paper section 2.1.

    The paper's cascade is a 3rd-order high-pass at 30 mHz, a 5th-order high-pass at 40 mHz and
    a 4th-order low-pass at 166 mHz; each stage is designed by ``scipy.signal.butter(...,
    output="sos", fs=fs_hz)`` and the stages are stacked in the order given.

    Parameters
    ----------
    cascade_cfg : list of dict
        The list ``filters.cascade`` of config.yaml, each item ``{btype, order, cutoff_hz}``:
        ``btype`` one of highpass, lowpass, bandpass, bandstop; ``order`` >= 1; ``cutoff_hz``
        a frequency (Hz), or a pair for bandpass / bandstop.
    fs_hz : float
        Sampling rate (Hz; 10 Hz for ACC1A).

    Returns
    -------
    sos : ndarray, shape (n_sections, 6)
        The stacked second-order sections of all stages.

    Raises
    ------
    ConfigError
        When ``cascade_cfg`` is empty, an item lacks a key or has a non-integer order, ``btype``
        is unknown or ``order`` < 1, or a cutoff is not within 0 < f < fs/2.
    """
    if not cascade_cfg:
        raise ConfigError("filters.cascade: empty (expected a list of {btype, order, cutoff_hz})")
    parts = []
    for i, stage in enumerate(cascade_cfg):
        try:
            btype = str(stage["btype"]).lower()
            order = int(stage["order"])
            cutoff = stage["cutoff_hz"]
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"filters.cascade[{i}]: {stage!r} (expected {{btype, order, cutoff_hz}})") from None
        if btype not in _BTYPES or order < 1:
            raise ConfigError(f"filters.cascade[{i}]: btype={btype!r} order={order} "
                              f"(expected btype in {_BTYPES} and order >= 1)")
        cut = np.atleast_1d(np.asarray(cutoff, dtype=float))
        if np.any(cut <= 0) or np.any(cut >= fs_hz / 2):
            raise ConfigError(f"filters.cascade[{i}].cutoff_hz={cutoff} (expected 0 < f < fs/2 = {fs_hz / 2} Hz)")
        parts.append(signal.butter(order, cut if cut.size > 1 else float(cut[0]), btype=btype,
                                   output="sos", fs=fs_hz))
    return np.vstack(parts)


def cascade_response(sos: np.ndarray, f_hz, fs_hz: float, zero_phase: bool = True) -> np.ndarray:
    """Complex frequency response of the cascade at ``f_hz``.

    Parameters
    ----------
    sos : ndarray, shape (n_sections, 6)
        The cascade (:func:`butterworth_cascade`).
    f_hz : float or array_like
        Frequencies (Hz).
    fs_hz : float
        Sampling rate (Hz).
    zero_phase : bool, optional
        True (default) for the response of ``sosfiltfilt``, |H|², real; False for the causal
        ``sosfilt`` response H.

    Returns
    -------
    h : ndarray of complex, shape (n_f,)
        The response at each frequency (|H|² + 0j when ``zero_phase``).
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    _, h = signal.sosfreqz(sos, worN=f, fs=fs_hz)
    return np.abs(h) ** 2 + 0j if zero_phase else h


def group_delay_s(sos: np.ndarray, f_hz: float, fs_hz: float) -> float:
    """Group delay of the causal cascade at ``f_hz``: -dφ/dω by a central difference.

    The phase is differenced over f ± 1e-4 f (the zero-phase cascade has no delay).

    Parameters
    ----------
    sos : ndarray, shape (n_sections, 6)
        The cascade (:func:`butterworth_cascade`).
    f_hz : float
        Frequency (Hz), e.g. the 83 mHz manoeuvre line.
    fs_hz : float
        Sampling rate (Hz).

    Returns
    -------
    float
        Group delay (s) of ``sosfilt`` at ``f_hz``.
    """
    df = 1e-4 * f_hz
    _, h = signal.sosfreqz(sos, worN=np.array([f_hz - df, f_hz + df]), fs=fs_hz)
    dphi = np.angle(h[1] / h[0])
    return float(-dphi / (2 * np.pi * 2 * df))


def detrend(x, kind: str = "linear", axis: int = 0) -> np.ndarray:
    """Remove a trend before filtering: ``linear`` | ``constant`` | ``none``.

    The linear trend is the least-squares line per column, in closed form; a series of fewer
    than 2 samples along ``axis`` only loses its mean.

    Parameters
    ----------
    x : array_like
        Data, any shape (e.g. (time, 3) accelerations in m/s²).
    kind : {"linear", "constant", "none"}, optional
        Trend to remove (``filters.detrend``); "false" and "off" mean "none". Case-insensitive.
    axis : int, optional
        The time axis (default 0).

    Returns
    -------
    ndarray
        ``x`` as float, same shape, without its trend (a copy for "none").

    Raises
    ------
    ConfigError
        When ``kind`` is none of the above.
    """
    x = np.asarray(x, dtype=float)
    kind = str(kind).lower()
    if kind in ("none", "false", "off"):
        return x.copy()
    if kind not in ("linear", "constant"):
        raise ConfigError(f"filters.detrend: {kind!r} (expected linear | constant | none)")
    if kind == "constant" or x.shape[axis] < 2:
        return x - np.mean(x, axis=axis, keepdims=True)
    # least-squares line per column, closed form (much faster than a generic lstsq)
    xm = np.moveaxis(x, axis, 0)
    n = xm.shape[0]
    u = np.arange(n, dtype=float) - (n - 1) / 2.0
    u = u.reshape((n,) + (1,) * (xm.ndim - 1))
    slope = np.sum(u * xm, axis=0) / np.sum(u * u)
    out = xm - xm.mean(axis=0) - u * slope
    return np.moveaxis(out, 0, axis)


def apply_cascade(x, sos: np.ndarray, zero_phase: bool = True, axis: int = 0) -> np.ndarray:
    """Filter ``x`` along ``axis``: ``sosfiltfilt`` (zero phase) or causal ``sosfilt``.

    The zero-phase filter pads by min(n - 1, 3 (2 n_sections + 1)) samples, so that short
    segments can still be filtered.

    Parameters
    ----------
    x : array_like
        Data, any shape, sampled uniformly along ``axis``.
    sos : ndarray, shape (n_sections, 6)
        The cascade (:func:`butterworth_cascade`).
    zero_phase : bool, optional
        True (default) for ``sosfiltfilt`` (response |H|²), False for ``sosfilt``.
    axis : int, optional
        The time axis (default 0).

    Returns
    -------
    ndarray
        The filtered data, same shape as ``x``.
    """
    x = np.asarray(x, dtype=float)
    if zero_phase:
        padlen = min(x.shape[axis] - 1, 3 * (2 * len(sos) + 1))
        return signal.sosfiltfilt(sos, x, axis=axis, padlen=max(padlen, 0))
    return signal.sosfilt(sos, x, axis=axis)


def contiguous_segments(time, fs_hz: float = 10.0, gap_starts=(), gap_stops=(), tol: float = 0.5) -> list[slice]:
    """Index slices of the stretches of ``time`` without a gap.

    A gap is a step larger than ``(1 + tol) / fs_hz`` or an interval recorded in the ACC1A
    attrs ``gap_starts``/``gap_stops`` (either suffices).

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times (GPS s), increasing.
    fs_hz : float, optional
        Sampling rate (Hz; default 10).
    gap_starts, gap_stops : array_like, optional
        Recorded gaps (GPS s): the last sample before and the first sample after each gap.
    tol : float, optional
        Relative tolerance on the sampling step (default 0.5: a step > 1.5 / fs is a gap).

    Returns
    -------
    list of slice
        The non-empty segments, in time order, covering all samples (empty for empty ``time``).
    """
    t = np.asarray(time, dtype=float)
    if t.size == 0:
        return []
    breaks = set(np.nonzero(np.diff(t) > (1.0 + tol) / fs_hz)[0] + 1)
    for g0, g1 in zip(np.atleast_1d(gap_starts), np.atleast_1d(gap_stops)):
        i = int(np.searchsorted(t, float(g1), side="left"))
        if 0 < i < t.size and t[i - 1] <= float(g0) + 0.5 / fs_hz:
            breaks.add(i)
    edges = [0] + sorted(b for b in breaks if 0 < b < t.size) + [t.size]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def bridge_short_gaps(time, values, fs_hz: float = 10.0, max_gap_s: float = 1.0):
    """Fill gaps up to ``max_gap_s`` with linearly interpolated samples on the 1/fs grid.

    A step longer than 1.5 / fs and at most ``max_gap_s`` + 1.5 / fs is filled with
    round(step fs) - 1 samples. Longer gaps are left as they are (they split the series into
    segments, see :func:`contiguous_segments`).

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times (GPS s), increasing.
    values : array_like, shape (n, ...)
        Data at ``time`` (e.g. (n, 3) accelerations in m/s²).
    fs_hz : float, optional
        Sampling rate (Hz; default 10).
    max_gap_s : float, optional
        Longest gap bridged (s; ``filters.bridge_max_s``).

    Returns
    -------
    time_new : ndarray, shape (m,)
        ``time`` with the inserted samples, sorted.
    values_new : ndarray, shape (m, ...)
        The original values unchanged and the inserted ones interpolated per column.
    bridged : ndarray of bool, shape (m,)
        True for the inserted samples (never to be used as observations).
    """
    t = np.asarray(time, dtype=float)
    v = np.asarray(values, dtype=float)
    dt = 1.0 / fs_hz
    steps = np.diff(t)
    fill = np.nonzero((steps > 1.5 * dt) & (steps <= max_gap_s + 1.5 * dt))[0]
    if fill.size == 0:
        return t.copy(), v.copy(), np.zeros(t.size, bool)
    new_t = []
    for i in fill:
        n_new = int(round(steps[i] / dt)) - 1
        new_t.append(t[i] + dt * np.arange(1, n_new + 1))
    t_ins = np.concatenate(new_t)
    t_all = np.concatenate([t, t_ins])
    order = np.argsort(t_all, kind="stable")
    t_all = t_all[order]
    bridged = np.concatenate([np.zeros(t.size, bool), np.ones(t_ins.size, bool)])[order]
    v2 = v.reshape(t.size, -1)
    v_all = np.column_stack([np.interp(t_all, t, v2[:, j]) for j in range(v2.shape[1])])
    v_all[~bridged] = v2  # exact originals
    log.info("bridged %d short gaps (%d samples) by linear interpolation", fill.size, t_ins.size)
    return t_all, v_all.reshape((t_all.size,) + v.shape[1:]), bridged


def filter_segments(x, segments, sos: np.ndarray, detrend_kind: str = "linear",
                    zero_phase: bool = True) -> np.ndarray:
    """Detrend and filter each contiguous segment of ``x`` separately.

    Parameters
    ----------
    x : array_like, shape (time, ...)
        Data (e.g. linear accelerations, m/s², or a regressor of eq. 5).
    segments : list of slice
        Contiguous segments (:func:`contiguous_segments`).
    sos : ndarray, shape (n_sections, 6)
        The cascade (:func:`butterworth_cascade`).
    detrend_kind : {"linear", "constant", "none"}, optional
        Trend removed from each segment first (:func:`detrend`).
    zero_phase : bool, optional
        ``sosfiltfilt`` (default) or causal ``sosfilt`` (:func:`apply_cascade`).

    Returns
    -------
    ndarray, same shape as ``x``
        The filtered data; NaN outside the segments and in segments of fewer than 2 samples.

    Raises
    ------
    ConfigError
        From :func:`detrend`, for an unknown ``detrend_kind``.
    """
    x = np.asarray(x, dtype=float)
    out = np.full_like(x, np.nan)
    for seg in segments:
        if seg.stop - seg.start < 2:
            continue
        out[seg] = apply_cascade(detrend(x[seg], detrend_kind, axis=0), sos, zero_phase=zero_phase, axis=0)
    return out


def edge_mask(time, segments, guard_s: float) -> np.ndarray:
    """True for samples within ``guard_s`` of a segment's first or last sample (filter transients).

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times (GPS s).
    segments : list of slice
        Contiguous segments (:func:`contiguous_segments`).
    guard_s : float
        Guard length (s; ``estimate.guard_s``).

    Returns
    -------
    ndarray of bool, shape (n,)
        The transient mask (False outside the segments).
    """
    t = np.asarray(time, dtype=float)
    m = np.zeros(t.size, bool)
    for seg in segments:
        ts = t[seg]
        if ts.size == 0:
            continue
        m[seg] = (ts < ts[0] + guard_s) | (ts > ts[-1] - guard_s)
    return m


def filter_config(cfg: dict) -> dict:
    """The ``filters`` section (paper section 2.1), the schema's defaults for the keys it does not set.

    The defaults live in the config schema only (:func:`cmoffset.config.with_defaults`).

    Parameters
    ----------
    cfg : dict
        A configuration holding (or not) a ``filters`` section.

    Returns
    -------
    dict
        A new dict: the schema's ``filters`` defaults updated with ``cfg["filters"]``.
    """
    return with_defaults(cfg, "filters")
