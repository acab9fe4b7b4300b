# Events from the SOE (a checkpoint: the per-event DAG depends on it) and sub-manoeuvre
# windows from the ACC1A angular accelerations.


checkpoint events:
    input:
        soe=soe_path(),
        mission=mission_marker(),
    output:
        index=reported(str(RES / "events" / "index.csv")),
    params:
        **step_params("events"),
    log:
        str(RES / "logs" / "events.log"),
    conda:
        CONDA_ENV
    shell:
        cli("events", "--soe {input.soe:q} --out {output.index:q}")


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
