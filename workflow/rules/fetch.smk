# Inputs: the simulated mission (source=synthetic), the SOE file, the Level-1 archives.
# Downloads run on the submitting machine (localrule): cluster compute nodes are often offline.


rule simulate_mission:
    input:
        trims=list(TRIMS.values()),
    output:
        l1a=directory(str(SYN / "Level-1A")),
        l1b=directory(str(SYN / "Level-1B")),
        soe=str(SYN / "TN-01_SOE.txt"),
        sce=str(SYN / "TN-01a_SCE.txt"),
        jpl=str(SYN / "jpl_reference.csv"),
        truth=str(SYN / "truth.json"),
    params:
        **step_params("simulate_mission"),
    log:
        str(RES / "logs" / "simulate_mission.log"),
    benchmark:
        str(RES / "benchmarks" / "simulate_mission.tsv")
    threads: 2
    conda:
        CONDA_ENV
    shell:
        cli("simulate", f"--out {shlex.quote(str(SYN))}")


if soe_path() == str(RES / "inputs" / "TN-01_SOE.txt"):

    rule fetch_soe:
        output:
            soe_path(),
        params:
            **step_params("fetch_soe"),
        log:
            str(RES / "logs" / "fetch_soe.log"),
        localrule: True
        retries: 1
        conda:
            CONDA_ENV
        shell:
            cli("fetch-soe", "--out {output:q}")


if sce_path() == str(RES / "inputs" / "TN-01a_SCE.txt"):

    rule fetch_sce:
        output:
            sce_path(),
        params:
            **step_params("fetch_sce"),
        log:
            str(RES / "logs" / "fetch_sce.log"),
        localrule: True
        retries: 1
        conda:
            CONDA_ENV
        shell:
            cli("fetch-sce", "--out {output:q}")


rule fetch_event:
    input:
        index=str(RES / "events" / "index.csv"),
        mission=mission_marker(),
    output:
        str(RES / "events" / "{eid}" / "inputs.json"),
    params:
        **step_params("fetch_event"),
    log:
        str(RES / "logs" / "fetch" / "{eid}.log"),
    benchmark:
        str(RES / "benchmarks" / "fetch" / "{eid}.tsv")
    resources:
        downloads=1,
    localrule: True
    conda:
        CONDA_ENV
    shell:
        cli("fetch-event", "--index {input.index:q} --event {wildcards.eid} --out {output:q}")
