# Configuration validation, paths, provenance params and input functions shared by every rule.
#
# Parsing this file writes nothing (a dry run leaves results/ and data/ untouched). Each rule
# declares in `params:` exactly the config it reads (cmoffset.steps.provenance.STEP_CONFIG, as values)
# and the digest of the library code it runs, and hands that same config to its step as JSON:
# a config or library edit reruns exactly the jobs that depend on it.
import json
import os
import shlex
import sys
from pathlib import Path

import pandas as pd

from snakemake_interface_executor_plugins.settings import DeploymentMethod

from cmoffset.steps import provenance as prov
from cmoffset.config import validate_config

REPO = Path(workflow.basedir)
config.update(validate_config(config))
# the code version every step records, computed once here and handed to the steps (environment)
prov.export_code_version()
# Repository-relative defaults (trims tables) also work when snakemake runs with --directory.
for _sat, _path in config["trims_files"].items():
    if not Path(_path).is_absolute() and not Path(_path).exists():
        config["trims_files"][_sat] = str(REPO / _path)
#: the trims table of every configured satellite (input of the simulated mission and the aggregate)
TRIMS = {s: config["trims_files"][s] for s in config["satellites"]}

RES = Path(config["results"])
DATA = Path(config["data_root"])
SYN = DATA / "synthetic"
# The interpreter of a rule's shell command: this Snakemake's own, or under `--sdm conda` the
# rule's environment (workflow/envs/cmoffset.yaml, the pinned dependencies) with the package from
# this checkout's src/.
if DeploymentMethod.CONDA in workflow.deployment_settings.deployment_method:
    PY = f"env PYTHONPATH={shlex.quote(str(REPO / 'src'))} python"
else:
    PY = shlex.quote(sys.executable)
#: the conda environment of every shell rule (used with --sdm conda), relative to workflow/rules/
CONDA_ENV = "../envs/cmoffset.yaml"
NB = REPO / "notebooks"
FIGS = ["fig2", "fig3", "fig4", "fig5", "fig6", "fig7"]
#: per-event figures, by the notebook that draws them
NB_FIGS = {"01_filter": ["fig3", "fig4"], "02_spectra": ["fig2"], "03_estimate": ["fig5"]}


class Untracked:
    """A param Snakemake does not track (it is no builtin type, so it is not serialised into the
    job's metadata): operational keys (retries, progress bars, workers) that cannot change a
    result. It formats as its JSON."""

    def __init__(self, value):
        self.value = value

    def __str__(self):
        return prov.canonical_json(self.value)


def step_params(step, notebook=None):
    """params of a rule: its config subset (JSON) and the digest of the code it runs."""
    return {
        "cfg": prov.canonical_json(prov.step_config(config, step)),
        "code": prov.step_code_digest(step, notebook),
        "ops": Untracked(prov.operational_config(config, step)),
    }


def cli(step, args):
    """Shell command of a `python -m cmoffset.steps.cli` step; its log goes to {log}."""
    return (f"{PY} -m cmoffset.steps.cli {step} --config-json {{params.cfg:q}} --ops-json {{params.ops:q}} "
            f"--log {{log:q}} {args}")


def mission_marker():
    """The simulated mission must exist before anything reads its files."""
    return [str(SYN / "truth.json")] if config["source"] == "synthetic" else []


def document_path(key, name):
    """A mission document (config key soe or sce): the source's own copy, the configured file,
    or the run's download of it (results/inputs/<name>)."""
    spec = str(config.get(key, "auto"))
    if spec == "auto":
        if config["source"] == "synthetic":
            return str(SYN / name)
        if config["source"] == "local":
            return str(Path(config["local_root"]) / name)
    elif "://" not in spec:
        return spec
    return str(RES / "inputs" / name)


def soe_path():
    """The SOE (its MTEA records check the trims): the source's own copy, or the run's download of it."""
    return document_path("soe", "TN-01_SOE.txt")


def sce_path():
    """The SCE the events and the trims come from: the source's own copy, or the run's download of it."""
    return document_path("sce", "TN-01a_SCE.txt")


def jpl_path():
    """The jpl_file (JPL's CoM values) the comparison uses, or None: ``auto`` is the simulated mission's
    table with source synthetic and none otherwise (GRACE-FO's archive publishes no such values)."""
    spec = config.get("jpl_file", "auto")
    if spec in (None, "", "none", "null"):
        return None
    if spec == "auto":
        return str(SYN / "jpl_reference.csv") if config["source"] == "synthetic" else None
    return spec if Path(spec).is_absolute() or Path(spec).exists() else str(REPO / spec)


def event_ids(wildcards=None):
    """Event ids from the events checkpoint (re-evaluated once it has run)."""
    index = checkpoints.events.get().output.index
    return list(pd.read_csv(index)["event_id"])


def per_event(pattern):
    def _inputs(wildcards):
        return [str(RES / "events" / eid / pattern) for eid in event_ids()]
    return _inputs


def figure_event():
    """The event whose figures become the paper's Fig. 2-5 (config figure_event, else the first)."""
    ids = event_ids()
    return config.get("figure_event") if config.get("figure_event") in ids else ids[0]


def figure_event_figures(wildcards):
    eid = figure_event()
    return [str(RES / "events" / eid / "figures" / f"{f}.{ext}")
            for f in ("fig2", "fig3", "fig4", "fig5") for ext in ("png", "pdf")]


def event_figures(notebook):
    return [str(RES / "events" / "{eid}" / "figures" / f"{f}.{ext}") for f in NB_FIGS[notebook]
            for ext in ("png", "pdf")]


def figures_dir(wildcards, output):
    """A notebook's figures folder (its `figures_dir` parameter): that of its declared figures."""
    return str(Path(output.figures[0]).parent)


#: the event's steps, in order: (provenance step, notebook or None for the windows CLI step)
EVENT_STEPS = [("nb_filter", "01_filter"), ("nb_spectra", "02_spectra"), ("nb_estimate", "03_estimate")]


def event_step_params():
    """params of the event rule: each step's config (cfg_<step>) and code digest (code_<step>)."""
    params = {}
    for step, nb in EVENT_STEPS:
        p = step_params(step, NB / f"{nb}.ipynb" if nb else None)
        params[f"cfg_{step}"], params[f"code_{step}"] = p["cfg"], p["code"]
    return params


def papermill_parameters(params, raw=()):
    """papermill's options: ``-p name value`` for each of ``params`` (every path a notebook reads
    or writes), ``-r name value`` for each raw string of ``raw`` (not parsed: the config JSON)."""
    return " ".join([f"-p {k} {v}" for k, v in params.items()] + [f"-r {k} {v}" for k, v in raw])


def notebook_step(notebook, executed, stderr, params, raw=()):
    """A `notebook` step of :func:`kernel_chain`: the notebook, its executed copy, its log and its
    parameters (:func:`papermill_parameters`; -p values stay strings)."""
    return f"notebook {shlex.quote(str(NB / notebook))} {executed} {stderr} {papermill_parameters(params, raw)}"


def kernel_chain(*steps, log):
    """Shell command: ``steps`` in one Jupyter kernel, in order (cmoffset.steps.chain; its own
    log goes to ``log``)."""
    return f"{PY} -m cmoffset.steps.chain " + " :: ".join(steps) + f" > {log} 2>&1"


def _aggregate_in_run():
    """Whether this run's DAG holds the aggregate (its results are then the run's verdict)."""
    try:
        return any(job.rule.name == "aggregate" for job in workflow.dag.jobs)
    except AttributeError:
        return True


def print_verdict(log, final):
    """onsuccess/onerror: the run's verdict on the terminal and in Snakemake's log
    (cmoffset.steps.verdict): events found, with data, solved, failed (first reason of each),
    the missing days, where the report is. Returns it (``why_failed``: why the run fails)."""
    from cmoffset.steps.verdict import run_verdict

    logs = [log] if isinstance(log, str) else list(log or [])
    source = config["source"] + (f" {config['local_root']}" if config["source"] == "local" else "")
    verdict = run_verdict(RES, config.get("start"), config.get("end"), final=final,
                          log_file=logs[0] if logs else None, source=source)
    text = "\n".join(verdict.lines) + "\n"
    print(text, end="", file=sys.stderr, flush=True)
    for path in logs[:1]:
        try:
            with open(path, "a") as fh:
                fh.write(text)
        except OSError:
            pass
    return verdict


def watch_offline(log):
    """onstart: the run's offline record beside Snakemake's log (cmoffset.sources.offline: a step
    that cannot reach the host records it there and prints nothing), and a filter on Snakemake's
    terminal handler that, once a step has recorded one, leaves Snakemake's reports of the failed
    jobs (RuleException, CalledProcessError, the restarts) to the log file alone."""
    import logging as _logging
    from snakemake.logging import logger as _smk_logger
    from cmoffset.sources.offline import OFFLINE_MARKER_ENV

    logs = [log] if isinstance(log, str) else list(log or [])
    marker = Path(f"{logs[0]}.offline") if logs else RES / "logs" / f"offline.{os.getpid()}.jsonl"
    marker.unlink(missing_ok=True)
    os.environ[OFFLINE_MARKER_ENV] = str(marker.resolve())

    class _TerminalQuietOffline(_logging.Filter):
        def filter(self, record):
            return not marker.is_file()

    for handler in _smk_logger.handlers:
        if getattr(handler, "name", "") == "DefaultStreamHandler":
            handler.addFilter(_TerminalQuietOffline())


def print_offline(log):
    """onerror: the run's one offline line (host, documents, the way out), when a step recorded one.
    Returns whether it did."""
    from cmoffset.sources.offline import offline_line, offline_marker, recorded_offline

    entries = recorded_offline(offline_marker())
    if not entries:
        return False
    logs = [log] if isinstance(log, str) else list(log or [])
    line = offline_line(entries, logs[0] if logs else None)
    print(line, file=sys.stderr, flush=True)
    for path in logs[:1]:
        try:
            with open(path, "a") as fh:
                print(line, file=fh)
        except OSError:
            pass
    return True


onstart:
    watch_offline(log)

onsuccess:
    # a run that reached the aggregate and solved no event fails, saying why (its last line)
    if print_verdict(log, final=_aggregate_in_run()).why_failed:
        sys.exit(1)

onerror:
    # offline: one line for the whole run; else what is known of the events, when the run got
    # as far as reading them
    if not print_offline(log) and (RES / "events" / "index.csv").is_file():
        print_verdict(log, final=False)
