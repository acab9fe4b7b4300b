# Events from the SCE (a checkpoint: the per-event DAG depends on it) and the trims it states. Each
# event's sub-manoeuvre windows are found from its ACC1A by the event rule's first step (notebooks.smk).


checkpoint events:
    input:
        sce=sce_path(),
        soe=soe_path(),
        trims=list(TRIMS.values()),
        mission=mission_marker(),
    output:
        index=reported(str(RES / "events" / "index.csv")),
        trims=reported(str(RES / "events" / "trims_sce.csv")),
        report=str(RES / "events" / "sce.json"),
    params:
        **step_params("events"),
        trims=json.dumps(TRIMS),
    log:
        str(RES / "logs" / "events.log"),
    conda:
        CONDA_ENV
    shell:
        cli("events", "--sce {input.sce:q} --soe {input.soe:q} --trims {params.trims:q} --out {output.index:q} "
            "--trims-out {output.trims:q} --report {output.report:q}")

