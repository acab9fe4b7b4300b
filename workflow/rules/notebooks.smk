# Per-event papermill notebooks. The rule passes every path a notebook reads or writes as a
# parameter, and its config as JSON; the executed copy of the notebook is the rule's log. A
# per-event failure is recorded as data (status and reason in the event's outputs), so the
# aggregate marks the event and still runs.

EV = RES / "events" / "{eid}"


rule nb_filter:
    input:
        notebook=str(NB / "01_filter.ipynb"),
        inputs=str(EV / "inputs.json"),
        windows=str(EV / "windows.csv"),
        windows_status=str(EV / "windows.json"),
    output:
        filtered=str(EV / "filtered.nc"),
        figures=reported(event_figures("01_filter")),
    params:
        **step_params("nb_filter", NB / "01_filter.ipynb"),
        figdir=figures_dir,
    log:
        notebook=str(EV / "01_filter.ipynb"),
        stderr=str(RES / "logs" / "notebooks" / "{eid}_01_filter.log"),
    benchmark:
        str(RES / "benchmarks" / "01_filter" / "{eid}.tsv")
    conda:
        CONDA_ENV
    shell:
        papermill("01_filter.ipynb",
                  {"event_id": "{wildcards.eid}", "inputs_json": "{input.inputs:q}",
                   "windows_csv": "{input.windows:q}", "windows_json": "{input.windows_status:q}",
                   "filtered_nc": "{output.filtered:q}", "figures_dir": "{params.figdir:q}"},
                  raw=[("config_json", "{params.cfg:q}")])


rule nb_spectra:
    input:
        notebook=str(NB / "02_spectra.ipynb"),
        inputs=str(EV / "inputs.json"),
        windows=str(EV / "windows.csv"),
        filtered=str(EV / "filtered.nc"),
    output:
        spectra=str(EV / "spectra.nc"),
        figures=reported(event_figures("02_spectra")),
    params:
        **step_params("nb_spectra", NB / "02_spectra.ipynb"),
        figdir=figures_dir,
    log:
        notebook=str(EV / "02_spectra.ipynb"),
        stderr=str(RES / "logs" / "notebooks" / "{eid}_02_spectra.log"),
    benchmark:
        str(RES / "benchmarks" / "02_spectra" / "{eid}.tsv")
    conda:
        CONDA_ENV
    shell:
        papermill("02_spectra.ipynb",
                  {"event_id": "{wildcards.eid}", "inputs_json": "{input.inputs:q}",
                   "windows_csv": "{input.windows:q}", "filtered_nc": "{input.filtered:q}",
                   "spectra_nc": "{output.spectra:q}", "figures_dir": "{params.figdir:q}"},
                  raw=[("config_json", "{params.cfg:q}")])


rule nb_estimate:
    input:
        notebook=str(NB / "03_estimate.ipynb"),
        inputs=str(EV / "inputs.json"),
        windows=str(EV / "windows.csv"),
        filtered=str(EV / "filtered.nc"),
        spectra=str(EV / "spectra.nc"),
    output:
        estimate=str(EV / "estimate.json"),
        figures=reported(event_figures("03_estimate")),
    params:
        **step_params("nb_estimate", NB / "03_estimate.ipynb"),
        figdir=figures_dir,
    log:
        notebook=str(EV / "03_estimate.ipynb"),
        stderr=str(RES / "logs" / "notebooks" / "{eid}_03_estimate.log"),
    benchmark:
        str(RES / "benchmarks" / "03_estimate" / "{eid}.tsv")
    conda:
        CONDA_ENV
    shell:
        papermill("03_estimate.ipynb",
                  {"event_id": "{wildcards.eid}", "inputs_json": "{input.inputs:q}",
                   "windows_csv": "{input.windows:q}", "filtered_nc": "{input.filtered:q}",
                   "spectra_nc": "{input.spectra:q}", "estimate_json": "{output.estimate:q}",
                   "figures_dir": "{params.figdir:q}"},
                  raw=[("config_json", "{params.cfg:q}")])
