"""The package is layered, and its folders show the layers.

From the bottom: the base modules (errors, config, time, frames, file identities, atomic writes),
``io`` (every product reader, SOE, SCE, the JPL table), ``sources`` (where the files come from),
``estimator`` (the accelerometer-only solution of one event), ``attitude`` (the SCA1B side),
``event`` (one event, both solutions), ``mission`` (all events together), ``workflow`` (the
Snakemake and notebook glue). A module imports only from its own layer or below, never in a
cycle, lazy imports inside functions included. The simulator stands beside them on the base
modules and ``io`` alone: it must not share code with what it is the ground truth for.

This file holds the project's one import walker for tests (:func:`imports_of`)."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from testpaths import PKG

#: Layers from the bottom; a module's layer is its folder (or, at the top level, its name).
LAYERS = ["base", "io", "sources", "estimator", "attitude", "event", "mission", "workflow", "package"]
BASE = {"errors", "config", "timeutil", "frames", "jsonable", "atomic", "identity", "version"}
#: Inside the estimator, the equations' order: each imports only from those before it.
ESTIMATOR_ORDER = ["signal_model", "filters", "pulses", "kinematics", "noise", "lsq", "prepare", "solution"]


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_of(path: Path, mod: str | None = None, modules: set[str] | None = None) -> set[str]:
    """Every cmoffset module ``path`` (module ``mod``) imports, at module level or inside a
    function. ``from pkg import name`` is an edge to ``pkg.name`` when that is a module (one of
    ``modules``), else to ``pkg``; relative imports are resolved against ``mod``."""
    mod = mod or module_name(path)
    pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("cmoffset")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("cmoffset"):
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.add(sub if modules is None or sub in modules else target)
                if modules is None:
                    out.add(target)
    return out


def graph() -> dict[str, set[str]]:
    files = {module_name(p): p for p in PKG.rglob("*.py")}
    return {m: {t for t in imports_of(p, m, set(files)) if t in files and t != m} for m, p in files.items()}


def layer_of(module: str) -> str:
    """The layer of a dotted module name, from its folder."""
    parts = module.split(".")
    if len(parts) == 1 or parts[1] == "api":
        return "package"
    if parts[1] in BASE:
        return "base"
    if parts[1] == "simulate":
        return "simulate"
    assert parts[1] in LAYERS, f"{module}: in no layer (add its folder to LAYERS)"
    return parts[1]


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_the_walk_sees_function_level_and_relative_imports(tmp_path):
    assert "cmoffset.attitude.solution" in imports_of(PKG / "event.py")
    src = tmp_path / "x.py"
    src.write_text("def f():\n    from . import frames\n    from .io import read_acc1a\n"
                   "from ..frames import srf_to_af_vector\nimport cmoffset.estimator.windows\n")
    assert imports_of(src, "cmoffset.x") >= {"cmoffset.frames", "cmoffset.io", "cmoffset.estimator.windows"}
    assert "cmoffset.frames" in imports_of(src, "cmoffset.simulate.x")


def test_no_import_cycle():
    assert cycles(graph()) == []


def test_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_every_module_is_in_a_layer():
    assert {layer_of(m) for m in graph()} <= set(LAYERS) | {"simulate"}


def test_layers_import_only_downwards():
    rank = {name: i for i, name in enumerate(LAYERS)}
    upward = sorted((m, t) for m, deps in graph().items() for t in deps
                    if layer_of(m) != "simulate" and layer_of(t) != "simulate"
                    and rank[layer_of(t)] > rank[layer_of(m)])
    assert upward == [], "imports from a higher layer: " + ", ".join(f"{m} -> {t}" for m, t in upward)


def test_only_the_workflow_and_the_mission_read_the_simulator():
    # the simulated truth is read by the workflow (writing the demo mission) and by nothing that estimates
    readers = {m for m, deps in graph().items() if any(layer_of(t) == "simulate" for t in deps)
               and layer_of(m) != "simulate"}
    assert {layer_of(m) for m in readers} <= {"workflow"}, sorted(readers)


@pytest.mark.parametrize("lower", ESTIMATOR_ORDER)
def test_estimator_equations_import_only_downwards(lower):
    g = graph()
    rank = {f"cmoffset.estimator.{m}": i for i, m in enumerate(ESTIMATOR_ORDER)}
    me = f"cmoffset.estimator.{lower}"
    upward = {t for t in g[me] if t in rank and rank[t] > rank[me]}
    assert upward == set(), f"{me} imports {sorted(upward)} from a later equation"


def test_simulator_stands_on_the_base_and_io_alone():
    g = graph()
    for m, deps in g.items():
        if layer_of(m) == "simulate":
            bad = {t for t in deps if layer_of(t) not in ("base", "io", "simulate")}
            assert not bad, f"{m} imports {sorted(bad)}"
    # and what it imports at run time pulls none of them in either
    code = ("import sys, cmoffset.simulate.mission, cmoffset.simulate.event; "
            "print(sorted({m.split('.')[1] for m in sys.modules if m.startswith('cmoffset.') "
            "and m.split('.')[1] in ('estimator', 'attitude', 'event', 'mission', 'workflow', 'frames')}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
