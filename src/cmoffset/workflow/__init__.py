"""What ties the library to the Snakemake workflow and its notebooks: the command-line steps
(:mod:`.cli`), the config each step may read and the code digests that make a step rerun
(:mod:`.provenance`), the per-event notebook glue (:mod:`.pipeline`), the mission's result
files and notes (:mod:`.mission_results`), figures (:mod:`.plots`) and the HTML report
(:mod:`.report`).

Layer: the top. Nothing in the library below it imports it; the top-level call
:func:`cmoffset.estimate_event` reuses its provenance record (:func:`.provenance.code_version`)."""
