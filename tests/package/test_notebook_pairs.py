"""Each notebook is stored twice: notebooks/NN_name.py (jupytext py:percent, the reviewed source)
and notebooks/NN_name.ipynb (what papermill runs, and what the rules' code digests read). The two
must hold the same cells, so that what is reviewed is what runs; the .ipynb is stored without
outputs. After editing the .py: `jupytext --sync notebooks/NN_name.py` (notebooks/jupytext.toml
pairs them)."""

from __future__ import annotations

import tomllib

import jupytext
import pytest

from testpaths import REPO_ROOT

NOTEBOOKS = REPO_ROOT / "notebooks"
NAMES = sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb"))


def test_every_notebook_has_its_py_percent_source_and_the_pairing_is_configured():
    assert NAMES == ["01_filter", "02_spectra", "03_estimate", "04_aggregate"], NAMES
    scripts = sorted(p.stem for p in NOTEBOOKS.glob("*.py"))
    assert scripts == NAMES, f"notebooks/*.py {scripts} and notebooks/*.ipynb {NAMES} differ"
    conf = tomllib.loads((NOTEBOOKS / "jupytext.toml").read_text())
    assert conf["formats"] == "ipynb,py:percent", conf


def _cells(nb) -> list[tuple[str, str, tuple]]:
    """(type, source, tags) of every cell: what runs and what papermill looks for."""
    return [(c.cell_type, c.source.strip("\n"), tuple(c.metadata.get("tags", ()))) for c in nb.cells]


@pytest.mark.parametrize("name", NAMES)
def test_ipynb_and_py_hold_the_same_cells(name):
    ipynb = jupytext.read(NOTEBOOKS / f"{name}.ipynb")
    py = jupytext.read(NOTEBOOKS / f"{name}.py", fmt="py:percent")
    a, b = _cells(ipynb), _cells(py)
    for i, (x, y) in enumerate(zip(a, b)):
        assert x == y, (f"{name}: cell {i} differs between the .ipynb and the .py "
                        f"(edit the .py, then `jupytext --sync notebooks/{name}.py`):\n"
                        f"--- ipynb ({x[0]}, tags {x[2]})\n{x[1]}\n--- py ({y[0]}, tags {y[2]})\n{y[1]}")
    assert len(a) == len(b), f"{name}: {len(a)} cells in the .ipynb, {len(b)} in the .py"
    assert sum(t == "code" for t, _, _ in a) > 3
    assert [tags for _, _, tags in a].count(("parameters",)) == 1, f"{name}: one cell tagged parameters (papermill)"


@pytest.mark.parametrize("name", NAMES)
def test_ipynb_is_stored_without_outputs(name):
    nb = jupytext.read(NOTEBOOKS / f"{name}.ipynb")
    run = [i for i, c in enumerate(nb.cells)
           if c.cell_type == "code" and (c.get("outputs") or c.get("execution_count") is not None)]
    assert not run, (f"{name}.ipynb: cells {run} hold outputs or execution counts "
                     "(clear them: `jupytext --sync` from the .py writes none)")
