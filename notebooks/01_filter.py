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
# # 01 · Filtering one CoM calibration event
#
# Liu et al. (2024) §2.1, step by step: read the event's ACC1A (10 Hz, accelerometer frame AF); find its
# sub-manoeuvre windows where the operators' log and the MAG1B torquer currents say, and blind over the
# campaign (written as `windows.csv` and `windows.json`); build the Butterworth cascade of the config (3rd-order high-pass 30 mHz, 5th-order high-pass 40 mHz, 4th-order
# low-pass 166 mHz by default) and look at it next to the 83 mHz manoeuvre line; find the attitude-thruster
# pulses against the torquer square wave and bridge them; then `cmoffset.estimator.prepare.prepare_event` detrends and
# band-passes l and ω̇, integrates ω and band-passes every regressor of eq. 5 alike. The prepared event is
# written as `filtered.nc` — the only input of `02_spectra` and `03_estimate` — with paper Fig. 3 and 4.
#
# To try another filter, edit `cfg["filters"]` in the settings cell and run all: every cell below and
# `prepare_event` read it from there.

# %% tags=["parameters"]
# Parameters. The workflow passes every path this notebook reads or writes, and its config
# as JSON (exactly what the rule tracks). Run by hand ("Run all" from notebooks/ after
# `make demo`), the defaults read the demo's results and write only under scratch/.
event_id = "C_2018-06-06"
config_json = ""                      # the rule's config (JSON); empty: config_file's
config_file = "../config.yaml"
index_csv = "../results/events/index.csv"
inputs_json = "../results/events/C_2018-06-06/inputs.json"
windows_csv = "scratch/C_2018-06-06/windows.csv"
windows_json = "scratch/C_2018-06-06/windows.json"
filtered_nc = "scratch/C_2018-06-06/filtered.nc"
figures_dir = "scratch/C_2018-06-06/figures"

# %%
import numpy as np
import xarray as xr
from IPython.display import Image, display

from cmoffset.estimator import filters, prepare
from cmoffset.steps import pipeline, plots
from cmoffset.atomic import write_netcdf_atomic

cfg = pipeline.notebook_config("nb_filter", config_json, config_file)
ctx = pipeline.EventContext.load(cfg, event_id, inputs_json, None, figures_dir)   # its windows: found below
ctx.inputs["brackets"]

# %% [markdown]
# ## The event's ACC1A
# The campaign's span in the operators' log (SCE) ± `events.pad_s`, from the daily files the fetch step
# extracted (each checked against the sha256 recorded then). ACC1A is time-tagged in receiver time; the
# day's CLK1B `eps_time` (GPS = receiver time + eps, about −17 ms) puts it on GPS seconds past J2000
# (`time_ref` G in the attributes; R, with a warning, where CLK1B is absent). An event without data or
# windows, or whose data cannot be read, is recorded as data (status and reason in `filtered.nc`).

# %%
state = pipeline.EventStatus(*pipeline.input_status(ctx.inputs))  # ok or no_data; a failing step: failed
acc = state.step("read ACC1A", ctx.read_acc)    # receiver time -> GPS with the day's CLK1B eps_time
print("status:", state.status, state.reason)
acc

# %% [markdown]
# ## The sub-manoeuvre windows
# Each manoeuvre the operators' log times, and each MAG1B torquer burst (the commanded square wave: its
# edges time the window to a few 0.1 s), is searched at its epoch with the known period and length, at a
# threshold set by the false-alarm rate of a known epoch; a blind scan of the angular accelerations over
# the SOE brackets finds the rest and cross-checks them (`cmoffset.estimator.windows.detect_windows`).
# Overlapping detections are one window. What became of every manoeuvre the log or MAG1B names goes to
# `windows.json` (`manoeuvres`: its window, or why there is none), with each window checked against the
# log, MAG1B and the ACC mode (`crosscheck`).

# %%
# the log's manoeuvres (from the events index), MAG1B where the archives hold it, and the ACC read above
windows, windows_status = pipeline.event_windows(ctx, acc, index_csv, state)
pipeline.write_event_windows(windows, windows_status, windows_csv, windows_json)
ctx = ctx.with_windows(windows, windows_status)
state = pipeline.EventStatus(*ctx.status)      # ok, no_data, no_windows or failed
print(ctx.describe())
windows

# %% [markdown]
# ## Settings and the Butterworth cascade (paper §2.1)
# Second-order sections from `filters.cascade`; applied forward and backward (`zero_phase`), so the gain
# of the data is |H|² and there is no delay. The group delay shown is that of one causal pass (what
# `zero_phase: false` would put into l and into every regressor alike).

# %%
fc = filters.filter_config(cfg)               # the filters section with its defaults
ec = prepare.estimate_config(cfg)             # pulse_action, guard_s, ...
fs_hz = float(acc.attrs["sampling_hz"]) if acc is not None else 10.0
period_s = float(cfg["windows"]["period_s"])  # MTQ square wave: 12 s, i.e. 83 mHz
sos = filters.butterworth_cascade(fc["cascade"], fs_hz)
f_hz = np.geomspace(2e-3, fs_hz / 2, 600)
gain = np.abs(filters.cascade_response(sos, f_hz, fs_hz, zero_phase=fc["zero_phase"]))
phase = np.unwrap(np.angle(filters.cascade_response(sos, f_hz, fs_hz, zero_phase=False)))
delay_s = -np.gradient(phase, 2 * np.pi * f_hz)             # group delay -dφ/dω of one causal pass
f0 = 1.0 / period_s
g0 = abs(filters.cascade_response(sos, f0, fs_hz, zero_phase=fc["zero_phase"])[0])
print(f"cascade {fc['cascade']}\ngain at {1e3 * f0:.1f} mHz: {g0:.4f}; causal group delay there: "
      f"{filters.group_delay_s(sos, f0, fs_hz):.2f} s; zero phase: {fc['zero_phase']}")
plots.show_figure(plots.plot_cascade_response(f_hz, gain, delay_s, f_mark_hz=f0, zero_phase=fc["zero_phase"],
                                         simulated=ctx.simulated, label=f"({event_id})"))

# %% [markdown]
# ## Attitude-thruster pulses
# Short gaps (≤ `bridge_max_s`) are bridged. Where the event's archives hold THR1B (every thruster
# activation, GPS time and on-time), its activations ± `pulse_margin_s` are the pulses and the ACC
# detector is the cross-check: its flags without an activation within ±1 s and the activations it
# missed are listed. Without THR1B the detector alone finds them: inside each sub-manoeuvre the torquer
# square wave is modelled and the pulses are the outliers of the remainder
# (`pulses.detect_pulses_against_mtq`, false-alarm rate erfc(k/√2) per sample); a window with more flagged
# stretches than `filters.pulse_max_per_window` is a misfit of the square-wave model, not a pulse train, and
# is retested against its own remainder. `prepare.thruster_flags` does both; the pulses are bridged on the
# remainder and the square wave added back (`estimate.pulse_action: bridge`). This is `prepare_event`'s
# first step, `prepare.pulse_step`: run here to show it, and handed to `prepare_event` below.

# %%
thrusters = state.step("read THR1B", ctx.thruster_intervals)     # activations; None without THR1B
# a failure is recorded as data (e.g. a window whose times do not parse)
pulses = state.step("find the thruster pulses", prepare.pulse_step, acc, ctx.windows, cfg, thrusters)
if pulses is not None:
    check = pulses["check"]
    print(f"pulses from {check['source']}: {len(pulses['pulses'])}, {int(pulses['pulse'].sum())} samples; "
          f"{int(pulses['bridged'].sum())} samples bridge short gaps")
    if thrusters is not None:
        print(f"THR1B: {check['n_activations']} activations; detector flags without one: "
              f"{len(check['detector_without_activation'])}; activations the detector missed: "
              f"{len(check['activations_missed'])}")
    if check.get("flags_withdrawn"):
        print("windows retested against their own remainder:", check["flags_withdrawn"])
    plots.show_figure(plots.pulses_overview(pulses["time"], pulses["raw"], pulses["x"], pulses["pulses"], channel=0,
                                            simulated=ctx.simulated, label=f"(lin. acc. x AF, {event_id})"))
else:
    print("status:", state.status, state.reason)

# %% [markdown]
# ## The prepared event → `filtered.nc`
# `prepare_event`: short gaps and pulses bridged as above, l and ω̇ detrended and band-passed by the
# cascade, ω integrated from the band-passed ω̇ (`kinematics.angular_rate`), the six products ω_iω_j
# band-passed like the data — so that F(l) = F(A) d holds (paper §3.1). Flags `bad` (bridged, pulse,
# filter edge ± `guard_s`) and `used` (in a window, not bad); the filter in the attributes. netCDF, CF-1.8,
# time in GPS seconds (see its `comment`).

# %%
prepared = state.step("prepare the event", prepare.prepare_event, acc, ctx.windows, cfg,
                      thruster_intervals=thrusters, pulses=pulses)      # the pulse step shown above
filtered = pipeline.with_gps_time(prepared if prepared is not None else xr.Dataset())
filtered.attrs.update(pipeline.event_attrs(ctx, state.status, state.reason))
write_netcdf_atomic(filtered, filtered_nc)
print("status:", state.status, state.reason, "->", filtered_nc)
filtered

# %% [markdown]
# ## Fig. 3 — linear acceleration of the first high-latitude roll (detrended and filtered)

# %%
w = pipeline.figure_window(ctx, "roll")
if w is not None and "lin_acc_filtered" in filtered:
    sel = filtered.sel(time=slice(w["start"] - 30.0, w["stop"] + 30.0))
    fig = plots.fig3_linear_acceleration(sel["time"].values, filters.detrend(sel["lin_acc"].values, "linear"),
                                         sel["lin_acc_filtered"].values, simulated=ctx.simulated,
                                         label=f"{event_id}, {w['kind']}")
    png, _ = ctx.save_figure(fig, "fig3")
    display(Image(filename=str(png), width=760))   # the saved PNG: not drawn a second time
else:
    ctx.placeholder_figure("fig3", f"no roll window to draw (status {state.status})")

# %% [markdown]
# ## Fig. 4 — ACC angular acceleration of the low-latitude pitch (detrended and filtered)

# %%
w = pipeline.figure_window(ctx, "pitch", last=True)
if w is not None and "ang_acc_filtered" in filtered:
    sel = filtered.sel(time=slice(w["start"] - 30.0, w["stop"] + 30.0))
    fig = plots.fig4_angular_acceleration(sel["time"].values, filters.detrend(sel["ang_acc"].values, "linear"),
                                          sel["ang_acc_filtered"].values, simulated=ctx.simulated,
                                          label=f"{event_id}, {w['kind']}")
    png, _ = ctx.save_figure(fig, "fig4")
    display(Image(filename=str(png), width=760))   # the saved PNG: not drawn a second time
else:
    ctx.placeholder_figure("fig4", f"no pitch window to draw (status {state.status})")
