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
# # 02 · Spectra
#
# From `filtered.nc` alone (no ACC1A is read again): Welch PSDs of the linear accelerations before
# (`lin_acc`: short gaps bridged, detrended, not filtered) and after the cascade (`lin_acc_filtered`) in the
# first high-latitude roll (paper Fig. 2), and the PSD of the unfiltered linear accelerations outside the
# sub-manoeuvres (± `estimate.guard_s`) — the noise model of the Cramér–Rao bound in `03_estimate`.
# Writes `spectra.nc` (CF-1.8).

# %% tags=["parameters"]
# Parameters. The workflow passes every path this notebook reads or writes, and its config
# as JSON (exactly what the rule tracks). Run by hand ("Run all" from notebooks/ after
# `make demo`), the defaults read the demo's results and write only under scratch/.
event_id = "C_2018-06-06"
config_json = ""
config_file = "../config.yaml"
inputs_json = "../results/events/C_2018-06-06/inputs.json"
windows_csv = "../results/events/C_2018-06-06/windows.csv"
filtered_nc = "../results/events/C_2018-06-06/filtered.nc"
spectra_nc = "scratch/C_2018-06-06/spectra.nc"
figures_dir = "scratch/C_2018-06-06/figures"

# %%
import numpy as np
import xarray as xr
from scipy import signal
from IPython.display import Image, display

from cmoffset.estimator import filters, prepare
from cmoffset.steps import pipeline, plots
from cmoffset.atomic import write_netcdf_atomic

cfg = pipeline.notebook_config("nb_spectra", config_json, config_file)
ctx = pipeline.EventContext.load(cfg, event_id, inputs_json, windows_csv, figures_dir)
filtered = xr.load_dataset(filtered_nc)
state = pipeline.EventStatus(filtered.attrs["status"], filtered.attrs["reason"])    # what 01_filter recorded
print(ctx.describe(), "| filtered.nc status:", state.status, state.reason)

# %% [markdown]
# ## Fig. 2 — before and after the cascade (first high-latitude roll)
# Welch: Hann window, `nperseg` samples, half overlap, the window's good samples (`bad == 0`).

# %%
welch = dict(window="hann", nperseg=1024, noverlap=512, detrend=False)   # Fig. 2's parameters
spectra = xr.Dataset()
w = pipeline.figure_window(ctx, "roll")
if w is None and len(ctx.windows):
    w = ctx.windows.sort_values("start").iloc[0]
if state.ok and w is not None:
    fs_hz = float(filtered.attrs["sampling_hz"])
    sel = filtered.sel(time=slice(w["start"], w["stop"]))
    good = (sel["bad"].values == 0) & np.all(np.isfinite(sel["lin_acc_filtered"].values), axis=1)
    nper = min(welch["nperseg"], int(good.sum()))
    args = dict(welch, nperseg=nper, noverlap=nper // 2)
    f_hz, psd_before = signal.welch(filters.detrend(sel["lin_acc"].values[good], "linear"), fs=fs_hz, axis=0, **args)
    _, psd_after = signal.welch(sel["lin_acc_filtered"].values[good], fs=fs_hz, axis=0, **args)
    psd_units = "m2 s-4 Hz-1"
    spectra = xr.Dataset(
        {"psd_before": (("freq", "axis"), psd_before, {"units": psd_units, "long_name":
                        "PSD of the linear acceleration, detrended, before the cascade (AF)"}),
         "psd_after": (("freq", "axis"), psd_after, {"units": psd_units, "long_name":
                       "PSD of the band-passed linear acceleration (AF)"})},
        coords={"freq": ("freq", f_hz, {"units": "Hz", "long_name": "frequency"}),
                "axis": ("axis", ["x", "y", "z"], {"long_name": "accelerometer frame axis"})},
        attrs={"window": f"{w['kind']} {w['start']:.1f}-{w['stop']:.1f} GPS s",
               "welch": f"scipy.signal.welch fs={fs_hz} Hz, " + ", ".join(f"{k}={v}" for k, v in args.items())})
    fig = plots.fig2_spectral_density(f_hz, psd_before, psd_after, simulated=ctx.simulated,
                                      label=f"({event_id}, {plots.utc_window(w['kind'], w['start'], w['stop'])})",
                                      f_mark_hz=1.0 / float(filtered.attrs["period_s"]))
    png, _ = ctx.save_figure(fig, "fig2")
    display(Image(filename=str(png), width=760))   # the saved PNG: not drawn a second time
else:
    ctx.placeholder_figure("fig2", f"no spectrum (status {state.status})")

# %% [markdown]
# ## Noise outside the sub-manoeuvres
# The good samples away from every window (± `guard_s`), in contiguous runs (`prepare.noise_runs`, the same
# runs the estimator uses); each run linearly detrended, Welch over the runs (`noise.psd_from_runs`): all in
# `prepare.noise_psd_outside_windows`, which `cmoffset.estimate_event` calls too.

# %%
ec = prepare.estimate_config(cfg)
if state.ok:
    nf_hz, npsd, n_segments, runs = prepare.noise_psd_outside_windows(filtered, ctx.windows, cfg)
    print(f"{len(runs)} run(s), {sum(r.stop - r.start for r in runs) / 3600 / filtered.attrs['sampling_hz']:.2f} h, "
          f"{n_segments} Welch segments of {ec['psd_nperseg']}")
    if npsd is not None:
        spectra = spectra.assign_coords(noise_freq=("noise_freq", nf_hz, {"units": "Hz", "long_name":
                                                    "frequency of the noise PSD"}))
        spectra["noise_psd"] = (("noise_freq", "axis"), npsd, {"units": "m2 s-4 Hz-1", "long_name":
                                "PSD of the unfiltered linear acceleration outside the sub-manoeuvres (AF)"})
        plots.show_figure(plots.noise_spectral_density(nf_hz, npsd, simulated=ctx.simulated, label=f"({event_id})",
                                                       f_mark_hz=1.0 / float(filtered.attrs["period_s"])))

# %% [markdown]
# ## `spectra.nc`

# %%
spectra.attrs.update(pipeline.event_attrs(ctx, state.status, state.reason))
write_netcdf_atomic(spectra, spectra_nc)
spectra
