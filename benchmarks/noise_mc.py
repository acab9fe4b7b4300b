"""Is σ honest over a whole simulated mission? A pooled noise Monte Carlo.

`robustness.py` runs one noise realisation per event, so its tail counts (components beyond 3σ)
rest on 72 numbers per mission: an honest Gaussian σ puts one or more of 72 beyond 3σ in 18 % of
missions. This script separates the question "is the reported σ right for the noise?" from the
instrument's systematic errors and from that one realisation. Per event of the mission:

1. the event is simulated as the workflow sees it, and its windows are found from its ACC1A
   alone (`detect_windows`), as in the workflow;
2. the same event is simulated again without noise (same plan, same random stream:
   ``noise_scale: 0``), and its true instrument gains are divided out (`instrument_removed`:
   ACC-only data cannot see a per-mission scale factor; acc_cal determines it);
3. ``--draws`` times: fresh ACC noise (the simulator's coloured noise, the event's noise levels)
   and fresh SCA1B attitude noise (star-camera white noise, or the fused product's, as the event
   was simulated) are added, and the estimator runs as the workflow does (`estimate_event_from_datasets`).

It prints, per method (acc, sca1b) and SRF axis, over all draws of all events: the mean of
z² = (error / σ)² (1 for an honest σ; its standard error sqrt(2 / N)), the sd and mean of z, the
counts beyond 2σ and 3σ beside what a Gaussian gives, and how often σ sat below the CRB (the ACC
σ is raised to it; the SCA1B σ to the joint bound). SCA1B draws without a solution (status
underdetermined) are counted, not scored.

    .venv/bin/python benchmarks/noise_mc.py --config harsh --seed 1 --n-events 24 --draws 4

Is the estimator efficient? ``--paper`` runs the paper's plain method (all windows, no checks) on
the same draws; ``--bias-scale 1e-3`` adds one estimate per event with the noise times 1e-3 (the
estimator's own error without noise: what the model leaves, e.g. a leaked thruster pulse), and
the scatter about it; ``rms_err_over_crb_all`` is the RMS of error / CRB of all windows (1 for an
efficient, unbiased estimator). ``--clean-only``: the events robustness.py calls clean.

    .venv/bin/python benchmarks/noise_mc.py --config demo --draws 3 --paper --bias-scale 1e-3 --clean-only

Ours against the paper's plain method, in expectation: with ``--paper`` a paired summary follows
(:func:`paired_summary`). One draw is one whole-mission sample: the same events (all selected
ones, or the clean ones with ``--clean-only``), each with its r-th noise draw, so that draw r
gives one clean RMS of ``acc:ours`` and one of ``acc:paper``, the number robustness.py compares
on its single mission. Per SRF axis it prints the mean over draws of each method's clean RMS,
the mean paired difference (ours − paper) with its standard error over draws
(sd / sqrt(draws)), and the share of draws in which ours <= paper. Both methods see the same
noise on the same events, so the difference measures the methods, not the draw: a mean
difference within about 2 SE of zero says the two are the same in expectation, and a share
near 50 % that a single mission's "ours <= paper" is a coin flip.

    .venv/bin/python benchmarks/noise_mc.py --config demo --seed 1 --n-events 25 --draws 6 --paper --clean-only

Everything here is measured, nothing is asserted: the numbers go into docs/validation.md.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd
from scipy.stats import norm

from robustness import CONFIGS, instrument_removed, mission_config, near_transition, paper_method

from cmoffset.simulate import instruments as ins
from cmoffset.simulate.event import simulate_event
from cmoffset.simulate.spec import EventSpec
from cmoffset.simulate.mission import plan_mission
from cmoffset.simulate.rotations import quat_mul
from cmoffset.event import estimate_event_from_datasets
from cmoffset.estimator.windows import detect_windows

CLEAN_MARGIN_S = 60.0   # an event is clean when no shadow transition lies within this of a window (robustness.py)


def fresh_acc_noise(acc0, spec: EventSpec, rng, scale: float = 1.0):
    """The noise-free ACC1A with a new draw of the simulator's coloured noise at the event's levels
    (times ``scale``)."""
    out = acc0.copy(deep=True)
    n = out.sizes["time"]
    k = float(spec.noise_scale) * float(spec.acc_noise_scale) * float(scale)
    lin, ang = out["lin_acc"].values, out["ang_acc"].values
    for i in range(3):
        lin[:, i] += k * ins.coloured_noise(n, 10.0, ins.LIN_ASD_AF[i], ins.NOISE_CORNER_HZ, rng)
        ang[:, i] += k * ins.coloured_noise(n, 10.0, ins.ANG_ASD_AF[i], ins.NOISE_CORNER_HZ, rng)
    return out


def fresh_sca_noise(sca0, spec: EventSpec, rng):
    """The noise-free SCA1B with a new draw of the event's attitude noise (body side, q ∘ dq)."""
    q0 = sca0["quat"].values
    if spec.sca_mode == "star_camera":
        dq = ins.star_camera_white_quat(q0.shape[0], rng, white_srf=spec.sca_white_srf_rad, scale=spec.noise_scale)
    else:
        dq = ins.star_camera_noise_quat(q0.shape[0], rng, sigma_srf=spec.sca_noise_srf_rad,
                                        scale=spec.noise_scale, white_srf=spec.sca_white_srf_rad)
    q = quat_mul(q0, dq)
    q *= np.where(q[:1, 0] < 0, -1.0, 1.0)
    flips = np.sum(q[1:] * q[:-1], axis=1) < 0  # sign-continuous, as the simulator writes it
    q *= np.where(np.cumsum(np.r_[False, flips]) % 2 == 1, -1.0, 1.0)[:, None]
    out = sca0.copy(deep=True)
    out["quat"].values[:] = q
    return out


def _vec(v):
    return np.full(3, np.nan) if v is None else np.array([np.nan if x is None else x for x in v], float)


def _rows(res: dict, truth: dict, draw, suffix: str = "", methods=("acc", "sca1b")) -> list[dict]:
    d_true = np.asarray(truth["d_srf_m"]) * 1e6
    rows = []
    for method in methods:
        sol = res[method] or {}
        err = _vec(sol.get("d_srf_um")) - d_true
        sig = sol.get("sigma_paper_srf_um") if suffix == ":paper" else sol.get("sigma_srf_um")
        crb_all = (sol.get("information") or {}).get("crb_all_windows_srf_um")
        rows.append({"event": truth["event_id"], "draw": draw, "method": method + suffix, "status": sol.get("status"),
                     **{f"err_{a}": err[i] for i, a in enumerate("xyz")},
                     **{f"sig_{a}": _vec(sig)[i] for i, a in enumerate("xyz")},
                     **{f"crb_{a}": _vec(sol.get("crb_srf_um"))[i] for i, a in enumerate("xyz")},
                     **{f"crball_{a}": _vec(crb_all)[i] for i, a in enumerate("xyz")}})
    return rows


def event_draws(spec: dict, seed_seq, cfg: dict, draws: int, rng, paper: bool = False,
                bias_scale: float = 0.0) -> list[dict]:
    """The rows (one per draw and method) of one event: error, σ, CRB and CRB of all windows per
    SRF axis (µm). With ``paper``, also the paper's plain method (:func:`robustness.paper_method`)
    on the same draws (method ``acc:paper``); with ``bias_scale`` > 0, one more estimate with the
    noise times ``bias_scale`` (draw -1, method ``acc:bias``): what the estimator gives without
    noise (the model's own error on this event, bias_scale of the noise left to keep its PSD)."""
    acc, _sca, truth = simulate_event(spec, np.random.default_rng(seed_seq))
    win = detect_windows(acc, pd.DataFrame([[truth["start"], truth["stop"]]], columns=["start", "stop"]), cfg)
    quiet = dict(spec, noise_scale=0.0)
    acc0, sca0, _ = simulate_event(quiet, np.random.default_rng(seed_seq))
    acc0 = instrument_removed(acc0, truth)
    es = EventSpec.from_any(spec)
    pcfg = paper_method(cfg) if paper else None
    rows = []
    if bias_scale > 0:
        res = estimate_event_from_datasets(fresh_acc_noise(acc0, es, rng, bias_scale), win, cfg)
        rows += _rows(res, truth, -1, ":bias", ("acc",))
    for r in range(draws):
        acc_r = fresh_acc_noise(acc0, es, rng)
        res = estimate_event_from_datasets(acc_r, win, cfg, sca_ds=fresh_sca_noise(sca0, es, rng))
        rows += _rows(res, truth, r)
        if paper:
            rows += _rows(estimate_event_from_datasets(acc_r, win, pcfg), truth, r, ":paper", ("acc",))
    clean = not near_transition(truth, CLEAN_MARGIN_S)
    for row in rows:
        row["clean"] = clean
    return rows


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per method and SRF axis: mean z² ± its standard error, sd and mean of z, tail counts."""
    out = []
    for method, g in df.groupby("method", sort=False):
        for a in "xyz":
            z = (g[f"err_{a}"] / g[f"sig_{a}"]).to_numpy(float)
            z = z[np.isfinite(z)]
            n = z.size
            if n == 0:
                continue
            below = (g[f"sig_{a}"] < g[f"crb_{a}"] * (1 - 1e-9)).sum()
            err = g[f"err_{a}"].to_numpy(float)
            crb_all = g[f"crball_{a}"].to_numpy(float) if f"crball_{a}" in g else np.full(err.size, np.nan)
            ok = np.isfinite(err) & np.isfinite(crb_all)
            # the noise scatter against the bound: RMS of error / CRB of all windows (1 for an
            # efficient, unbiased estimator; its standard error sqrt(1 / (2 N)))
            eff = float(np.sqrt(np.mean((err[ok] / crb_all[ok]) ** 2))) if ok.any() else np.nan
            out.append({"method": method, "axis": a, "n": n,
                        "rms_err_over_crb_all": eff,
                        "mean_sig_over_crb_all": float(np.nanmean(g[f"sig_{a}"] / g[f"crball_{a}"]))
                        if f"crball_{a}" in g else np.nan,
                        "n_no_solution": int((~g["status"].astype(str).str.startswith("ok")).sum()),
                        "mean_z2": np.mean(z**2), "se_mean_z2": np.sqrt(2.0 / n),
                        "sd_z": np.std(z, ddof=1), "mean_z": np.mean(z), "se_mean_z": 1 / np.sqrt(n),
                        "n_gt2": int((np.abs(z) > 2).sum()), "exp_gt2": n * 2 * norm.sf(2),
                        "n_gt3": int((np.abs(z) > 3).sum()), "exp_gt3": n * 2 * norm.sf(3),
                        "n_sigma_below_crb": int(below)})
    return pd.DataFrame(out)


def paired_summary(df: pd.DataFrame, ours: str = "acc", paper: str = "acc:paper") -> pd.DataFrame:
    """Ours against the paper's plain method over noise draws of the same mission: per SRF axis,
    the clean RMS of each method per draw, its mean over draws, the paired difference and how often
    ours is the smaller.

    One draw (``draw`` r >= 0; the noise-free ``acc:bias`` rows, draw -1, are left out) is one
    whole-mission sample: every clean event of ``df`` with its r-th noise draw, the same noise for
    both methods. Its clean RMS per method is the root mean square of the error over the clean
    events where both methods have an error on that axis (the pairing: an event either method has
    no value for leaves both).

    Parameters
    ----------
    df : pandas.DataFrame
        The rows of :func:`event_draws` (columns ``event``, ``draw``, ``method``, ``clean`` and
        ``err_x`` … ``err_z`` in µm, ``crball_x`` … ``crball_z``).
    ours, paper : str
        The two methods compared (the ``method`` column): ours (default ``acc``) and the paper's
        plain method (default ``acc:paper``).

    Returns
    -------
    pandas.DataFrame
        One row per SRF axis: ``axis``, ``draws`` (draws with a paired value), ``events`` (clean
        events paired per draw, the smallest over draws), ``mean_rms_ours``, ``mean_rms_paper``
        (µm, mean over draws of the clean RMS), ``mean_diff`` (µm, mean over draws of ours − paper),
        ``se_diff`` (µm, its standard error: sd over draws / sqrt(draws); NaN for one draw),
        ``share_ours_le_paper`` (fraction of draws with ours <= paper) and ``mean_crb_all``
        (µm, the mean CRB of all windows of ours over the clean events, for scale). Empty when
        ``df`` has no rows of one of the methods.
    """
    g = df[(df["draw"] >= 0) & df["clean"].astype(bool)]
    a_rows, p_rows = g[g["method"] == ours], g[g["method"] == paper]
    if a_rows.empty or p_rows.empty:
        return pd.DataFrame()
    both = a_rows.merge(p_rows, on=["event", "draw"], suffixes=("_ours", "_paper"))
    out = []
    for x in "xyz":
        eo, ep = both[f"err_{x}_ours"].to_numpy(float), both[f"err_{x}_paper"].to_numpy(float)
        ok = np.isfinite(eo) & np.isfinite(ep)
        per = pd.DataFrame({"draw": both["draw"][ok], "so": eo[ok] ** 2, "sp": ep[ok] ** 2}).groupby("draw")
        rms_o, rms_p = np.sqrt(per["so"].mean()), np.sqrt(per["sp"].mean())
        diff = (rms_o - rms_p).to_numpy(float)
        n = diff.size
        out.append({"axis": x, "draws": n, "events": int(per.size().min()) if n else 0,
                    "mean_rms_ours": float(rms_o.mean()) if n else np.nan,
                    "mean_rms_paper": float(rms_p.mean()) if n else np.nan,
                    "mean_diff": float(diff.mean()) if n else np.nan,
                    "se_diff": float(diff.std(ddof=1) / np.sqrt(n)) if n > 1 else np.nan,
                    "share_ours_le_paper": float(np.mean(diff <= 0)) if n else np.nan,
                    "mean_crb_all": float(a_rows.groupby("event")[f"crball_{x}"].mean().mean())})
    return pd.DataFrame(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="harsh", choices=list(CONFIGS))
    p.add_argument("--seed", type=int, default=None, help="simulation.seed (another mission)")
    p.add_argument("--n-events", type=int, default=24, help="the mission's events (its plan depends on it)")
    p.add_argument("--events", default=None, help="comma-separated event indices (default: all)")
    p.add_argument("--draws", type=int, default=4, help="noise draws per event")
    p.add_argument("--csv", default=None, help="also write every draw's errors here")
    p.add_argument("--paper", action="store_true", help="also the paper's plain method on the same draws")
    p.add_argument("--bias-scale", type=float, default=0.0,
                   help="> 0: also one estimate per event with the noise times this (the estimator's own error "
                        "without noise, acc:bias), and the scatter about it")
    p.add_argument("--clean-only", action="store_true",
                   help="only the clean events (no shadow transition within 60 s of a window, as robustness.py)")
    a = p.parse_args(argv)
    cfg = mission_config(a.config, a.seed)
    specs, seeds, _rng, _trims = plan_mission(cfg, a.n_events)
    ks = range(len(specs)) if a.events is None else [int(k) for k in a.events.split(",")]
    rng = np.random.default_rng([int(cfg["simulation"].get("seed", 0)), 0x4D43])
    t0 = time.perf_counter()
    rows = []
    for k in ks:
        t1 = time.perf_counter()
        if a.clean_only:
            _acc, _sca, truth = simulate_event(specs[k], np.random.default_rng(seeds[k]))
            if near_transition(truth, CLEAN_MARGIN_S):
                continue
        rows += event_draws(specs[k], seeds[k], cfg, a.draws, rng, a.paper, a.bias_scale)
        print(f"event {k} {rows[-1]['event']}: {a.draws} draws, {time.perf_counter() - t1:.0f} s", flush=True)
    df = pd.DataFrame(rows)
    if a.csv:
        df.to_csv(a.csv, index=False)
    pd.set_option("display.width", 250)
    print(f"\n=== {a.config} (seed {cfg['simulation'].get('seed', 0)}): {len(ks)} events x {a.draws} draws, "
          f"{time.perf_counter() - t0:.0f} s ===")
    print(summary(df).round(3).to_string(index=False))
    if a.bias_scale > 0:
        # error = the estimator's own error without noise (acc:bias) + the noise's: their parts
        b = df[df["method"] == "acc:bias"].set_index("event")
        g = df[df["method"] == "acc"]
        crb = g.groupby("event")[[f"crball_{x}" for x in "xyz"]].mean()   # the bound at the event's noise
        print("\n  acc: RMS over events of the noise-free error (bias), and the scatter about it, both over the CRB "
              "of all windows (at the event's noise):")
        for x in "xyz":
            bias = b[f"err_{x}"] / crb[f"crball_{x}"]
            scat = (g[f"err_{x}"] - g["event"].map(b[f"err_{x}"])) / g["event"].map(crb[f"crball_{x}"])
            print(f"    {x}: bias {np.sqrt(np.nanmean(bias**2)):.3f}  scatter {np.sqrt(np.nanmean(scat**2)):.3f} "
                  f"(n {int(scat.notna().sum())})")
    if a.paper:
        pair = paired_summary(df)
        print("\n  acc:ours against acc:paper (the paper's plain method) over the draws: one draw = one mission sample "
              "(the clean events, each with that draw's noise, the same for both); per draw the clean RMS (um) of each, "
              "its mean over draws, the mean paired difference ours - paper +- its SE over draws, and the share of "
              "draws with ours <= paper")
        print(pair.round(4).to_string(index=False) if not pair.empty else "  (no clean event with both methods)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
