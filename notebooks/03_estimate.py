# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.6
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 03 · Estimate the CoM offset
#
# From `filtered.nc` (the prepared event of `01_filter`; ACC1A is not read again) and SCA1B. The paper's
# method in cells: the design matrix of eq. 5 from the band-passed ω̇ and ω products, the weighted least
# squares of eq. 7 with P = diag(1/100, 1, 1) in AF (eq. 8), σ0 (eq. 10) and the covariance (eq. 9); then
# the library's solution (`event.solve_event`: windows checked one by one, eclipse steps regressed,
# a σ that accounts for the residuals' correlation — the one reported — and the Cramér–Rao bound), the
# residuals per window, the SCA1B solution (§2.2, eq. 6) and Fig. 5. Writes `estimate.json` (the library's
# solution, with its provenance: source, sha256 of every Level-1 file read, config digest, code version,
# and the manoeuvres the log or MAG1B name that the solution lacks, with why: `acc.windows_missing`).

# %% tags=["parameters"]
# Parameters. The workflow passes every path this notebook reads or writes, and its config
# as JSON (exactly what the rule tracks). Run by hand ("Run all" from notebooks/ after
# `make demo`), the defaults read the demo's results and write only under scratch/.
event_id = "C_2018-06-06"
config_json = ""
config_file = "../config.yaml"
inputs_json = "../results/events/C_2018-06-06/inputs.json"
windows_csv = "../results/events/C_2018-06-06/windows.csv"
windows_json = "../results/events/C_2018-06-06/windows.json"
filtered_nc = "../results/events/C_2018-06-06/filtered.nc"
spectra_nc = "../results/events/C_2018-06-06/spectra.nc"
estimate_json = "scratch/C_2018-06-06/estimate.json"
figures_dir = "scratch/C_2018-06-06/figures"

# %%
import numpy as np
import pandas as pd
import xarray as xr
from IPython.display import Image, display

from cmoffset import frames
from cmoffset.event import datasets as event   # one event from its datasets: solve_event, estimate.json
from cmoffset.attitude import rates
from cmoffset.estimator import kinematics, lsq, prepare
from cmoffset.steps import pipeline, plots
from cmoffset.atomic import write_json_atomic
from cmoffset.io import read_sca1b_files

cfg = pipeline.notebook_config("nb_estimate", config_json, config_file)
ctx = pipeline.EventContext.load(cfg, event_id, inputs_json, windows_csv, figures_dir, windows_json)
filtered = xr.load_dataset(filtered_nc)
spectra = xr.load_dataset(spectra_nc)
state = pipeline.EventStatus(filtered.attrs["status"], filtered.attrs["reason"])    # what 01_filter recorded
print(ctx.describe(), "| filtered.nc status:", state.status, state.reason)

# %% [markdown]
# ## Eq. 5 — l = A(ω, ω̇) d
# The observations: every good sample inside a window (`used`), the band-passed linear acceleration l and
# the design matrix from the band-passed ω̇ and ω_iω_j (AF).

# %%
ok = state.ok                 # the event has observations (a failure of the solution below keeps them)
if ok:
    used = filtered["used"].values.astype(bool)
    t_obs = filtered["time"].values[used]
    l = filtered["lin_acc_filtered"].values[used]                              # (n, 3) m/s²
    A = kinematics.design_matrix(filtered["omega"].values[used], filtered["ang_acc_filtered"].values[used],
                                 products=filtered["omega_products_filtered"].values[used])   # (n, 3, 3) 1/s²
    print(f"{used.sum()} epochs in {len(ctx.windows)} windows; A {A.shape}, l {l.shape}")

# %% [markdown]
# ## Eq. 7-10 — weighted least squares and the paper's σ
# d = (AᵀPA)⁻¹AᵀPl with P = diag(`estimate.weights_af`) (eq. 8); σ0² = eᵀPe / (n - 3) (eq. 10),
# σ_d² = (AᵀPA)⁻¹σ0² (eq. 9). Eq. 9 treats the residuals as white; they are band-limited by the cascade,
# so this σ is too small — see the next cell.

# %%
ec = prepare.estimate_config(cfg)
srf_from_af = frames.srf_from_af_matrix(cfg.get("af_to_srf"))
if ok:
    P = np.diag(ec["weights_af"])
    d_af, N = lsq.weighted_least_squares(A, l, P)
    sigma0 = lsq.unit_weight_sigma(A, l, P, d_af)
    C_af = lsq.covariance(N, sigma0)
    d_srf_um = 1e6 * srf_from_af @ d_af
    sigma_srf_um = 1e6 * np.sqrt(np.diag(srf_from_af @ C_af @ srf_from_af.T))
    print(f"sigma0 = {sigma0:.3e} m/s²")
    display(pd.DataFrame({"d_um (eq. 7)": d_srf_um, "sigma_um (eq. 9-10)": sigma_srf_um}, index=["X", "Y", "Z"]).round(2))

# %% [markdown]
# ## The library's solution (`event.solve_event`) — written to `estimate.json`
# The same equations over the windows that pass their checks, with the steps of the linear accelerations
# (eclipse transitions) as nuisance regressors; σ from the residuals' autocovariance (HAC) beside the
# paper's σ (eq. 9-10) and the Cramér–Rao bound from the noise PSD of `02_spectra`. SCA1B (1 Hz) feeds the
# attitude-based solution (§2.2).

# %%
sca = None
if ok and cfg["sca1b"].get("enabled", True) and ctx.has_product("SCA1B"):
    sca = read_sca1b_files(ctx.level1_files("SCA1B"), *ctx.span_gps)
noise_psd = (spectra["noise_freq"].values, spectra["noise_psd"].values) if "noise_psd" in spectra else None
solution = state.step("solve the event", event.solve_event, filtered, ctx.windows, cfg, sca_ds=sca,
                      event_id=event_id, noise_psd=noise_psd)
result = pipeline.event_result(ctx, solution, state.status, state.reason)
write_json_atomic(estimate_json, result)
print("status:", result["status"], result.get("reason", ""), "->", estimate_json)
missing = (result.get("acc") or {}).get("windows_missing", result.get("windows_missing", []))
for m in missing:     # what the log or MAG1B name and the solution lacks
    print(f"missing: {m['source']} {m['kind'] or 'manoeuvre'} at {m['time_gps']}: {m['cause']}")
table = pipeline.estimate_summary(result)
if ok and len(table):
    table.loc[table["method"] == "acc", "d_um (plain eq. 7)"] = d_srf_um
table

# %% [markdown]
# ## Residuals per window
# e = l - A d of the plain eq. 7 above, per sub-manoeuvre; and the library's verdict on each window.

# %%
if ok:
    e = l - np.einsum("kij,j->ki", A, d_af)
    kinds = list(prepare.window_records(ctx.windows))
    plots.show_figure(plots.window_residuals(t_obs, e, filtered["window"].values[used], [w["kind"] for w in kinds],
                                             simulated=ctx.simulated, label=f"({event_id})"))
pipeline.window_table(result)

# %% [markdown]
# ## SCA1B solution and Fig. 5 — angular acceleration, ACC1A vs SCA1B (low-latitude pitch)
# SCA1B quaternions → body rates (eq. 6) → ω̇ in AF, band-passed by the same cascade on the same grid.

# %%
w = pipeline.figure_window(ctx, "pitch", last=True)
if sca is not None and w is not None and result["status"] != "failed" and "ang_acc_filtered" in filtered:
    sel = filtered.sel(time=slice(w["start"] - 30.0, w["stop"] + 30.0))
    sca_dot = rates.sca1b_angular_acceleration_af(sca, filtered, cfg, filtered["time"].values).sel(time=sel["time"])
    print(f"SCA1B behind ACC by {sca_dot.attrs.get('time_lag_s', float('nan')):.2f} s")
    fig = plots.fig5_angular_acceleration_comparison(sel["time"].values, sel["ang_acc_filtered"].values,
                                                     sca_dot.values, simulated=ctx.simulated, label=f"({event_id})")
    png, _ = ctx.save_figure(fig, "fig5")
    display(Image(filename=str(png), width=760))   # the saved PNG: not drawn a second time
else:
    ctx.placeholder_figure("fig5", f"no ACC/SCA1B comparison (status {result['status']})")
(result.get("sca1b") or {}).get("status")
