"""The CoM offset as a function of time: a state-space model of d(t) per satellite.

Per SRF axis (the events' cross-axis covariances are a few per cent of their variances and
are left out), the offset is a Gauss-Markov process sampled by the calibration events:

- ``random_walk``:            d_{k+1} = d_k + u_k + w_k,  Var w_k = q Δt_k                 (ts-1)
- ``integrated_random_walk``: [d, ḋ]_{k+1} = [[1, Δt], [0, 1]] [d, ḋ]_k + [u_k, 0] + w_k,
                              Var w_k = q [[Δt³/3, Δt²/2], [Δt²/2, Δt]]                    (ts-2)

u_k: the CoM trims of paper Table 2 between t_k and t_(k+1) (the commanded amount, with
variance ``mission.trim_sigma_um``² added to the step: the realised jump is estimated by the
events on both sides). Measurements z_k = d(t_k) + v_k, Var v_k = σ_k² (the event's 1σ).
q (µm² per day, or per day³ for ts-2) is estimated from the events themselves by maximising
the innovations likelihood (prediction-error decomposition) unless ``mission.
process_noise_um2_per_day`` fixes it. A Kalman filter runs forward over the event epochs and
the output epochs (one per day from the first to the last event, plus each event), a
Rauch-Tung-Striebel smoother backward; between events σ grows as √(q Δt) away from them.

:func:`cm_offset_at` reads ``cm_timeseries.csv`` and gives d at any epoch of a user's data.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.optimize import minimize_scalar

from cmoffset.timeutil import gps_to_iso, iso_to_gps

DAY_S = 86400.0
AXES = ("x", "y", "z")
TS_COLUMNS = ["satellite", "epoch", "x_um", "y_um", "z_um", "sigma_x_um", "sigma_y_um", "sigma_z_um"]
DIFFUSE_UM = 1e4     # prior sd of the initial state: two orders above any CoM offset (~100 µm)


def transition(dt_days: float, model: str) -> np.ndarray:
    """State transition F over one step (eq. ts-1, ts-2).

    Parameters
    ----------
    dt_days : float
        The step Δt (days).
    model : {"random_walk", "integrated_random_walk"}
        The drift model (``mission.drift``); any other value is taken as the integrated random
        walk (the callers check it first).

    Returns
    -------
    ndarray, shape (1, 1) or (2, 2)
        [[1]] for the random walk, [[1, Δt], [0, 1]] for the integrated random walk (state
        [d, ḋ], µm and µm/day).
    """
    if model == "random_walk":
        return np.eye(1)
    return np.array([[1.0, dt_days], [0.0, 1.0]])


def process_noise(dt_days: float, q: float, model: str) -> np.ndarray:
    """Process-noise covariance of one step (eq. ts-1, ts-2).

    Parameters
    ----------
    dt_days : float
        The step Δt (days).
    q : float
        Process-noise density: µm² per day (random walk) or µm² per day³ (integrated random walk).
    model : {"random_walk", "integrated_random_walk"}
        The drift model; any other value is taken as the integrated random walk.

    Returns
    -------
    ndarray, shape (1, 1) or (2, 2)
        [[q Δt]] (µm²), or q [[Δt³/3, Δt²/2], [Δt²/2, Δt]] for the state [d, ḋ].
    """
    if model == "random_walk":
        return np.array([[q * dt_days]])
    return q * np.array([[dt_days**3 / 3.0, dt_days**2 / 2.0], [dt_days**2 / 2.0, dt_days]])


def _check_model(model: str) -> str:
    model = str(model).lower()
    if model not in ("random_walk", "integrated_random_walk"):
        raise ValueError(f"mission.drift: {model!r} (expected random_walk | integrated_random_walk)")
    return model


def kalman_rts(t_days, z, r, q: float, model: str = "random_walk", jumps=None, jump_var=None):
    """Kalman filter and RTS smoother of one axis on the node epochs ``t_days`` (sorted).

    The initial state is diffuse (sd :data:`DIFFUSE_UM`, and DIFFUSE_UM / 365.25 per day for
    the drift rate of ts-2). The known input u_k and its variance are added to d on the step
    into node k.

    Parameters
    ----------
    t_days : array_like, shape (n,)
        Node epochs (days), sorted.
    z : array_like, shape (n,)
        Measurements of d (µm); NaN where a node is an output epoch only.
    r : array_like, shape (n,)
        Their variances (µm²).
    q : float
        Process-noise density (µm²/day for ts-1, µm²/day³ for ts-2; :func:`process_noise`).
    model : {"random_walk", "integrated_random_walk"}, optional
        The drift model (eq. ts-1 or ts-2).
    jumps : array_like, shape (n,), optional
        The known input u added on the step into node k (trims in [t_(k-1), t_k)), µm.
    jump_var : array_like, shape (n,), optional
        Its variance (µm²).

    Returns
    -------
    x_smoothed : ndarray, shape (n,)
        The smoothed d at each node (µm).
    var : ndarray, shape (n,)
        Its variance (µm²).
    log_likelihood : float
        The Gaussian log-likelihood of the innovations after the state is determined (all but
        the first measurement for ts-1, the first two for ts-2).

    Raises
    ------
    ValueError
        When ``model`` is neither random_walk nor integrated_random_walk.
    """
    model = _check_model(model)
    t = np.asarray(t_days, float)
    z = np.asarray(z, float)
    r = np.asarray(r, float)
    n = t.size
    m = 1 if model == "random_walk" else 2
    u = np.zeros(n) if jumps is None else np.asarray(jumps, float)
    uv = np.zeros(n) if jump_var is None else np.asarray(jump_var, float)
    xf, Pf, xp, Pp, Fs = (np.zeros((n, m)), np.zeros((n, m, m)), np.zeros((n, m)), np.zeros((n, m, m)),
                          np.zeros((n, m, m)))
    x = np.zeros(m)
    P = np.eye(m) * DIFFUSE_UM**2
    if m == 2:
        P[1, 1] = (DIFFUSE_UM / 365.25) ** 2   # drift rate: diffuse on the scale of µm per day
    loglik, n_meas = 0.0, 0
    for k in range(n):
        if k > 0:
            dt = t[k] - t[k - 1]
            F = transition(dt, model)
            x = F @ x
            P = F @ P @ F.T + process_noise(dt, q, model)
            x[0] += u[k]
            P[0, 0] += uv[k]
            Fs[k] = F
        xp[k], Pp[k] = x, P
        if np.isfinite(z[k]):
            S = float(P[0, 0]) + r[k]
            nu = z[k] - x[0]
            G = P[:, 0] / S
            if n_meas >= m:
                loglik += -0.5 * (math.log(2 * math.pi * S) + nu**2 / S)
            x = x + G * nu
            P = P - np.outer(G, P[0, :])
            n_meas += 1
        xf[k], Pf[k] = x, P
    xs, Ps = xf.copy(), Pf.copy()
    for k in range(n - 2, -1, -1):
        F = Fs[k + 1]
        C = Pf[k] @ F.T @ np.linalg.inv(Pp[k + 1])
        xs[k] = xf[k] + C @ (xs[k + 1] - xp[k + 1])
        Ps[k] = Pf[k] + C @ (Ps[k + 1] - Pp[k + 1]) @ C.T
    return xs[:, 0], Ps[:, 0, 0], loglik


def estimate_process_noise(t_days, z, r, model: str = "random_walk", jumps=None, jump_var=None,
                           bounds_log10=(-8.0, 4.0)) -> float:
    """Process-noise density q maximising the innovations likelihood of the events.

    The likelihood is that of :func:`kalman_rts` on the measured nodes only (each gets the inputs
    since the previous measured node), maximised by a bounded search in log10 q (tolerance 1e-3
    in log10 q).

    Parameters
    ----------
    t_days : array_like, shape (n,)
        Node epochs (days), sorted.
    z : array_like, shape (n,)
        Measurements of d (µm); NaN nodes are left out.
    r : array_like, shape (n,)
        Their variances (µm²).
    model : {"random_walk", "integrated_random_walk"}, optional
        The drift model (eq. ts-1 or ts-2).
    jumps : array_like, shape (n,), optional
        Known inputs (trims) on the step into each node (µm).
    jump_var : array_like, shape (n,), optional
        Their variances (µm²).
    bounds_log10 : tuple of float, optional
        Search interval of log10 q (default (-8, 4)).

    Returns
    -------
    float
        q (µm²/day for ts-1, µm²/day³ for ts-2).

    Raises
    ------
    ValueError
        From :func:`kalman_rts`, for an unknown ``model``.
    """
    sel = np.isfinite(np.asarray(z, float))
    t, zz, rr = np.asarray(t_days, float)[sel], np.asarray(z, float)[sel], np.asarray(r, float)[sel]
    uu = None if jumps is None else _collapse(np.asarray(jumps, float), sel)
    vv = None if jump_var is None else _collapse(np.asarray(jump_var, float), sel)

    def nll(lq):
        return -kalman_rts(t, zz, rr, 10.0**lq, model, uu, vv)[2]

    res = minimize_scalar(nll, bounds=bounds_log10, method="bounded", options={"xatol": 1e-3})
    return float(10.0 ** res.x)


def _collapse(v, sel):
    """Per-node inputs onto the measured nodes only: each measured node gets the sum of the
    inputs since the previous measured node (inputs before the first measurement: none, the
    initial state being diffuse)."""
    c = np.cumsum(np.asarray(v, float))[np.asarray(sel, bool)]
    return np.diff(np.concatenate([[c[0]], c])) if c.size else c


def trims_on_nodes(t_nodes_gps, trims: pd.DataFrame | None, sigma_um: float):
    """The trims as inputs on the nodes of the state-space model.

    Every trim at t_trim lands on the first node with t > t_trim (the CoM moves at the trim; the
    trims table gives its day); trims before the first node or after the last are left out.

    Parameters
    ----------
    t_nodes_gps : array_like, shape (n,)
        Node epochs (GPS s), sorted.
    trims : pandas.DataFrame or None
        Trims table with ``gps``, ``axis`` (x, y, z) and ``amount_um``
        (:func:`cmoffset.mission.aggregate.read_trims`).
    sigma_um : float
        1σ of a realised trim about its commanded amount (µm; ``mission.trim_sigma_um``).

    Returns
    -------
    u : ndarray, shape (n, 3)
        The commanded jumps per node and SRF axis (µm).
    var : ndarray, shape (n, 3)
        Their variances (µm²).
    """
    t = np.asarray(t_nodes_gps, float)
    u = np.zeros((t.size, 3))
    v = np.zeros((t.size, 3))
    if trims is None or not len(trims):
        return u, v
    for _, tr in trims.iterrows():
        k = int(np.searchsorted(t, float(tr["gps"]), side="right"))
        if k == 0 or k >= t.size:
            continue
        a = AXES.index(str(tr["axis"]).strip().lower())
        u[k, a] += float(tr["amount_um"])
        v[k, a] += float(sigma_um) ** 2
    return u, v


def daily_epochs(t_first_gps: float, t_last_gps: float) -> np.ndarray:
    """00:00 (GPS time scale) of every day from the first event's day to the last event's.

    Parameters
    ----------
    t_first_gps, t_last_gps : float
        The first and last event epochs (GPS s past J2000).

    Returns
    -------
    ndarray
        The daily epochs (GPS s), in order, both days included.
    """
    d0 = pd.Timestamp(gps_to_iso(t_first_gps)).normalize()
    d1 = pd.Timestamp(gps_to_iso(t_last_gps)).normalize()
    return np.array([iso_to_gps(d.strftime("%Y-%m-%dT%H:%M:%S")) for d in pd.date_range(d0, d1, freq="D")])


def com_time_series(event_t_gps, d_um, sigma_um, trims=None, model: str = "random_walk",
                    q_um2_per_day=None, trim_sigma_um: float = 100.0, output_t_gps=None):
    """Smoothed d(t) per SRF axis on the event epochs and the output epochs.

    Per axis, q is estimated (:func:`estimate_process_noise`) unless given; it is set to 0
    when the axis has at most 2 (ts-1) or 3 (ts-2) usable events, and an axis with fewer than
    1 (ts-1) or 2 (ts-2) is left NaN.

    Parameters
    ----------
    event_t_gps : array_like, shape (n,)
        The events' epochs (GPS s).
    d_um : array_like, shape (n, 3)
        The events' offsets (µm, SRF); non-finite values are skipped per axis.
    sigma_um : array_like, shape (n, 3)
        Their 1σ (µm); rows with a non-finite or non-positive σ are skipped per axis.
    trims : pandas.DataFrame, optional
        Trims table with gps, axis, amount_um (:func:`cmoffset.mission.aggregate.read_trims`).
    model : {"random_walk", "integrated_random_walk"}, optional
        The drift model (eq. ts-1 or ts-2; ``mission.drift``).
    q_um2_per_day : float or sequence of 3 floats, optional
        The process-noise density per axis (µm²/day, or µm²/day³ for ts-2); None: estimated.
    trim_sigma_um : float, optional
        1σ of a realised trim about its commanded amount (µm).
    output_t_gps : array_like, optional
        Output epochs (GPS s); default one per day (:func:`daily_epochs`).

    Returns
    -------
    t_gps : ndarray, shape (m,)
        The sorted union of the event and output epochs (GPS s).
    x : ndarray, shape (m, 3)
        The smoothed offset (µm, SRF).
    sigma : ndarray, shape (m, 3)
        Its 1σ (µm).
    q : ndarray, shape (3,)
        The process-noise density used per axis (NaN for an axis not solved).

    Raises
    ------
    ValueError
        When ``model`` is neither random_walk nor integrated_random_walk, or there is neither an
        event nor an output epoch.
    """
    model = _check_model(model)
    te = np.asarray(event_t_gps, float)
    d = np.atleast_2d(np.asarray(d_um, float))
    s = np.atleast_2d(np.asarray(sigma_um, float))
    if output_t_gps is None:
        output_t_gps = daily_epochs(te.min(), te.max()) if te.size else np.zeros(0)
    nodes = np.unique(np.concatenate([te, np.asarray(output_t_gps, float)]))
    if nodes.size == 0:
        raise ValueError("com_time_series: no event and no output epoch (nothing to estimate or report)")
    u, uv = trims_on_nodes(nodes, trims, trim_sigma_um)
    tdays = (nodes - nodes[0]) / DAY_S
    x = np.full((nodes.size, 3), np.nan)
    sig = np.full((nodes.size, 3), np.nan)
    qs = np.full(3, np.nan)
    idx = np.searchsorted(nodes, te)
    for a in range(3):
        z = np.full(nodes.size, np.nan)
        r = np.full(nodes.size, np.nan)
        ok = np.isfinite(d[:, a]) & np.isfinite(s[:, a]) & (s[:, a] > 0)
        z[idx[ok]] = d[ok, a]
        r[idx[ok]] = s[ok, a] ** 2
        need = 1 if model == "random_walk" else 2
        if ok.sum() < need:
            continue
        if q_um2_per_day is None:
            q = estimate_process_noise(tdays, z, r, model, u[:, a], uv[:, a]) if ok.sum() > need + 1 else 0.0
        else:
            q = float(np.broadcast_to(np.asarray(q_um2_per_day, float), (3,))[a])
        xs, Ps, _ = kalman_rts(tdays, z, r, q, model, u[:, a], uv[:, a])
        x[:, a], sig[:, a], qs[a] = xs, np.sqrt(np.maximum(Ps, 0.0)), q
    return nodes, x, sig, qs


def time_series_table(satellite: str, t_gps, x_um, sigma_um) -> pd.DataFrame:
    """cm_timeseries.csv rows (docs/outputs.md).

    Parameters
    ----------
    satellite : str
        "C" or "D".
    t_gps : array_like, shape (m,)
        Epochs (GPS s), written as ISO on the GPS time scale.
    x_um : array_like, shape (m, 3)
        Offset (µm, SRF).
    sigma_um : array_like, shape (m, 3)
        Its 1σ (µm).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`TS_COLUMNS`.
    """
    x = np.asarray(x_um, float)
    s = np.asarray(sigma_um, float)
    return pd.DataFrame({"satellite": satellite, "epoch": [gps_to_iso(v) for v in t_gps],
                         "x_um": x[:, 0], "y_um": x[:, 1], "z_um": x[:, 2],
                         "sigma_x_um": s[:, 0], "sigma_y_um": s[:, 1], "sigma_z_um": s[:, 2]},
                        columns=TS_COLUMNS)


def cm_timeseries_table(cm: pd.DataFrame, trims, cfg: dict, method: str = "acc_cal"):
    """cm_timeseries.csv for every satellite of cm_offsets.csv, each from its own events and trims.

    Only rows with status ok are used, of ``method``, falling back to ``acc`` when ``method``
    has no usable row of a satellite. The model, q and the trims' σ come from the ``mission``
    section (:func:`cmoffset.mission.calibration.mission_config`).

    Parameters
    ----------
    cm : pandas.DataFrame
        cm_offsets rows (:func:`cmoffset.mission.aggregate.cm_offsets_table`).
    trims : dict of str to pandas.DataFrame, or pandas.DataFrame, or None
        {satellite: table} of :func:`cmoffset.mission.aggregate.read_trims_by_satellite`, one table for
        every satellite, or None.
    cfg : dict
        The configuration.
    method : str, optional
        The estimate the series is built from (default acc_cal).

    Returns
    -------
    table : pandas.DataFrame
        Columns :data:`TS_COLUMNS` (µm, SRF).
    info : dict
        Per satellite: ``method`` used, ``model``, ``q_per_axis`` and ``n_events``.
    """
    from cmoffset.mission.calibration import mission_config

    mc = mission_config(cfg)
    tabs, info = [], {}
    for sat in sorted(cm["satellite"].astype(str).unique()):
        sub = cm[(cm["satellite"].astype(str) == sat) & (cm["status"] == "ok")]
        use = method if (sub["method"] == method).any() else "acc"
        sub = sub[sub["method"] == use]
        if sub.empty:
            continue
        t = np.array([iso_to_gps(e) for e in sub["epoch"]])
        d = sub[[f"{a}_um" for a in AXES]].to_numpy(float)
        s = sub[[f"sigma_{a}_um" for a in AXES]].to_numpy(float)
        tr = trims.get(sat) if isinstance(trims, dict) else trims
        nodes, x, sig, q = com_time_series(t, d, s, tr, mc["drift"], mc["process_noise_um2_per_day"],
                                           float(mc["trim_sigma_um"]))
        tabs.append(time_series_table(sat, nodes, x, sig))
        info[sat] = {"method": use, "model": mc["drift"], "q_per_axis": q.tolist(), "n_events": int(len(sub))}
    tab = pd.concat(tabs, ignore_index=True) if tabs else pd.DataFrame(columns=TS_COLUMNS)
    return tab, info


def cm_offset_at(epochs, satellite: str = "C", path="results/cm_timeseries.csv") -> pd.DataFrame:
    """The CoM offset (SRF, µm) and its 1σ at ``epochs`` from ``cm_timeseries.csv``.

    Linear interpolation between the series' rows (at most a day apart): exact for the
    smoothed mean of the random walk between events; for σ it misses the smoothed variance's
    bulge between two nodes, at most q Δt / 4 in variance (Δt ≤ 1 day). Across a trim the
    jump is spread over the day that holds it (the trims table gives the day, not the time).

    Parameters
    ----------
    epochs : float, str or sequence of them
        GPS seconds past J2000, or ISO strings on the GPS time scale.
    satellite : str, optional
        "C" (default) or "D".
    path : str or Path, optional
        The series (``results/cm_timeseries.csv``).

    Returns
    -------
    pandas.DataFrame
        Columns epoch_gps, x_um, y_um, z_um, sigma_x_um, sigma_y_um, sigma_z_um, one row per
        epoch.

    Raises
    ------
    ValueError
        When the file has no row of ``satellite``, or an epoch lies outside the series (beyond
        the 1 s of its ISO truncation; no extrapolation).
    """
    ts = pd.read_csv(path)
    ts = ts[ts["satellite"].astype(str) == str(satellite)]
    if ts.empty:
        raise ValueError(f"{path}: no rows for satellite {satellite!r}")
    tn = np.array([iso_to_gps(e) for e in ts["epoch"]])
    order = np.argsort(tn)
    tn = tn[order]
    ep = np.atleast_1d(epochs)
    t = np.array([iso_to_gps(e) if isinstance(e, str) else float(e) for e in ep], float)
    # the rows' epochs are ISO to the second (truncated): the first and last event to < 1 s
    if np.any(t < tn[0] - 1.0) or np.any(t > tn[-1] + 1.0):
        raise ValueError(f"epochs outside the series of {path} ({ts['epoch'].iloc[order[0]]} .. "
                         f"{ts['epoch'].iloc[order[-1]]}): no extrapolation")
    out = {"epoch_gps": t}
    for col in ("x_um", "y_um", "z_um", "sigma_x_um", "sigma_y_um", "sigma_z_um"):
        out[col] = np.interp(t, tn, ts[col].to_numpy(float)[order])
    return pd.DataFrame(out)
