"""The package's import graph, stated as the layers it has and the edges allowed between them.

A module's layer is given by :data:`LAYER_OF` (the longest dotted prefix of its name listed
there); :data:`ALLOWED` says which other layers a layer may import. That table is the graph as it
is, read off the code (and :func:`test_every_allowed_edge_is_used` keeps it so), not a line:

- ``base`` (errors, config, time, frames, file identities, atomic writes, JSON, lazy exports, the version)
  imports nothing of the package; ``io`` (every product reader, SOE, SCE, the JPL table) only the base;
- ``sources`` (where the files come from) stands on ``base`` and ``io``;
- ``simulate`` stands beside everything on ``base`` and ``io`` alone: it must not share code with
  what it is the ground truth for;
- ``estimator`` (the accelerometer-only solution of one event) imports only ``base``;
- two branches stand on it: ``attitude`` (the SCA1B side) → ``event`` (one event, both solutions),
  and ``mission`` (all events together, which also reads ``io``) → ``steps`` (the workflow's Snakemake and
  notebook glue, which also reads ``sources`` and runs the simulator). ``mission`` and ``steps``
  import neither ``attitude`` nor ``event``;
- ``package`` (``cmoffset`` itself and :mod:`cmoffset.event.files`, the one call on files) sits on top of
  ``event`` and ``steps`` (its provenance record).

No cycle between modules either, lazy imports inside functions included, and inside the estimator
the equations' order (:data:`ESTIMATOR_ORDER`). Moving a module to another folder (e.g. ``event``
and ``api`` into a subpackage, as when ``cmoffset.workflow`` became ``cmoffset.steps``) needs only a change of
:data:`LAYER_OF`.

This file holds the project's one import walker for tests (:func:`imports_of`)."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from testpaths import PKG

#: The layer of each dotted module prefix; a module belongs to the longest prefix of its name here
#: (a new top-level module or folder is in none until it is added).
LAYER_OF = {
    "cmoffset": "package",
    "cmoffset.event.files": "package",
    **{f"cmoffset.{m}": "base" for m in
       ("errors", "config", "timeutil", "frames", "jsonable", "atomic", "identity", "lazy", "version")},
    "cmoffset.io": "io",
    "cmoffset.sources": "sources",
    "cmoffset.simulate": "simulate",
    "cmoffset.estimator": "estimator",
    "cmoffset.attitude": "attitude",
    "cmoffset.event": "event",
    "cmoffset.mission": "mission",
    "cmoffset.steps": "steps",
}

#: For each layer, the other layers its modules may import (at module level or inside a function).
ALLOWED = {
    "base": set(),
    "io": {"base"},
    "sources": {"base", "io"},
    "simulate": {"base", "io"},
    "estimator": {"base"},
    "attitude": {"base", "estimator"},
    "event": {"base", "estimator", "attitude"},
    "mission": {"base", "io", "estimator"},
    "steps": {"base", "io", "sources", "simulate", "estimator", "mission"},
    "package": {"base", "io", "estimator", "event", "steps"},
}

#: Base modules the simulator never loads, not even through another module: it has its own frames.
SIMULATOR_NEVER = {"cmoffset.frames"}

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


def layer_of(module: str, layer_of_prefix: dict[str, str] = LAYER_OF) -> str:
    """The layer of a dotted module name: that of the longest prefix in ``layer_of_prefix`` (the
    package ``cmoffset`` itself stands for its ``__init__`` alone, not as a prefix of everything)."""
    parts = module.split(".")
    for n in range(len(parts), 1, -1):
        layer = layer_of_prefix.get(".".join(parts[:n]))
        if layer is not None:
            return layer
    if module in layer_of_prefix:
        return layer_of_prefix[module]
    raise KeyError(f"{module}: in no layer (add it to LAYER_OF)")


def forbidden_edges(g: dict[str, set[str]], allowed: dict[str, set[str]] = ALLOWED,
                    layer_of_prefix: dict[str, str] = LAYER_OF) -> list[tuple[str, str]]:
    """The imports (module, imported module) of ``g`` between layers that ``allowed`` does not list."""
    return sorted((m, t) for m, deps in g.items() for t in deps
                  if (a := layer_of(m, layer_of_prefix)) != (b := layer_of(t, layer_of_prefix))
                  and b not in allowed[a])


def layer_edges(g: dict[str, set[str]], layer_of_prefix: dict[str, str] = LAYER_OF) -> dict[str, set[str]]:
    """The layers each layer's modules import in ``g`` (its own left out)."""
    out: dict[str, set[str]] = {}
    for m, deps in g.items():
        a = layer_of(m, layer_of_prefix)
        out.setdefault(a, set()).update(b for t in deps if (b := layer_of(t, layer_of_prefix)) != a)
    return out


def test_the_walk_sees_function_level_and_relative_imports(tmp_path):
    assert "cmoffset.attitude.solution" in imports_of(PKG / "event" / "datasets.py")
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
    assert {layer_of(m) for m in graph()} <= set(ALLOWED)
    assert set(LAYER_OF.values()) == set(ALLOWED)


def test_the_layers_form_no_cycle():
    assert all(deps <= set(ALLOWED) for deps in ALLOWED.values())
    assert cycles(ALLOWED) == [] and all(a not in deps for a, deps in ALLOWED.items())


def test_imports_follow_the_allowed_edges():
    bad = forbidden_edges(graph())
    assert bad == [], "imports between layers that ALLOWED does not list: " + ", ".join(
        f"{m} ({layer_of(m)}) -> {t} ({layer_of(t)})" for m, t in bad)


def test_every_allowed_edge_is_used():
    # the table states the graph as it is: an edge no module uses any more is taken out of it
    used = layer_edges(graph())
    unused = sorted((a, b) for a, deps in ALLOWED.items() for b in deps - used.get(a, set()))
    assert unused == [], f"ALLOWED lists layer edges no import uses: {unused}"


def test_the_checker_rejects_an_estimator_importing_sources():
    # a synthetic graph with one forbidden edge: the estimator (on base alone) importing sources,
    # which a linear order of layers (base, io, sources, estimator, ...) would have let pass
    g = {"cmoffset.estimator.prepare": {"cmoffset.config", "cmoffset.estimator.filters", "cmoffset.sources.cache"},
         "cmoffset.estimator.filters": {"cmoffset.config"},
         "cmoffset.sources.cache": {"cmoffset.io.header", "cmoffset.atomic"},
         "cmoffset.io.header": {"cmoffset.errors"}}
    assert forbidden_edges(g) == [("cmoffset.estimator.prepare", "cmoffset.sources.cache")]
    del g["cmoffset.estimator.prepare"]
    assert forbidden_edges(g) == []
    # and a module moved to another folder needs only its prefix in the mapping
    moved = {**LAYER_OF, "cmoffset.run": "event"}
    assert forbidden_edges({"cmoffset.run.event": {"cmoffset.attitude.solution"}}, layer_of_prefix=moved) == []
    assert forbidden_edges({"cmoffset.mission.aggregate": {"cmoffset.run.event"}}, layer_of_prefix=moved) == [
        ("cmoffset.mission.aggregate", "cmoffset.run.event")]


def test_layer_of_takes_the_longest_prefix():
    assert layer_of("cmoffset") == "package" and layer_of("cmoffset.event.files") == "package"
    assert layer_of("cmoffset.event") == "event" and layer_of("cmoffset.estimator.prepare") == "estimator"
    assert layer_of("cmoffset.frames") == "base"
    with pytest.raises(KeyError, match="in no layer"):
        layer_of("cmoffset.nowhere")


@pytest.mark.parametrize("lower", ESTIMATOR_ORDER)
def test_estimator_equations_import_only_downwards(lower):
    g = graph()
    rank = {f"cmoffset.estimator.{m}": i for i, m in enumerate(ESTIMATOR_ORDER)}
    me = f"cmoffset.estimator.{lower}"
    upward = {t for t in g[me] if t in rank and rank[t] > rank[me]}
    assert upward == set(), f"{me} imports {sorted(upward)} from a later equation"


def test_simulator_stands_on_the_base_and_io_alone():
    # statically: the table gives it base and io, and no other layer but the steps read it
    assert ALLOWED["simulate"] <= {"base", "io"}
    assert {a for a, deps in ALLOWED.items() if "simulate" in deps} <= {"steps"}
    g = graph()
    assert not {m for m, deps in g.items() if layer_of(m) == "simulate" and deps & SIMULATOR_NEVER}
    # and what it imports at run time pulls nothing else in either
    code = ("import sys, cmoffset.simulate.mission, cmoffset.simulate.event; "
            "print('\\n'.join(m for m in sys.modules if m.startswith('cmoffset.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = {m for m in out.split() if m in g}
    bad = sorted(m for m in loaded if m in SIMULATOR_NEVER
                 or layer_of(m) not in ALLOWED["simulate"] | {"simulate"})
    assert bad == [], f"importing the simulator loads {bad}"
