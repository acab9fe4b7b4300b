# All events: CoM time series, comparisons (SCA1B, JPL), trims, figures, report, provenance.

AGGREGATE_OUTPUTS = (
    [str(RES / f) for f in ("events.csv", "cm_offsets.csv", "comparison.csv", "trims.csv", "report.html",
                            "provenance.json")]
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
        figures=figure_event_figures,
        soe=soe_path(),
        trims=config["trims_file"],
        truth=mission_marker(),
    output:
        AGGREGATE_OUTPUTS,
    params:
        **step_params("aggregate", NB / "04_aggregate.ipynb"),
        # the config digest of the whole run, recorded in provenance.json (not a file: a dry run
        # writes nothing; config.used.yaml is the used_config rule's output)
        run_digest=prov.digest(config),
    log:
        notebook=str(RES / "04_aggregate.ipynb"),
        stderr=str(RES / "logs" / "aggregate.log"),
    benchmark:
        str(RES / "benchmarks" / "aggregate.tsv")
    shell:
        papermill("04_aggregate.ipynb",
                  {"results_dir": shlex.quote(str(RES)), "source_results": shlex.quote(str(RES)),
                   "index_csv": "{input.index:q}",
                   "soe_path": "{input.soe:q}", "trims_csv": "{input.trims:q}",
                   "truth_json": shlex.quote(str(SYN / "truth.json")) if config["source"] == "synthetic" else "''",
},
                  raw=[("config_json", "{params.cfg:q}"), ("config_digest", "{params.run_digest}")])


rule used_config:
    # The validated, merged configuration of the run, for the record (and for notebooks run by
    # hand). No step reads it: each gets its own config from its rule.
    output:
        str(RES / "config.used.yaml"),
    params:
        full=prov.canonical_json(config),
    localrule: True
    run:
        import yaml

        from cmoffset.atomic import write_text_atomic

        write_text_atomic(output[0], yaml.safe_dump(json.loads(params.full), sort_keys=False))
