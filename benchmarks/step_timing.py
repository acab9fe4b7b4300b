"""CPU seconds of every per-event step on one simulated event, and their ratio to a reference release.

The steps are those of the workflow, run as the rules run them (a fresh interpreter each; the
notebooks through papermill and a new kernel), in this order:

* ``fetch-event`` (``python -m cmoffset.steps.cli``), and ``windows`` in a release whose windows
  were a step of their own (this one's 01_filter finds them, from its one reading of ACC1A);
* ``01_filter``, ``02_spectra``, ``03_estimate`` (papermill, kernel included);
* ``event``: what the workflow's event rule runs, the three notebooks (and an earlier release's
  ``windows`` step) in one kernel (``cmoffset.steps.chain``); for a tree without it (an earlier
  release, whose workflow ran them as four jobs), the sum of those steps;
* ``kernel``: papermill on a one-cell notebook (``pass``): the start-up every notebook pays;
* ``imports``: papermill on a notebook that only imports what 01-03 import (kernel included);
* with ``--mission``: ``simulate``, the simulated mission of ``--mission-config`` (the demo's 25
  events by default).

CPU seconds are user + system of the step's process tree (``getrusage(RUSAGE_CHILDREN)``), so a
busy machine changes the wall time but hardly the count. Each step runs ``--repeat`` times; the
minimum is printed.

Against a reference release (a checkout of an earlier commit)::

    git worktree add --detach /tmp/ref <commit>
    .venv/bin/python benchmarks/step_timing.py --workdir /tmp/st --ref /tmp/ref
    git worktree remove /tmp/ref

The same event (``--workdir``'s simulated mission and events index) runs through both trees, each
writing its chain of outputs under ``<workdir>/step_timing/<tree>/``; the table prints each step's
CPU s on both and the ratio this/ref, so a regression shows as a number > 1. Without ``--ref`` only
this tree's column is printed. A release whose local runs forked their kernels from a kernel
server (``cmoffset/workflow/kernels.py``) is timed here with fresh kernels, as its cluster jobs ran;
what its server saved a local run per event is at most the ``imports`` row (a kernel's start-up
and the notebooks' imports), paid once per event by a chain.

``--workdir`` is made on first use by the one-event smoke workflow (``.test/config-smoke.yaml``,
over ``--overlay`` files, e.g. ``config/simulation_harsh.yaml`` for an 8-12 h event), with this
tree's code. ``--profile`` also writes a cProfile of every step (the notebooks' cells executed
in one interpreter, without kernel) and prints its top functions by own CPU time.

    .venv/bin/python benchmarks/step_timing.py --workdir /tmp/st [--ref /tmp/ref] [--profile] [--mission]
"""

from __future__ import annotations

import argparse
import json
import os
import pstats
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
NOTEBOOKS = ("01_filter", "02_spectra", "03_estimate")


def cpu_of(cmd, env, cwd) -> float:
    """User + system CPU seconds of ``cmd`` and its children (it must succeed)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"failed ({proc.returncode}): {' '.join(map(str, cmd))}\n{proc.stderr[-3000:]}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def tree_env(tree: Path) -> dict:
    """The environment of a step run with ``tree``'s library (src/ first on PYTHONPATH), as the
    workflow gives it: with the code version the run computes once at its start, where ``tree``'s
    workflow does that (``provenance.export_code_version``)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree / "src")
    env.pop("MPLBACKEND", None)      # as in the workflow: the kernels draw inline figures
    # as Snakemake sets them for a job of one thread (each per-event rule): BLAS and OpenMP
    # pools of one thread (a second one would spin, and count, on small matrices)
    for name in ("OMP_NUM_THREADS", "GOTO_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                 "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):
        env[name] = "1"
    code = (f"import os; from {steps_package(tree)} import provenance as p; p.export_code_version(); "
            "print(os.environ[p.CODE_VERSION_ENV])")
    handed = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if handed.returncode == 0:
        env["CMOFFSET_CODE_VERSION"] = handed.stdout.strip()
    return env


def make_workdir(workdir: Path, overlays) -> None:
    """The one-event smoke workflow in ``workdir`` (this tree's code)."""
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(HERE / "Snakefile"), "--directory",
           str(workdir), "--profile", str(HERE / "workflow" / "profiles" / "default"), "--configfile",
           str(HERE / ".test" / "config-smoke.yaml"), *map(str, overlays),
           "--config", "data_root=data", "results=results"]
    print("making", workdir, "(one-event smoke workflow) ...", flush=True)
    subprocess.run(cmd, check=True, env=tree_env(HERE), capture_output=True)


def tiny_notebook(path: Path, source: str) -> Path:
    """A one-cell notebook (nbformat 4) of ``source``."""
    nb = {"cells": [{"cell_type": "code", "execution_count": None, "id": "c0", "metadata": {},
                     "outputs": [], "source": source}],
          "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}},
          "nbformat": 4, "nbformat_minor": 5}
    path.write_text(json.dumps(nb))
    return path


def notebook_imports(tree: Path) -> str:
    """The import lines of the first code cells of 01-03 (what every kernel of a step imports)."""
    lines = []
    for name in NOTEBOOKS:
        nb = json.loads((tree / "notebooks" / f"{name}.ipynb").read_text())
        code = [c for c in nb["cells"] if c["cell_type"] == "code"]
        body = "".join(code[1]["source"]).splitlines()
        lines += [ln for ln in body if ln.startswith(("import ", "from "))]
    return "\n".join(dict.fromkeys(lines))


def run_config_file(workdir: Path, tree: Path | None = None) -> Path:
    """The workdir run's config (results/config.used.yaml) with its ``results`` key, as a file;
    for another ``tree``, that tree's config.yaml with the run's overlay."""
    import yaml

    cfg = yaml.safe_load((workdir / "results" / "config.used.yaml").read_text())
    if tree is not None and tree != HERE:
        # another release reads its own config.yaml (its schema may lack keys added since) with
        # this run's overlay: what its workflow would pass for the same run
        base = yaml.safe_load((tree / "config.yaml").read_text())
        over = yaml.safe_load((HERE / ".test" / "config-smoke.yaml").read_text())
        cfg = {**base, **over, "simulation": {**base.get("simulation", {}), **over.get("simulation", {})}}
    cfg.setdefault("results", "results")
    cfg.setdefault("data_root", "data")
    path = workdir / "step_timing" / f"config.{tree.name if tree is not None else HERE.name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


RULE_STEP = {"fetch-event": "fetch_event", "windows": "windows", "01_filter": "nb_filter",
             "02_spectra": "nb_spectra", "03_estimate": "nb_estimate"}


def steps_package(tree: Path) -> str:
    """The package of ``tree``'s workflow steps: ``cmoffset.steps``; ``cmoffset.workflow`` in a
    release before its rename, ``cmoffset`` in one before the layered layout (so ``--ref`` can
    time any)."""
    for name in ("steps", "workflow"):
        if (tree / "src" / "cmoffset" / name / "cli.py").is_file():
            return f"cmoffset.{name}"
    return "cmoffset"


def cli_module(tree: Path) -> str:
    """The command-line module of ``tree`` (:func:`steps_package`)."""
    return f"{steps_package(tree)}.cli"


def rule_configs(tree: Path, cfg_file: Path, cwd: Path) -> dict:
    """{step: the config JSON its rule passes} (``tree``'s ``provenance.step_config``), as in the workflow."""
    prov = steps_package(tree)
    code = (f"import json, sys; from cmoffset import config as c; from {prov} import provenance as p; "
            "cfg = c.load_config(sys.argv[1]); "
            "print(json.dumps({k: p.canonical_json(p.step_config(cfg, v)) for k, v in json.loads(sys.argv[2]).items() "
            "if v in p.STEP_CONFIG}))")
    out = subprocess.run([sys.executable, "-c", code, str(cfg_file), json.dumps(RULE_STEP)], env=tree_env(tree),
                         cwd=cwd, capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def has_windows_step(tree: Path) -> bool:
    """Whether ``tree``'s windows are a step of their own (``cli windows``), not found by 01_filter."""
    cli = tree / "src" / Path(*cli_module(tree).split(".")).with_suffix(".py")
    return not cli.is_file() or "def cmd_windows(" in cli.read_text()


#: every step any tree has, in the order they run
STEP_ORDER = ["fetch-event", "windows", *NOTEBOOKS, "event", "kernel", "imports", "simulate"]


def step_commands(tree: Path, workdir: Path, event: str, out: Path) -> dict:
    """{step: argv} of the per-event chain of ``tree``, writing under ``out``; each step gets its
    config as its rule passes it (``--config-json`` / papermill ``-r config_json``)."""
    res = workdir / "results"
    cfg = run_config_file(workdir, tree)
    rule_cfg = rule_configs(tree, cfg, workdir)
    cli = [sys.executable, "-m", cli_module(tree)]
    index = str(res / "events" / "index.csv")
    inputs, windows, status = str(out / "inputs.json"), str(out / "windows.csv"), str(out / "windows.json")
    filtered, spectra, figs = str(out / "filtered.nc"), str(out / "spectra.nc"), str(out / "figures")

    def pm(name, **params):
        cmd = [sys.executable, "-m", "papermill", "--kernel", "python3", "--no-progress-bar",
               str(tree / "notebooks" / f"{name}.ipynb"), str(out / f"{name}.ipynb")]
        for k, v in dict(event_id=event, inputs_json=inputs, windows_csv=windows, figures_dir=figs, **params).items():
            cmd += ["-p", k, v]
        return cmd + ["-r", "config_json", rule_cfg[name]]

    separate = has_windows_step(tree)
    steps = {
        "fetch-event": cli + ["fetch-event", "--config-json", rule_cfg["fetch-event"], "--index", index, "--event", event, "--out", inputs,
                              "--log", str(out / "fetch.log")],
        "windows": cli + ["windows", "--config-json", rule_cfg.get("windows", ""), "--index", index, "--event", event,
                          "--inputs", inputs, "--out", windows, "--status", status, "--log", str(out / "windows.log")],
        "01_filter": pm("01_filter", windows_json=status, filtered_nc=filtered,
                        **({} if separate else {"index_csv": index})),
        "02_spectra": pm("02_spectra", filtered_nc=filtered, spectra_nc=spectra),
        "03_estimate": pm("03_estimate", filtered_nc=filtered, spectra_nc=spectra,
                          estimate_json=str(out / "estimate.json")),
        "kernel": [sys.executable, "-m", "papermill", "--kernel", "python3", "--no-progress-bar",
                   str(tiny_notebook(out / "kernel.in.ipynb", "pass")), str(out / "kernel.out.ipynb")],
        "imports": [sys.executable, "-m", "papermill", "--kernel", "python3", "--no-progress-bar",
                    str(tiny_notebook(out / "imports.in.ipynb", notebook_imports(tree))),
                    str(out / "imports.out.ipynb")],
    }
    if not separate:
        del steps["windows"]
    if (tree / "src" / Path(*steps_package(tree).split(".")) / "chain.py").is_file():
        chain = ["cli", *steps["windows"][3:], "::"] if separate else []
        for name in NOTEBOOKS:
            pm_argv = steps[name]
            chain += ["notebook", pm_argv[6], pm_argv[7], str(out / f"{name}.log"), *pm_argv[8:], "::"]
        steps["event"] = [sys.executable, "-m", f"{steps_package(tree)}.chain", *chain[:-1]]
    return steps


def run_trees(trees, workdir: Path, event: str, repeat: int, mission_cfg) -> dict:
    """{tree: {step: min CPU s over ``repeat`` runs}}, the trees interleaved step by step (a
    change of the machine's load falls on both)."""
    cmds = {}
    for tree in trees:
        out = workdir / "step_timing" / tree.name
        out.mkdir(parents=True, exist_ok=True)
        cmds[tree] = step_commands(tree, workdir, event, out)
        if mission_cfg is not None:
            cmds[tree]["simulate"] = [sys.executable, "-m", cli_module(tree), "simulate", "--config", str(mission_cfg),
                                      "--out", str(out / "mission"), "--log", str(out / "simulate.log")]
    cpu = {tree: {} for tree in trees}
    for step in [s for s in STEP_ORDER if any(s in cmds[t] for t in trees)]:
        for _ in range(repeat):
            for tree in trees:
                if step not in cmds[tree]:         # an earlier release's four event jobs: summed below
                    continue
                t = cpu_of(cmds[tree][step], tree_env(tree), workdir)
                cpu[tree][step] = min(t, cpu[tree].get(step, t))
        for tree in trees:
            if step == "event" and step not in cpu[tree]:
                cpu[tree][step] = sum(cpu[tree][s] for s in ("windows", *NOTEBOOKS) if s in cpu[tree])
        print("  " + "  ".join(f"{tree.name}: {cpu[tree].get(step, float('nan')):6.2f}" for tree in trees)
              + f"  CPU s  {step}", flush=True)
    return cpu


def _exec_notebook(nb_path: str, params_json: str) -> None:
    """Execute a notebook's code cells in this interpreter, the parameters cell replaced."""
    params = json.loads(params_json)
    nb = json.loads(Path(nb_path).read_text())
    ns = {"display": lambda *a, **k: None, "__name__": "__main__"}
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        if "parameters" in cell["metadata"].get("tags", []):
            exec("".join(cell["source"]), ns)               # the defaults, then papermill's values
            exec("\n".join(f"{k} = {v!r}" for k, v in params.items()), ns)
            continue
        exec(compile("".join(cell["source"]), nb_path, "exec"), ns)


def profile_tree(tree: Path, workdir: Path, event: str, top: int) -> None:
    """cProfile of every step of ``tree``; prints the top functions by own time."""
    out = workdir / "step_timing" / f"{tree.name}.profile"
    out.mkdir(parents=True, exist_ok=True)
    chain = workdir / "step_timing" / tree.name
    env = tree_env(tree)
    cmds = step_commands(tree, workdir, event, chain)
    for step, cmd in cmds.items():
        if step in ("kernel", "imports"):
            continue
        prof = out / f"{step}.prof"
        if cmd[1] == "-m" and cmd[2].endswith(".cli"):
            argv = [sys.executable, "-m", "cProfile", "-o", str(prof), *cmd[1:]]
        else:
            params = _params_of(cmd)
            argv = [sys.executable, "-c",
                    "import cProfile, sys; sys.path.insert(0, sys.argv[1]); import step_timing as s; "
                    "cProfile.run('s._exec_notebook(sys.argv[2], sys.argv[3])', sys.argv[4])",
                    str(Path(__file__).parent), cmd[6], json.dumps(params), str(prof)]
        cpu_of(argv, env, workdir)
        stats = pstats.Stats(str(prof))
        print(f"\n### {tree.name} {step}: {stats.total_tt:.2f} s profiled; top {top} by own time")
        rows = sorted(stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
        for (file, line, func), (_cc, nc, tt, ct, _callers) in rows:
            where = "/".join(Path(file).parts[-2:]) if file != "~" else ""
            print(f"  {tt:7.2f} own {ct:7.2f} cum {nc:8d} calls  {func} ({where}:{line})")
        print(f"  -- top {top} cmoffset functions (and savefig / imports) by cumulative time")
        mine = [kv for kv in stats.stats.items()
                if "/cmoffset/" in kv[0][0] or kv[0][2] in ("savefig", "_find_and_load")]
        for (file, line, func), (_cc, nc, tt, ct, _callers) in sorted(mine, key=lambda kv: kv[1][3],
                                                                        reverse=True)[:top]:
            if func == "<module>":
                continue
            where = "/".join(Path(file).parts[-2:])
            print(f"  {ct:7.2f} cum {tt:7.2f} own {nc:8d} calls  {func} ({where}:{line})")


def _params_of(cmd) -> dict:
    """The ``-p name value`` and ``-r name value`` pairs of a papermill argv."""
    return {cmd[i + 1]: cmd[i + 2] for i, a in enumerate(cmd) if a in ("-p", "-r")}


def main(argv=None) -> int:
    """Print the per-step CPU seconds (and ratios to ``--ref``).

    Parameters
    ----------
    argv : list of str, optional
        Command line (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()) / "cmoffset-step-timing")
    ap.add_argument("--overlay", action="append", default=[], help="config overlay of the event (workdir creation)")
    ap.add_argument("--event", default=None, help="event id (default: the index's first)")
    ap.add_argument("--ref", type=Path, default=None, help="checkout of the reference release")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--mission", action="store_true", help="also time the simulated mission")
    ap.add_argument("--mission-config", type=Path, default=HERE / "config.yaml")
    ap.add_argument("--profile", action="store_true", help="cProfile every step, print the top functions")
    ap.add_argument("--profile-only", action="store_true", help="only the profiles (steps run once before)")
    ap.add_argument("--top", type=int, default=12)
    args = ap.parse_args(argv)

    workdir = args.workdir.resolve()
    if not (workdir / "results" / "events" / "index.csv").exists():
        make_workdir(workdir, args.overlay)
    import pandas as pd

    event = args.event or str(pd.read_csv(workdir / "results" / "events" / "index.csv")["event_id"].iloc[0])
    mission_cfg = args.mission_config.resolve() if args.mission else None
    trees = [HERE] + ([args.ref.resolve()] if args.ref else [])
    if len({t.name for t in trees}) < len(trees):
        raise SystemExit(f"--ref {args.ref}: name its directory differently from {HERE.name} (outputs go by name)")
    print(f"event {event} in {workdir}")
    if args.profile_only:
        for tree in trees:
            profile_tree(tree, workdir, event, args.top)
        return 0
    cpu = run_trees(trees, workdir, event, args.repeat, mission_cfg)
    steps = list(cpu[HERE])
    # what the workflow runs per event: the fetch and the event rule (its chain)
    def per_event(c):
        if "event" in c:
            return c["fetch-event"] + c["event"]
        return sum(c[s] for s in ("fetch-event", "windows", *NOTEBOOKS))

    head = f"{'step':<14s}{'this CPU s':>11s}"
    if args.ref:
        head += f"{'ref CPU s':>11s}{'this/ref':>10s}"
    print("\n" + head)
    for step in [*steps, "per event"]:
        this = per_event(cpu[HERE]) if step == "per event" else cpu[HERE][step]
        line = f"{step:<14s}{this:11.2f}"
        if args.ref:
            ref = per_event(cpu[trees[1]]) if step == "per event" else cpu[trees[1]].get(step, float("nan"))
            line += f"{ref:11.2f}{this / ref:10.2f}"
        print(line)
    if args.profile:
        for tree in trees:
            profile_tree(tree, workdir, event, args.top)
    return 0


if __name__ == "__main__":
    sys.exit(main())
