"""The package is layered: no import cycle anywhere, imports inside functions included.

The estimator's layers (filters -> kinematics -> noise -> lsq -> prepare -> solution -> attitude ->
estimate) import only downwards; the simulator imports none of the estimator (issue 10 §6)."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "cmoffset"


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_of(path: Path, mod: str | None = None, modules: set[str] | None = None) -> set[str]:
    """Every cmoffset module ``path`` (module ``mod``) imports, at module level or inside a
    function. ``from pkg import name`` is an edge to ``pkg.name`` when that is a module (one of
    ``modules``), else to ``pkg``."""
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


def test_the_walk_sees_function_level_imports(tmp_path):
    p = PKG / "estimate.py"
    assert "cmoffset.attitude" in imports_of(p)
    # a lazy import inside a function is an edge too
    src = tmp_path / "x.py"
    src.write_text("def f():\n    from . import windows\n    from .io import read_acc1a\n")
    assert imports_of(src, "cmoffset.x") >= {"cmoffset.windows", "cmoffset.io"}


def test_no_import_cycle():
    assert cycles(graph()) == []


def test_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


ESTIMATOR = ["cmoffset.filters", "cmoffset.kinematics", "cmoffset.noise", "cmoffset.lsq", "cmoffset.prepare",
             "cmoffset.solution", "cmoffset.attitude", "cmoffset.estimate"]


@pytest.mark.parametrize("lower", ESTIMATOR)
def test_estimator_layers_import_only_downwards(lower):
    g = graph()
    rank = {m: i for i, m in enumerate(ESTIMATOR)}
    upward = {t for t in g[lower] if t in rank and rank[t] > rank[lower]}
    assert upward == set(), f"{lower} imports {sorted(upward)} from a higher layer"


def test_simulator_imports_none_of_the_estimator():
    g = graph()
    est = set(ESTIMATOR) | {"cmoffset.windows", "cmoffset.frames"}
    for m, deps in g.items():
        if m.startswith("cmoffset.simulate"):
            assert not (deps & est), f"{m} imports {sorted(deps & est)}"
