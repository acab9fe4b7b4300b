"""The CoM offset as a function of time: a state-space model of d(t) per satellite (issue 11).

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

from .timeutil import gps_to_iso, iso_to_gps

DAY_S = 86400.0
AXES = ("x", "y", "z")
TS_COLUMNS = ["satellite", "epoch", "x_um", "y_um", "z_um", "sigma_x_um", "sigma_y_um", "sigma_z_um"]
DIFFUSE_UM = 1e4     # prior sd of the initial state: two orders above any CoM offset (~100 µm)


def transition(dt_days: float, model: str) -> np.ndarray:
    """State transition F over Δt (days): 1x1 for the random walk, 2x2 for the integrated
    random walk (eq. ts-1, ts-2)."""
    if model == "random_walk":
        return np.eye(1)
    return np.array([[1.0, dt_days], [0.0, 1.0]])


def process_noise(dt_days: float, q: float, model: str) -> np.ndarray:
    """Process-noise covariance of one step (eq. ts-1, ts-2), µm²."""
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

    ``z`` (n,): measurements (NaN where a node is an output epoch only), ``r`` (n,): their
    variances; ``jumps`` (n,): the known input u added on the step into node k (trims in
    [t_(k-1), t_k)), ``jump_var`` (n,): its variance. Returns (x_smoothed (n,), var (n,),
    log_likelihood over the innovations after the state is determined (the first
    measurement for ts-1, the first two for ts-2))."""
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
    """q (µm²/day for ts-1, µm²/day³ for ts-2) maximising the innovations likelihood of the
    events (:func:`kalman_rts`), searched in log10 q within ``bounds_log10``."""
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
    """(u (n, 3) µm, var (n, 3) µm²): every trim at t_trim lands on the first node with
    t > t_trim (the CoM moves at the trim; the trims table gives its day)."""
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
    """00:00 (GPS time scale) of every day from the first event's day to the last event's."""
    d0 = pd.Timestamp(gps_to_iso(t_first_gps)).normalize()
    d1 = pd.Timestamp(gps_to_iso(t_last_gps)).normalize()
    return np.array([iso_to_gps(d.strftime("%Y-%m-%dT%H:%M:%S")) for d in pd.date_range(d0, d1, freq="D")])


def com_time_series(event_t_gps, d_um, sigma_um, trims=None, model: str = "random_walk",
                    q_um2_per_day=None, trim_sigma_um: float = 100.0, output_t_gps=None):
    """Smoothed d(t) per SRF axis on the event epochs and the output epochs.

    ``event_t_gps`` (n,), ``d_um`` (n, 3), ``sigma_um`` (n, 3): the events (non-finite rows
    per axis skipped); ``trims``: table with gps, axis, amount_um
    (:func:`cmoffset.aggregate.read_trims`); ``q_um2_per_day``: None (estimated per axis), a
    number or three. Returns (t_gps (m,), x (m, 3), sigma (m, 3), q (3,)) on the sorted union
    of the event and output epochs."""
    model = _check_model(model)
    te = np.asarray(event_t_gps, float)
    d = np.atleast_2d(np.asarray(d_um, float))
    s = np.atleast_2d(np.asarray(sigma_um, float))
    if output_t_gps is None:
        output_t_gps = daily_epochs(te.min(), te.max()) if te.size else np.zeros(0)
    nodes = np.unique(np.concatenate([te, np.asarray(output_t_gps, float)]))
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
    """cm_timeseries.csv rows (DESIGN.md §6)."""
    x = np.asarray(x_um, float)
    s = np.asarray(sigma_um, float)
    return pd.DataFrame({"satellite": satellite, "epoch": [gps_to_iso(v) for v in t_gps],
                         "x_um": x[:, 0], "y_um": x[:, 1], "z_um": x[:, 2],
                         "sigma_x_um": s[:, 0], "sigma_y_um": s[:, 1], "sigma_z_um": s[:, 2]},
                        columns=TS_COLUMNS)


def cm_timeseries_table(cm: pd.DataFrame, trims, cfg: dict, method: str = "acc_cal"):
    """cm_timeseries.csv for every satellite of cm_offsets.csv, each from its own events and
    its own trims (``trims``: {satellite: table} of :func:`cmoffset.aggregate.read_trims_by_satellite`,
    one table for every satellite, or None), from ``method`` (falling back to ``acc`` when
    ``method`` has no usable row). Returns (table, per-satellite info with q)."""
    from .calibration import mission_config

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
    """The CoM offset (SRF, µm) and its 1σ at ``epochs`` (GPS seconds past J2000, or ISO
    strings on the GPS time scale) from ``cm_timeseries.csv``.

    Linear interpolation between the series' rows (at most a day apart): exact for the
    smoothed mean of the random walk between events; for σ it misses the smoothed variance's
    bulge between two nodes, at most q Δt / 4 in variance (Δt ≤ 1 day). Across a trim the
    jump is spread over the day that holds it (the trims table gives the day, not the time).
    Epochs outside the series (beyond the 1 s of its ISO truncation) raise ValueError (no
    extrapolation)."""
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
