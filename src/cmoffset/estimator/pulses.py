"""Attitude-thruster pulses in the ACC1A data: detection, the MTQ square wave they hide in, bridging.

Split off :mod:`cmoffset.estimator.filters` (paper section 2.1): the pulses are found and
bridged before any filtering, so that they never ring through the filters into a window.

Attitude-thruster pulses are found as robust outliers of the data minus the running median
of each sample's neighbours (:func:`detect_pulses`). Inside the sub-manoeuvres the MTQ square
wave is first taken out against a model of it (:func:`mtq_square_wave_model`): its switching
instants are known from the window's edges (``windows.csv``, on the grid start + k T/2), its
amplitude follows the slowly turning field, and the shape of its edges (torquer rise time, the
instrument's response, any overshoot) is learned from the window's own ~30 edges, which all
share it. A running median alone cannot tell a sharp torquer edge from a pulse: at an edge
the median of a 2 s neighbourhood lies half a neighbourhood away on a sloping plateau, and
any overshoot of the edge is not a step at all -- at high SNR every edge then looks like a
"pulse" (:func:`detect_pulses_against_mtq`). With THR1B the activations themselves are the
flags (:func:`activation_mask`) and the detector their cross-check
(:func:`cross_check_activations`); flagged samples are bridged by interpolation
(:func:`bridge_flagged`).

Layer: after :mod:`cmoffset.estimator.filters` in the estimator's order; imports only
:mod:`cmoffset.estimator.signal_model`.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy import ndimage

from cmoffset.estimator.signal_model import square_wave_edges, square_wave_levels

log = logging.getLogger(__name__)


def detect_pulses(x, fs_hz: float = 10.0, k_mad: float = 8.0, median_s: float = 2.1,
                  margin_s: float = 0.5) -> np.ndarray:
    """Flag attitude-thruster pulses: robust outliers of ``x`` minus its running median.

    A running median over ``median_s`` (2m + 1 samples) keeps pure steps and everything slow
    but not spikes shorter than half of it; a sample is flagged when the remainder exceeds
    ``k_mad`` robust standard deviations on any column. The scale is 1.4826 MAD of the
    remainder against the median of the sample's 2m neighbours alone
    (:func:`median_remainders`), which for Gaussian noise of sd σ is Gaussian with sd
    σ (1 + π / (4 m))^½ (the median's variance π σ² / (4 m)); a sample far out in a tail is
    above (below) the 2m others, so the centred median is then their upper (lower) median
    and the tested remainder has that same distribution, up to the ~0.06 σ offset of the
    upper median, which only lowers the rate. Hence the false-alarm probability per sample
    and column under Gaussian noise is at most erfc(k / √2)
    (:func:`pulse_false_alarm_probability`). Noise-free data (MAD below 1e-6 of the 99.9 %
    level of |x - median|) are scaled by 1 % of that level instead. Square-wave edges with
    sloping plateaus or overshoot are not steps: take the MTQ square wave out first
    (:func:`detect_pulses_against_mtq`).

    Parameters
    ----------
    x : array_like, shape (time,) or (time, n)
        Data on a uniform grid (e.g. ACC1A linear accelerations, m/s²).
    fs_hz : float, optional
        Sampling rate (Hz; default 10).
    k_mad : float, optional
        Threshold in robust standard deviations (default 8).
    median_s : float, optional
        Length of the running median (s; rounded to an odd number of samples, at least 3).
    margin_s : float, optional
        The flags are widened by this much on each side (s).

    Returns
    -------
    flag : ndarray of bool, shape (time,)
        True for the samples of a pulse (all False for fewer than 5 samples).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.shape[0] < 5:
        return np.zeros(x.shape[0], bool)
    hp, hp_loo = median_remainders(x, _median_size(median_s, fs_hz))
    return _flag_outliers(hp, hp_loo, x, fs_hz, k_mad, margin_s)


def _median_size(median_s: float, fs_hz: float) -> int:
    return max(3, int(round(median_s * fs_hz)) | 1)


def median_remainders(x, size: int):
    """``x`` minus its centred running median, and ``x`` minus the median of its neighbours alone.

    The second median is over each sample's ``size - 1`` neighbours without the sample itself
    (an even count: the upper of the two middle values). Both run per column, ends padded by
    the nearest value (``scipy.ndimage.median_filter``, mode "nearest").

    Parameters
    ----------
    x : array_like, shape (time,) or (time, n)
        Data on a uniform grid.
    size : int
        Length of the running median (samples, odd).

    Returns
    -------
    centred : ndarray, same shape as ``x``
        ``x`` minus the centred running median over ``size`` samples (the tested remainder).
    leave_one_out : ndarray, same shape as ``x``
        ``x`` minus the median of the ``size - 1`` neighbours (the remainder for the scale).
    """
    x = np.asarray(x, dtype=float)
    x2 = x[:, None] if x.ndim == 1 else x
    k = int(size) // 2
    # Both medians from the window's ranks k (the median) and k + 1, per column (SciPy's 1-D
    # rank filter is several times faster than the 2-D one with a footprint). Without the
    # sample itself the 2k neighbours' upper middle value is rank k + 1 of the full window
    # when the sample lies at or below the median, and the median itself when it lies above.
    centred = np.empty_like(x2)
    upper = np.empty_like(x2)
    for j in range(x2.shape[1]):
        centred[:, j] = ndimage.rank_filter(x2[:, j], k, size=int(size), mode="nearest")
        upper[:, j] = ndimage.rank_filter(x2[:, j], k + 1, size=int(size), mode="nearest")
    neighbours = np.where(x2 > centred, centred, upper)
    if x.ndim == 1:
        centred, neighbours = centred[:, 0], neighbours[:, 0]
    return x - centred, x - neighbours


def _flag_outliers(hp, hp_loo, x, fs_hz: float, k_mad: float, margin_s: float, tested=None) -> np.ndarray:
    """Flags of :func:`detect_pulses` from the remainders ``hp`` (tested) and ``hp_loo``
    (scale) of the data ``x``; ``tested`` (time, n) limits the tests (default: all)."""
    med = np.median(hp_loo, axis=0)
    mad = 1.4826 * np.median(np.abs(hp_loo - med), axis=0)
    # noise-free data (simulations): MAD ~ 0 -- then the scale is 1 % of the signal's own
    # 99.9 % level (a pulse stands far above it, rounding-level steps of the model do not)
    level = np.quantile(np.abs(x - np.median(x, axis=0)), 0.999, axis=0)
    mad = np.where(mad < 1e-6 * level, 1e-2 * level, mad)
    mad[mad <= 0] = np.inf
    out = np.abs(hp - med) > k_mad * mad
    flag = np.any(out if tested is None else out & tested, axis=1)
    m = int(round(margin_s * fs_hz))
    if m > 0 and flag.any():
        flag = ndimage.binary_dilation(flag, structure=np.ones(2 * m + 1, bool))
    return flag


def pulse_false_alarm_probability(k_mad: float) -> float:
    """False-alarm probability of :func:`detect_pulses` per sample and column.

    The probability that one sample of one column exceeds ``k_mad`` robust sd under Gaussian
    noise: P(|z| > k) = erfc(k / √2).

    Parameters
    ----------
    k_mad : float
        Threshold in robust standard deviations.

    Returns
    -------
    float
        erfc(k_mad / √2).
    """
    from scipy.special import erfc

    return float(erfc(float(k_mad) / np.sqrt(2.0)))


def _shaped_step(tau, grid, g, pre_s: float, post_s: float) -> np.ndarray:
    """The edge template as a function of the time from the edge: 0 before ``-pre_s``, the
    learned g (linear interpolation on its sample grid) in between, 1 from ``post_s`` on;
    g None = the ideal step."""
    tau = np.asarray(tau, float)
    out = np.where(tau >= 0.0, 1.0, 0.0)
    inside = (tau >= -pre_s) & (tau < post_s)
    if g is not None and inside.any():
        out[inside] = np.interp(tau[inside], grid, g)
    return out


def _least_squares(D, y) -> np.ndarray:
    """Least-squares coefficients of y ~ D c through the normal equations, columns scaled to
    unit norm (a few columns: low powers, a slope change, two steps)."""
    s = np.linalg.norm(D, axis=0)
    s[s == 0] = 1.0
    Ds = D / s
    # pseudo-inverse: columns that coincide (an ideal and a shaped step when the edges are
    # ideal) share their weight instead of growing without bound
    return np.linalg.pinv(Ds.T @ Ds, rcond=1e-10, hermitian=True) @ (Ds.T @ y) / s


def edge_template(Y, C, sigma: float, outlier_k: float = 8.0):
    """Common shape g of the square wave's edges: y_k = c_k g + noise of sd ``sigma``.

    A first, robust stack is the weighted median of y_k / c_k with weights |c_k| (the L1
    fit of y_k = c_k g, indifferent to one edge spoiled by a pulse); edges whose profile
    departs from it by more than ``outlier_k`` sigma anywhere are left out (all are kept if
    none is left), and g is the least-squares stack Σ c_k y_k / Σ c_k² of the others
    (efficient under Gaussian noise).

    Parameters
    ----------
    Y : array_like, shape (edges, grid)
        The edges' profiles y_k on the template grid (one data column).
    C : array_like, shape (edges, grid)
        The edges' steps c_k at the same samples (the square wave's local amplitude times the
        level change).
    sigma : float
        Noise standard deviation (same unit as ``Y``).
    outlier_k : float, optional
        Outlier threshold in ``sigma`` (default 8).

    Returns
    -------
    g : ndarray, shape (grid,)
        The edge template (0 long before the edge, 1 long after).
    n_used : int
        Number of edges in the least-squares stack.
    """
    Y = np.atleast_2d(np.asarray(Y, float))
    C = np.atleast_2d(np.asarray(C, float))
    w = np.abs(C)
    ratio = np.divide(Y, C, out=np.zeros_like(Y), where=C != 0)
    order = np.argsort(ratio, axis=0)
    rs = np.take_along_axis(ratio, order, axis=0)
    ws = np.take_along_axis(w, order, axis=0)
    cw = np.cumsum(ws, axis=0)
    half = 0.5 * cw[-1]
    pick = np.argmax(cw >= half[None, :], axis=0)
    g1 = rs[pick, np.arange(Y.shape[1])]
    keep = np.max(np.abs(Y - C * g1[None, :]), axis=1) <= float(outlier_k) * sigma
    if not keep.any():
        keep[:] = True
    den = np.sum(C[keep] ** 2, axis=0)
    g = np.where(den > 0, np.sum(C[keep] * Y[keep], axis=0) / np.where(den > 0, den, 1.0), g1)
    return g, int(keep.sum())


def mtq_square_wave_model(t, x, start: float, stop: float, period_s: float, fs_hz: float = 10.0,
                          edge_span_s=(1.0, 3.0), trend_degree: int = 5, exclude=None, n_rounds: int = 2,
                          outlier_k: float = 8.0):
    """The MTQ square wave of one sub-manoeuvre in ``x``, with edges of any shape.

    Model per column over [start - T/2, stop + T/2) (T = ``period_s``), u the scaled time:

        x(t) = b(u) + A(u) w(t) + E_0 G(t - e_0) + E_K G(t - e_K) + noise

    with the switching instants e_k = start + k T/2
    (:func:`cmoffset.estimator.signal_model.square_wave_edges`), b and A polynomials of degree
    ``trend_degree`` (slow accelerations and the amplitude that follows the turning field; A
    may change sign), w the unit square wave whose k-th edge has the shape
    G(τ) = template g on [-pre, post) (``edge_span_s``), 0 before, 1 after, and E_0, E_K
    the extra steps at the burst's start and stop (e.g. pointing control switched off/on).
    Every edge of a sub-manoeuvre has the same shape (same torquers, same instrument
    response; with T/2 a whole number of samples also the same sampling phase), so g is the
    stack of the ~2 duration/T edges, each weighted by its step c_k (:func:`edge_template`).
    b, A, E and g are found by alternating least squares (the first round fits b, A, E with
    ideal edges on the samples outside the edge spans). An edge with a gap or an excluded
    sample in its span is left out of the template.

    Parameters
    ----------
    t : array_like, shape (time,)
        Sample times (GPS s).
    x : array_like, shape (time,) or (time, n)
        Data (e.g. ACC1A accelerations, m/s², or angular accelerations, rad/s²).
    start, stop : float
        The sub-manoeuvre's first and last switch (GPS s; ``windows.csv``).
    period_s : float
        Period T of the square wave (s).
    fs_hz : float, optional
        Sampling rate (Hz; default 10).
    edge_span_s : tuple of float, optional
        (pre, post): the template spans [-pre, post) s around each edge (default (1, 3)).
    trend_degree : int, optional
        Degree of the Legendre polynomials b and A (default 5).
    exclude : array_like of bool, shape (time,), optional
        Samples left out of the fit (pulses).
    n_rounds : int, optional
        Rounds of template learning (at least 1; default 2).
    outlier_k : float, optional
        Outlier threshold of :func:`edge_template`, in noise sd (default 8).

    Returns
    -------
    model : ndarray, same shape as ``x``
        A w + E_0 (G - U)(t - e_0) + E_K (G - U)(t - e_K) (U the ideal step) inside the region
        and 0 outside -- the square wave and the shape of the end steps; b and the ideal end
        steps stay in the data (a running median follows them). All 0 when the region holds
        too few samples for the fit.
    info : dict
        ``edges`` (the switching instants, GPS s), ``grid`` (the template's times from the
        edge, s, or None), ``g`` (the template, (grid, n), or None) and ``edges_used`` (the
        largest number of edges stacked in a column).
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    squeeze = x.ndim == 1
    if squeeze:
        x = x[:, None]
    n, nc = x.shape
    model = np.zeros_like(x)
    half = 0.5 * float(period_s)
    edges = square_wave_edges(start, stop, period_s)
    K = edges.size - 1
    pre, post = (float(v) for v in edge_span_s)
    reg = np.flatnonzero((t >= edges[0] - half) & (t < edges[-1] + half))
    info = {"edges": edges, "grid": None, "g": None, "edges_used": 0}
    if reg.size < 4 * (trend_degree + 1) + 4:
        return (model[:, 0] if squeeze else model), info
    tr, xr = t[reg], x[reg]
    ex = np.zeros(reg.size, bool) if exclude is None else np.asarray(exclude, bool)[reg]
    # nearest edge of every sample and the time from it
    k_near = np.clip(np.rint((tr - edges[0]) / half).astype(int), 0, K)
    tau = tr - edges[k_near]
    levels = square_wave_levels(K + 1)
    lv_before, d_lv = levels[k_near], np.diff(levels)[k_near]
    in_span = (tau >= -pre) & (tau < post)
    # template grid: the sampling phase after the edges (common to all, see above)
    i_first = np.searchsorted(tr, edges)
    ok_first = i_first < tr.size
    phase = float(np.median(np.mod(tr[i_first[ok_first]] - edges[ok_first], 1.0 / fs_hz))) if ok_first.any() else 0.0
    n_pre, n_post = int(np.ceil(pre * fs_hz)), int(np.ceil(post * fs_hz))
    offs = np.arange(-n_pre, n_post)
    grid = phase + offs / fs_hz
    keep = (grid >= -pre) & (grid < post)
    offs, grid = offs[keep], grid[keep]
    if offs.size == 0:
        return (model[:, 0] if squeeze else model), info
    u = 2.0 * (tr - tr[0]) / max(tr[-1] - tr[0], 1e-9) - 1.0
    P = np.polynomial.legendre.legvander(u, int(trend_degree))
    U0, UK = (tr >= edges[0]).astype(float), (tr >= edges[-1]).astype(float)
    g_all = np.full((grid.size, nc), np.nan)
    used_edges = 0
    p1 = P.shape[1]
    n_rounds = max(1, int(n_rounds))
    for c in range(nc):
        g = None
        for rnd in range(n_rounds + 1):
            w = lv_before + d_lv * _shaped_step(tau, grid, g, pre, post)
            G0 = _shaped_step(tr - edges[0], grid, g, pre, post)
            GK = _shaped_step(tr - edges[-1], grid, g, pre, post)
            D = np.column_stack([P, P * w[:, None], G0, GK])
            # ideal edges (first round): only the samples outside the edge spans
            fit = ~ex & ~in_span if g is None else ~ex
            if fit.sum() <= 2 * D.shape[1]:
                break
            coef = _least_squares(D[fit], xr[fit, c])
            b, amp = P @ coef[:p1], P @ coef[p1:2 * p1]
            e0, eK = coef[2 * p1], coef[2 * p1 + 1]
            model[reg, c] = amp * w + e0 * (G0 - U0) + eK * (GK - UK)
            if rnd == n_rounds:
                break
            # the edges' profiles y_k and steps c_k (an edge with a gap or an excluded sample
            # in its span is left out)
            Y, C = [], []
            for k in range(K + 1):
                idx = i_first[k] + offs
                if idx.min() < 0 or idx.max() >= tr.size:
                    continue
                if np.any(np.abs(tr[idx] - edges[k] - grid) > 0.25 / fs_hz) or ex[idx].any():
                    continue
                C.append(amp[idx] * (levels[k + 1] - levels[k]) + (e0 if k == 0 else 0.0) + (eK if k == K else 0.0))
                Y.append(xr[idx, c] - b[idx] - amp[idx] * levels[k] - (e0 if k > 0 else 0.0))
            if not Y:
                break
            res = (xr[:, c] - b - model[reg, c] - e0 * U0 - eK * UK)[fit & ~in_span]
            sigma = 1.4826 * float(np.median(np.abs(res - np.median(res)))) if res.size else np.inf
            g, n_used = edge_template(np.array(Y), np.array(C), sigma, outlier_k)
            g_all[:, c] = g
            used_edges = max(used_edges, n_used)
    info.update(grid=grid, g=g_all, edges_used=used_edges)
    return (model[:, 0] if squeeze else model), info


def detect_pulses_against_mtq(time, x, windows, fs_hz: float = 10.0, period_s: float = 12.0,
                              k_mad: float = 8.0, median_s: float = 2.1, margin_s: float = 0.5,
                              edge_span_s=(1.0, 3.0), trend_degree: int = 5, max_iter: int = 4,
                              linear_columns=None, max_per_window: int = -1, rescaled: list | None = None):
    """Thruster pulses in data holding MTQ sub-manoeuvres.

    The square wave of every window is modelled (:func:`mtq_square_wave_model`) and taken
    out; pulses are the outliers of the remainder (:func:`detect_pulses`, its false-alarm
    rate erfc(k/√2) per sample and column under Gaussian noise). A pulse would bias the
    model, so the two are iterated: the pulses found are left out of the next fit (first
    guess: :func:`detect_pulses` on the data, its flags at the edges ignored) until the flags
    no longer change (at most ``max_iter`` rounds).

    Parameters
    ----------
    time : array_like, shape (time,)
        Sample times (GPS s).
    x : array_like, shape (time,) or (time, n)
        Data on a uniform grid (e.g. linear accelerations, m/s², and angular accelerations,
        rad/s², side by side).
    windows : pandas.DataFrame or list of dict or None
        The sub-manoeuvres: records with ``start``, ``stop`` (GPS s), edges on the
        square-wave grid (``windows.csv``). None or empty: plain :func:`detect_pulses`.
    fs_hz : float, optional
        Sampling rate (Hz; default 10).
    period_s : float, optional
        Period of the square wave (s; default 12).
    k_mad : float, optional
        Threshold in robust standard deviations (default 8).
    median_s : float, optional
        Length of the running median (s).
    margin_s : float, optional
        The flags are widened by this much on each side (s).
    edge_span_s : tuple of float, optional
        (pre, post) of the edge template (s; :func:`mtq_square_wave_model`).
    trend_degree : int, optional
        Degree of the model's polynomials.
    max_iter : int, optional
        Most rounds of model and detection (at least 1; default 4).
    linear_columns : sequence of int, optional
        Columns of ``x`` holding linear accelerations: around each burst's first and last
        switch (where the pointing control switches too) only these are tested. None: all
        columns everywhere.
    max_per_window : int, optional
        A window whose remainder holds more flagged stretches than this is a misfit of the
        square-wave model at that SNR (a signal-proportional error: scale factors, an edge
        shape it does not follow), not that many thrusters: there the test is redone against
        the robust spread of the window's own remainder (a thruster pulse stands above the
        misfit as above the noise); if still more than this are flagged, the window's flags
        are cleared. Negative (default): no limit.
    rescaled : list, optional
        Appended to, per window retested so: ``start``, ``stop`` (GPS s), ``n_flagged``
        (stretches before), ``n_kept`` (after), ``scale_ratio`` (the window's spread over the
        series', per column).

    Returns
    -------
    flag : ndarray of bool, shape (time,)
        True for the samples of a pulse.
    model : ndarray, same shape as ``x``
        The square-wave model, zero outside the windows, so that flagged samples can be
        bridged on the remainder (:func:`bridge_flagged`) and the model added back.
    """
    t = np.asarray(time, float)
    x = np.asarray(x, float)
    x2 = x[:, None] if x.ndim == 1 else x
    recs = [(float(r["start"]), float(r["stop"])) for r in
            (windows.to_dict("records") if hasattr(windows, "to_dict") else (windows or []))]
    model = np.zeros_like(x2)
    if x2.shape[0] < 5:
        return np.zeros(x2.shape[0], bool), (model[:, 0] if x.ndim == 1 else model)
    size = _median_size(median_s, fs_hz)
    hp, hp_loo = median_remainders(x2, size)
    flag = _flag_outliers(hp, hp_loo, x2, fs_hz, k_mad, margin_s)
    if not recs:
        return flag, (model[:, 0] if x.ndim == 1 else model)
    pre, post = (float(v) for v in edge_span_s)
    near_edge = np.zeros(t.size, bool)
    for a, b in recs:
        for e in square_wave_edges(a, b, period_s):
            near_edge |= (t >= e - pre) & (t < e + post)
    exclude = flag & ~near_edge
    # the burst's first and last switch: other torques switch with it (the pointing control
    # off and on, as an ideal step while the torquer current ramps), which the square-wave
    # model does not hold; there only the linear channels are tested (``linear_columns``): a
    # thruster pulse is 1e-7..1e-6 m/s² in them, the torquer edge only its -ω̇ × d image
    tested = None
    if linear_columns is not None:
        tested = np.ones(x2.shape, bool)
        ang_cols = np.setdiff1d(np.arange(x2.shape[1]), np.asarray(linear_columns, int))
        for a, b in recs:
            for e in (a, square_wave_edges(a, b, period_s)[-1]):
                tested[np.ix_((t >= e - pre) & (t < e + post), ang_cols)] = False
    # the remainder changes only around the windows: its running median is recomputed there
    half = 0.5 * float(period_s)
    # (computed with a full neighbourhood of real samples on each side, written back where
    # the model can reach: the region ± half a median length)
    near = [(np.flatnonzero((t >= a - half - size / fs_hz) & (t < b + half + size / fs_hz)),
             (t >= a - half - 0.5 * size / fs_hz) & (t < b + half + 0.5 * size / fs_hz)) for a, b in recs]
    models = [None] * len(recs)
    last = [None] * len(recs)
    new = flag
    for _ in range(max(1, int(max_iter))):
        for j, ((a, b), (idx, inner)) in enumerate(zip(recs, near)):
            if idx.size == 0 or (last[j] is not None and np.array_equal(last[j], exclude[idx])):
                continue   # nothing changed around this window: its model and remainder stand
            last[j] = exclude[idx].copy()
            m, _info = mtq_square_wave_model(t[idx], x2[idx], a, b, period_s, fs_hz, edge_span_s, trend_degree,
                                             exclude[idx], outlier_k=k_mad)
            models[j] = m
            put = inner[idx]
            a_, b_ = median_remainders(x2[idx] - m, size)
            hp[idx[put]], hp_loo[idx[put]] = a_[put], b_[put]
        new = _flag_outliers(hp, hp_loo, x2, fs_hz, k_mad, margin_s, tested)
        if np.array_equal(new, exclude):
            break
        exclude = new
    model = np.zeros_like(x2)
    for (idx, _inner), m in zip(near, models):
        if m is not None:
            model[idx] += m
    flag = new
    if int(max_per_window) >= 0:
        flag = _retest_misfit_windows(t, flag, hp, hp_loo, x2, recs, near, fs_hz, k_mad, margin_s, tested,
                                      int(max_per_window), rescaled, linear_columns)
    return flag, (model[:, 0] if x.ndim == 1 else model)


def _retest_misfit_windows(t, flag, hp, hp_loo, x2, recs, near, fs_hz, k_mad, margin_s, tested, max_n, rescaled,
                           linear_columns=None):
    """The flags of :func:`detect_pulses_against_mtq` with every window holding more than
    ``max_n`` flagged stretches retested against its own remainder's robust spread; if still
    more than ``max_n``, on the linear columns alone (a thruster pulse is 1e-7..1e-6 m/s² in
    them, the torquer's misfit only its -ω̇ × d image); cleared if still more."""
    out = flag.copy()
    med_all = np.median(hp_loo, axis=0)
    mad_all = 1.4826 * np.median(np.abs(hp_loo - med_all), axis=0)
    for (a, b), (idx, inner) in zip(recs, near):
        sel = (t >= a) & (t < b)
        n_before = len(pulse_intervals(t[sel], out[sel]))
        if n_before <= max_n:
            continue
        reg = np.flatnonzero(inner)
        loc = _flag_outliers(hp[reg], hp_loo[reg], x2[reg], fs_hz, k_mad, margin_s,
                             None if tested is None else tested[reg])
        n_after = len(pulse_intervals(t[reg][sel[reg]], loc[sel[reg]]))
        if n_after > max_n and linear_columns is not None:
            lin_only = np.zeros((reg.size, x2.shape[1]), bool)
            lin_only[:, np.asarray(linear_columns, int)] = True
            loc = _flag_outliers(hp[reg], hp_loo[reg], x2[reg], fs_hz, k_mad, margin_s,
                                 lin_only if tested is None else lin_only & tested[reg])
            n_after = len(pulse_intervals(t[reg][sel[reg]], loc[sel[reg]]))
        if n_after > max_n:
            loc[:] = False
        out[reg] = loc
        mad_loc = 1.4826 * np.median(np.abs(hp_loo[reg] - np.median(hp_loo[reg], axis=0)), axis=0)
        ratio = np.divide(mad_loc, mad_all, out=np.full(mad_loc.shape, np.nan), where=mad_all > 0)
        if rescaled is not None:
            rescaled.append({"start": float(a), "stop": float(b), "n_flagged": int(n_before),
                             "n_kept": int(n_after if n_after <= max_n else 0), "scale_ratio": [float(v) for v in ratio]})
        log.warning("window %.1f-%.1f: %d pulse flags against the series' noise, %d against the window's own "
                    "remainder (spread %s x the series'): a misfit of the square-wave model, not thrusters",
                    a, b, n_before, n_after if n_after <= max_n else 0, np.round(ratio, 1).tolist())
    return out


def activation_mask(time, activations, margin_s: float) -> np.ndarray:
    """Samples within ``margin_s`` of a thruster activation (THR1B on-times).

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times (GPS s).
    activations : iterable of (float, float)
        (start, stop) of each activation (GPS s).
    margin_s : float
        Margin on each side (s).

    Returns
    -------
    ndarray of bool, shape (n,)
        True within [start - margin, stop + margin] of any activation.
    """
    t = np.asarray(time, float)
    out = np.zeros(t.size, bool)
    for a, b in activations or []:
        i0 = np.searchsorted(t, float(a) - margin_s, "left")
        i1 = np.searchsorted(t, float(b) + margin_s, "right")
        out[i0:i1] = True
    return out


def cross_check_activations(detected, activations, tol_s: float = 1.0):
    """The ACC detector against the thruster activations: what each saw that the other did not.

    A detected stretch is matched when an activation lies within ``tol_s`` of it (the
    intervals, each widened by ``tol_s``, overlap), and an activation when a detected stretch does.

    Parameters
    ----------
    detected : iterable of (float, float)
        The detector's flagged stretches (GPS s; :func:`pulse_intervals`).
    activations : iterable of (float, float)
        The activations (GPS s; THR1B on-times).
    tol_s : float, optional
        Matching tolerance (s; default 1).

    Returns
    -------
    unmatched : list of tuple
        Detected stretches with no activation within ``tol_s``.
    missed : list of tuple
        Activations with no detected stretch within ``tol_s``.
    """
    det = [(float(a), float(b)) for a, b in detected or []]
    act = [(float(a), float(b)) for a, b in activations or []]

    def near(p, q):
        return p[0] - tol_s <= q[1] and q[0] - tol_s <= p[1]

    unmatched = [p for p in det if not any(near(p, q) for q in act)]
    missed = [q for q in act if not any(near(p, q) for p in det)]
    return unmatched, missed


def pulse_intervals(time, flag) -> list[tuple[float, float]]:
    """Contiguous flagged stretches as (start, stop) times.

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times (GPS s).
    flag : array_like of bool, shape (n,)
        The flags (e.g. of :func:`detect_pulses`).

    Returns
    -------
    list of tuple of float
        (time of the first, time of the last flagged sample) of each stretch (GPS s).
    """
    t = np.asarray(time, dtype=float)
    f = np.asarray(flag, bool)
    if not f.any():
        return []
    d = np.diff(np.concatenate([[0], f.astype(int), [0]]))
    i0 = np.nonzero(d == 1)[0]
    i1 = np.nonzero(d == -1)[0] - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(i0, i1)]


def bridge_flagged(values, flag, segments=None) -> np.ndarray:
    """Replace flagged samples by linear interpolation between their unflagged neighbours.

    Per segment and column; used to remove thruster pulses before filtering. A segment with
    no unflagged sample is left as it is; flagged samples at a segment's ends take the nearest
    unflagged value.

    Parameters
    ----------
    values : array_like, shape (n, ...)
        Data on the sample grid.
    flag : array_like of bool, shape (n,)
        Samples to replace.
    segments : list of slice, optional
        Contiguous segments (:func:`cmoffset.estimator.filters.contiguous_segments`) interpolated separately; default the
        whole series.

    Returns
    -------
    ndarray, shape (n, ...)
        A copy of ``values`` with the flagged samples replaced.
    """
    v = np.array(values, dtype=float, copy=True)
    f = np.asarray(flag, bool)
    v2 = v.reshape(v.shape[0], -1)
    idx = np.arange(v.shape[0])
    for seg in segments or [slice(0, v.shape[0])]:
        ff = f[seg]
        if not ff.any() or ff.all():
            continue
        ii = idx[seg]
        for j in range(v2.shape[1]):
            col = v2[seg, j]
            col[ff] = np.interp(ii[ff], ii[~ff], col[~ff])
            v2[seg, j] = col
    return v2.reshape(v.shape)
