# All events: CoM time series, comparisons (SCA1B, JPL), trims, figures, report, provenance.

AGGREGATE_OUTPUTS = (
    [str(RES / f) for f in ("events.csv", "cm_offsets.csv", "comparison.csv", "trims.csv", "report.html",
                            "provenance.json", "cm_timeseries.csv", "vcm_records.txt", "trim_advice.csv")]
    + [str(RES / "figures" / f"{f}.{ext}") for f in FIGS for ext in ("png", "pdf")]
    + [str(RES / "figures" / t) for t in ("table1.csv", "table2.csv")]
)


rule aggregate:
    input:
        notebook=str(NB / "04_aggregate.ipynb"),
        index=str(RES / "events" / "index.csv"),
        inputs=per_event("inputs.json"),
        windows=per_event("windows.csv"),
        estimates=per_event("estimate.json"),
        filtered=per_event("filtered.nc"),     # the mission-level calibration (acc_cal) reads them
        figures=figure_event_figures,
        soe=soe_path(),
        sce_trims=str(RES / "events" / "trims_sce.csv"),
        sce_report=str(RES / "events" / "sce.json"),
        jpl=[jpl_path()] if jpl_path() else [],
        trims=list(TRIMS.values()),
        truth=mission_marker(),
    output:
        reported(AGGREGATE_OUTPUTS),
    params:
        **step_params("aggregate", NB / "04_aggregate.ipynb"),
        # the digest of the run's result-determining config, recorded in provenance.json
        run_digest=prov.digest(prov.run_config(config)),
        # the trims table of each satellite, one notebook parameter (JSON)
        trims=json.dumps(TRIMS),
    log:
        notebook=str(RES / "04_aggregate.ipynb"),
        stderr=str(RES / "logs" / "aggregate.log"),
        chain=str(RES / "logs" / "aggregate.chain.log"),
    benchmark:
        str(RES / "benchmarks" / "aggregate.tsv")
    conda:
        CONDA_ENV
    shell:
        # one notebook step (cmoffset.steps.chain), in a kernel of its own
        kernel_chain(
            notebook_step("04_aggregate.ipynb", "{log.notebook:q}", "{log.stderr:q}",
                          {"results_dir": shlex.quote(str(RES)), "source_results": shlex.quote(str(RES)),
                           "index_csv": "{input.index:q}",
                           "soe_path": "{input.soe:q}",
                           "sce_trims_csv": "{input.sce_trims:q}",
                           "sce_report": "{input.sce_report:q}",
                           "jpl_csv": "{input.jpl:q}" if jpl_path() else "''",
                           "truth_json": shlex.quote(str(SYN / "truth.json")) if config["source"] == "synthetic" else "''"},
                          raw=[("config_json", "{params.cfg:q}"), ("trims_csvs", "{params.trims:q}"),
                               ("config_digest", "{params.run_digest}")]),
            log="{log.chain:q}")


rule used_config:
    # The configuration that determined the run's results (every key some step reads, validated
    # and merged; operational keys such as fetch.retries are not in it), for the record. No step
    # reads it: each gets its own config from its rule.
    output:
        str(RES / "config.used.yaml"),
    params:
        full=prov.canonical_json(prov.run_config(config)),
    log:
        str(RES / "logs" / "used_config.log"),
    localrule: True
    conda:
        CONDA_ENV
    shell:
        f"{PY} {shlex.quote(str(REPO / 'workflow' / 'scripts' / 'used_config.py'))} "
        "--config-json {params.full:q} --out {output:q} > {log:q} 2>&1"
