"""The workflow's steps: what ties the library to the Snakemake workflow (the folder ``workflow/``,
which this package is named apart from) and its notebooks: the command-line steps
(:mod:`.cli`), the config each step may read and the code digests that make a step rerun
(:mod:`.provenance`), the per-event notebook glue (:mod:`.pipeline`), the mission's result
files and notes (:mod:`.mission_results`), figures (:mod:`.plots`) and the HTML report
(:mod:`.report`), the run's plan (:mod:`.plan`) and verdict (:mod:`.verdict`), one kernel per
event (:mod:`.chain`).

Layer: the top. Nothing in the library below it imports it; the top-level call
:func:`cmoffset.estimate_event` reuses its provenance record (:func:`.provenance.code_version`)."""
