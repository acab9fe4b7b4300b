# cmoffset: GRACE-FO centre-of-mass offset calibration from accelerometer data alone.
#
#   snakemake --profile workflow/profiles/default                      # real data (config.yaml)
#   snakemake --profile workflow/profiles/default --config source=synthetic   # simulated mission
#
# Stages (one .smk each): fetch (SOE, simulated mission, Level-1 archives) -> parse (events,
# sub-manoeuvre windows) -> notebooks (01_filter, 02_spectra, 03_estimate per event) ->
# aggregate (04_aggregate: comparisons, trims, figures, report, provenance).
# Every rule declares the config it reads and the code it runs in `params:`, so an edit of
# either reruns exactly the jobs that depend on it; a dry run writes nothing.
import os

from snakemake.utils import min_version

min_version("9.0")

configfile: os.path.join(workflow.basedir, "config.yaml")

# an event id: satellite, the UTC day its campaign starts, and _2, _3 ... for a second one that day
wildcard_constraints:
    eid=r"[CD]_\d{4}-\d{2}-\d{2}(_\d+)?",

# `snakemake --report report.zip`: this description, then every figure and table with its caption.
report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/fetch.smk"
include: "workflow/rules/parse.smk"
include: "workflow/rules/notebooks.smk"
include: "workflow/rules/aggregate.smk"


rule all:
    input:
        AGGREGATE_OUTPUTS,
        str(RES / "config.used.yaml"),
    default_target: True
