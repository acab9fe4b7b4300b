# One event: the papermill notebooks 01_filter (which reads the event's ACC1A once, finds its
# sub-manoeuvre windows and filters it), 02_spectra and 03_estimate, all in one Jupyter kernel
# (cmoffset.steps.chain: the kernel's start-up and the imports are paid once per event, not three
# times; it is reset between the steps). Each step still gets exactly its own config (STEP_CONFIG)
# and parameters, and records its own provenance; the rule tracks all three, so an edit of any of
# them reruns the event's chain.
# Every path a notebook reads or writes is a parameter; the executed copies of the notebooks are
# the rule's logs. A per-event failure is recorded as data (status and reason in the event's
# outputs), so the aggregate marks the event and still runs.

EV = RES / "events" / "{eid}"


rule event:
    input:
        notebooks=[str(NB / f"{nb}.ipynb") for _, nb in EVENT_STEPS if nb],
        index=str(RES / "events" / "index.csv"),
        inputs=str(EV / "inputs.json"),
    output:
        windows=reported(str(EV / "windows.csv")),
        windows_status=str(EV / "windows.json"),
        filtered=str(EV / "filtered.nc"),
        spectra=str(EV / "spectra.nc"),
        estimate=str(EV / "estimate.json"),
        figures=reported(event_figures("01_filter") + event_figures("02_spectra") + event_figures("03_estimate")),
    params:
        **event_step_params(),
        figdir=figures_dir,
    log:
        filter=str(EV / "01_filter.ipynb"),
        spectra=str(EV / "02_spectra.ipynb"),
        estimate=str(EV / "03_estimate.ipynb"),
        filter_stderr=str(RES / "logs" / "notebooks" / "{eid}_01_filter.log"),
        spectra_stderr=str(RES / "logs" / "notebooks" / "{eid}_02_spectra.log"),
        estimate_stderr=str(RES / "logs" / "notebooks" / "{eid}_03_estimate.log"),
        chain=str(RES / "logs" / "event" / "{eid}.log"),
    benchmark:
        str(RES / "benchmarks" / "event" / "{eid}.tsv")
    conda:
        CONDA_ENV
    shell:
        kernel_chain(
            notebook_step("01_filter.ipynb", "{log.filter:q}", "{log.filter_stderr:q}",
                          {"event_id": "{wildcards.eid}", "index_csv": "{input.index:q}", "inputs_json": "{input.inputs:q}",
                           "windows_csv": "{output.windows:q}", "windows_json": "{output.windows_status:q}",
                           "filtered_nc": "{output.filtered:q}", "figures_dir": "{params.figdir:q}"},
                          raw=[("config_json", "{params.cfg_nb_filter:q}")]),
            notebook_step("02_spectra.ipynb", "{log.spectra:q}", "{log.spectra_stderr:q}",
                          {"event_id": "{wildcards.eid}", "inputs_json": "{input.inputs:q}",
                           "windows_csv": "{output.windows:q}", "filtered_nc": "{output.filtered:q}",
                           "spectra_nc": "{output.spectra:q}", "figures_dir": "{params.figdir:q}"},
                          raw=[("config_json", "{params.cfg_nb_spectra:q}")]),
            notebook_step("03_estimate.ipynb", "{log.estimate:q}", "{log.estimate_stderr:q}",
                          {"event_id": "{wildcards.eid}", "inputs_json": "{input.inputs:q}",
                           "windows_csv": "{output.windows:q}", "windows_json": "{output.windows_status:q}",
                           "filtered_nc": "{output.filtered:q}",
                           "spectra_nc": "{output.spectra:q}", "estimate_json": "{output.estimate:q}",
                           "figures_dir": "{params.figdir:q}"},
                          raw=[("config_json", "{params.cfg_nb_estimate:q}")]),
            log="{log.chain:q}")
