# Events from the SCE (a checkpoint: the per-event DAG depends on it), the trims it states, and
# sub-manoeuvre windows from the ACC1A angular accelerations.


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


rule windows:
    input:
        index=str(RES / "events" / "index.csv"),
        inputs=str(RES / "events" / "{eid}" / "inputs.json"),
    output:
        csv=reported(str(RES / "events" / "{eid}" / "windows.csv")),
        status=str(RES / "events" / "{eid}" / "windows.json"),
    params:
        **step_params("windows"),
    log:
        str(RES / "logs" / "windows" / "{eid}.log"),
    benchmark:
        str(RES / "benchmarks" / "windows" / "{eid}.tsv")
    conda:
        CONDA_ENV
    shell:
        cli("windows", "--index {input.index:q} --event {wildcards.eid} --inputs {input.inputs:q} "
            "--out {output.csv:q} --status {output.status:q}")
