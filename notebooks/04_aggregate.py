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
# # 04 · Aggregate: per-satellite CoM offsets, comparisons, trims, Fig. 6–7, report
#
# All events together (paper §3.4), **per satellite**: GRACE-FO C and D never share an RMS, a trim
# jump, a time series or a figure panel. Each table is built in a cell below from the per-event
# results (`events/<id>/estimate.json`, `filtered.nc`, `windows.csv`), with small functions of
# `cmoffset.mission.aggregate`, `cmoffset.mission.calibration`, `cmoffset.mission.timeseries`, `cmoffset.steps.plots` and
# `cmoffset.steps.report`. Outputs: `cm_offsets.csv` (methods acc, acc_cal, sca1b, jpl),
# `comparison.csv` (acc−SCA1B and acc−JPL RMS per axis beside the paper's [9.6, 9.3, 7.9] and
# [7.4, 3.8, 4.7] µm, C only), `trims.csv`, `cm_timeseries.csv`, `events.csv`, figures 2–7,
# tables 1–2, `report.html`, `provenance.json`, and in the mission's own formats
# `vcm_records.txt` (SOE `VCM` lines) and `trim_advice.csv` (the trim-mass move that nulls d).
# Whether the results are simulated follows from the sources recorded in the events' inputs.
# GRACE-FO D's accelerometer degraded about a month after launch (paper §1.1): its events are
# solved, and flagged everywhere.

# %% tags=["parameters"]
# Parameters. The workflow passes every path this notebook reads or writes, and its config
# as JSON (exactly what the rule tracks). Run by hand ("Run all" from notebooks/ after
# `make demo`), the defaults read the demo's results and write only under scratch/.
config_json = ""
config_file = "../config.yaml"
source_results = "../results"                 # per-event results read (events/<id>/...)
index_csv = "../results/events/index.csv"
soe_path = "../data/synthetic/TN-01_SOE.txt"
sce_trims_csv = "../results/events/trims_sce.csv"      # the trims the SCE states (events step)
sce_report = "../results/events/sce.json"               # what the SCE gave, and the trims' cross-checks
jpl_csv = "../data/synthetic/jpl_reference.csv"          # the jpl_file; an empty string: none given
trims_csvs = '{"C": "../config/trims_gracefo_c.csv", "D": "../config/trims_gracefo_d.csv"}'  # per satellite (JSON)
truth_json = "../data/synthetic/truth.json"  # '' for real data
config_digest = ""
results_dir = "scratch/aggregate"            # where the tables, figures and report go

# %%
from pathlib import Path

import pandas as pd
from IPython.display import Image, display

from cmoffset.mission import aggregate as agg
from cmoffset.mission import calibration as mcal
from cmoffset.steps import mission_results as mr
from cmoffset.steps import plots, report
from cmoffset import timeutil
from cmoffset.mission import timeseries as mts
from cmoffset.atomic import write_json_atomic, write_text_atomic
from cmoffset.config import with_defaults
from cmoffset.steps.pipeline import notebook_config
from cmoffset.io.jpl import read_jpl_table
from cmoffset.io.soe import read_soe
from cmoffset.mission import trim_advice, vcm

cfg = notebook_config("aggregate", config_json, config_file)
res = Path(results_dir)
figs = res / "figures"
figs.mkdir(parents=True, exist_ok=True)
index = pd.read_csv(index_csv)
simulated = mr.single_source(mr.recorded_sources(index, source_results), index_csv)
satellites = agg.satellites_of(index)
jpl = read_jpl_table(jpl_csv) if jpl_csv else None
trims, trims_source = agg.run_trims(cfg, sce_trims_csv, trims_csvs, satellites)
references = mr.reference_notes(sce_report, jpl_csv, trims_source)
print(f"{len(index)} events of GRACE-FO {', '.join(satellites)}; simulated: {simulated}")
print("\n".join(references))
print({s: len(trims.get(s, [])) for s in satellites}, "trims per satellite")

# %% [markdown]
# ## Per-event offsets (`cm_offsets.csv`)
#
# Methods `acc` (ACC1A alone, eq. 5–10) and `sca1b` (attitude, eq. 6) from each event's
# `estimate.json`; `jpl`: the value of the user's `jpl_file` paired with the event (valid from within
# `events.jpl_max_age_d` of its end, no trim of the event's own satellite in between, before its
# next event). GRACE-FO's archive holds no JPL CoM values: without a table the jpl rows say
# `unavailable` and the JPL comparisons are left out.

# %%
cm = agg.cm_offsets_table(index, source_results, jpl, trims=trims,
                          jpl_max_age_d=cfg["events"]["jpl_max_age_d"])
cm.groupby(["satellite", "method", "status"]).size().rename("rows").to_frame()

# %% [markdown]
# ## Mission-level angular calibration (`acc_cal`) and the CoM time series
#
# Per satellite: the 3×3 angular calibration K of the ACC against SCA1B over all its events,
# weighed against the ACC scale budget `estimate.scale_factor_sigma` by their information
# (`mission.k_prior`; an axis the data put outside the budget kept as measured; the report says
# which), the ACC-only offsets solved again with it (method `acc_cal`, σ including K's), then the
# random-walk Kalman/RTS series of d(t) with jumps at the satellite's own trims
# (`cm_timeseries.csv`).

# %%
cm, mission_info = mcal.acc_cal_rows(index, source_results, cm, cfg)
series, series_info = mts.cm_timeseries_table(cm, trims, cfg, mcal.mission_config(cfg)["timeseries_method"])
for sat, info in mission_info.items():
    print(sat, "K (AF) =\n", info["calibration"]["K"].round(4))
    print(mcal.weighting_line(sat, info["calibration"]))
series_info

# %% [markdown]
# ## Comparisons (`comparison.csv`)
#
# RMS per satellite and SRF axis: acc−SCA1B, acc−JPL before `paper.jpl_before` (2021-10, as in the
# paper) and over all events, the same for `acc_cal`, and on simulated data against the truth.

# %%
truth = mr.load_truth(truth_json, simulated)
cm_all = pd.concat([cm, agg.truth_rows(index, truth)], ignore_index=True) if truth else cm
comparison = pd.concat([agg.comparison_table(cm_all, cfg, with_truth=truth is not None),
                        mcal.acc_cal_comparison(cm_all, cfg, with_truth=truth is not None)], ignore_index=True)
comparison.pivot_table(index=["satellite", "pair", "subset"], columns="axis", values="rms_um")

# %% [markdown]
# ## Trims (`trims.csv`, Table 2)
#
# Each satellite's commanded trims against the jump of its own estimates across them; with the
# calibrated solution, the ratio estimated/commanded as a scale check (1 + s_lin − s_ang).

# %%
trims_tab = agg.trims_table(cm, trims)
trims_check = {sat: mcal.trim_scale_check(agg.trims_table(cm[cm["satellite"] == sat], trims, method="acc_cal"))[1]
               for sat in satellites if ((cm["satellite"] == sat) & (cm["method"] == "acc_cal")).any()}
trims_tab

# %% [markdown]
# ## Events, Table 1, Table 2
#
# `events.csv` says per event what became of it; an event solved on a degraded accelerometer
# (GRACE-FO D from about a month after launch) has status `degraded` and the reason.

# %%
events = agg.events_table(index, source_results, cm)
t1 = agg.table1(cfg, agg.all_windows(index, source_results), index)
t2 = agg.table2({s: trims.get(s) for s in satellites})
events

# %%
for name, df in (("cm_offsets.csv", cm), ("comparison.csv", comparison), ("trims.csv", trims_tab),
                 ("events.csv", events), ("cm_timeseries.csv", series)):
    write_text_atomic(res / name, timeutil.with_time_scale(df, name).to_csv(index=False))
for name, df in (("table1.csv", t1), ("table2.csv", t2)):
    write_text_atomic(figs / name, timeutil.with_time_scale(df, name).to_csv(index=False))

# %% [markdown]
# ## In the mission's own formats: SOE `VCM` records and the trim that nulls d
#
# `vcm_records.txt`: one TN-01 SOE `VCM` line per event and ACC method (`acc`, `acc_cal`):
# `<gps_s>  GRACEC VCM 3  x y z  comment`, the event's epoch (GPS), d in metres (SRF), the 1σ in
# the comment; it reads back with `cmoffset.io.soe.read_soe`. `trim_advice.csv`: per satellite,
# the MTEA trim-mass move per axis (mm and MTE steps, with σ) that brings d at its last event to
# zero, beside the commanded and estimated jumps of every past trim; the µm-per-mm ratio κ is
# measured from the trims (their own mm, else the SOE's MTEA moves), its value and spread on every
# row.

# %%
soe_records = read_soe(soe_path).records if soe_path else None
n_vcm = vcm.write_vcm_records(res / "vcm_records.txt", cm)
advice = trim_advice.trim_advice_table(cm, trims, trims_tab, soe_records)
write_text_atomic(res / "trim_advice.csv", timeutil.with_time_scale(advice, "trim_advice.csv").to_csv(index=False))
print(f"{n_vcm} VCM records; kappa per satellite:",
      advice.drop_duplicates("satellite").set_index("satellite")[["um_per_mm", "sigma_um_per_mm", "ratio_from"]].to_dict("index"))
advice[advice["kind"] == "advice"]

# %% [markdown]
# ## Fig. 6: the CoM offset over the mission, one column per satellite
#
# Per-event offsets with 1σ and the smoothed d(t) with its 1σ band, the commanded trim steps
# taken out (d − Σ trims so far) so that the µm scatter shows; each satellite's trims dashed, their
# amounts above the data.

# %%
deg = mr.degraded_satellites(events)
methods = mr.fig6_methods(cm, truth)
fig, axs = plots.per_satellite_figure(satellites)
for j, sat in enumerate(satellites):
    plots.fig6_com_time_series(cm_all, trims.get(sat), simulated=simulated, satellite=sat, methods=methods,
                               series=series, axs=axs[:, j],
                               warning="DEGRADED ACCELEROMETER (paper §1.1)" if sat in deg else "")
plots.save_figure(fig, figs / "fig6")
display(Image(filename=str(figs / "fig6.png")))

# %% [markdown]
# ## Fig. 7: ACC1A, SCA1B and JPL over the whole span, one column per satellite
#
# The events after `paper.jpl_before` (2021-10, where the paper's comparison with JPL stops) are
# drawn on a grey background; the commanded trim steps are taken out, as in Fig. 6.

# %%
before = str(with_defaults(cfg, "paper")["jpl_before"])   # UTC date (schema default 2021-10-01)
fig, axs = plots.per_satellite_figure(satellites)
for j, sat in enumerate(satellites):
    plots.fig7_three_way_comparison(cm, before, simulated=simulated, satellite=sat, axs=axs[:, j], trims=trims.get(sat),
                                    warning="DEGRADED ACCELEROMETER (paper §1.1)" if sat in deg else "")
plots.save_figure(fig, figs / "fig7")
display(Image(filename=str(figs / "fig7.png")))

# %% [markdown]
# ## Fig. 2–5 (the figure event), provenance, report

# %%
shown = mr.figure_event(cfg, index)
mr.copy_event_figures(source_results, shown, figs)
summary = mr.summary_lines(cm, comparison, events) + mcal.calibration_summary_lines(mission_info, trims_check)
warnings = mr.degradation_warnings(events)
prov = mr.run_provenance(index, source_results, config_digest,
                         {"soe": soe_path, "sce_trims": sce_trims_csv, "sce_report": sce_report, "jpl_file": jpl_csv,
                          "trims": agg.trims_paths(trims_csvs), "truth": truth_json if simulated else ""})
write_json_atomic(res / "provenance.json", prov)
report.write_report(res / "report.html", figures_dir=figs,
                    tables={"comparison": comparison, "trims": trims_tab, "table2": t2, "table1": t1,
                            "cm_offsets": cm, "events": events, "trim_advice": advice},
                    simulated=simulated, notes=references + mr.missing_events_note(events), summary=summary, warnings=warnings,
                    provenance=prov, windows_missing=agg.windows_missing_table(index, source_results),
                    title=f"GRACE-FO {', '.join(satellites)} centre-of-mass offset from accelerometer data")
for line in warnings + summary:
    print(line)
