"""`cmoffset.steps.chain`: steps in one kernel, each notebook seeing nothing of the one before.

Two tiny notebooks share a kernel: the second finds none of the first's variables, counts its
cells from 1, sees the first's "once" warning again, and its parameters are its own; a failing
step stops the chain with exit status 1, the executed copy and the log of the failing notebook
written, and no later step run.
"""

from __future__ import annotations

import json
import sys

import nbformat
import pytest

from cmoffset.steps import chain


def notebook(path, *cells, parameters="name = 'default'"):
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    param = nbformat.v4.new_code_cell(parameters)
    param.metadata["tags"] = ["parameters"]
    nb.cells = [param] + [nbformat.v4.new_code_cell(c) for c in cells]
    nbformat.write(nb, path)
    return str(path)


def outputs_text(path) -> str:
    nb = nbformat.read(path, as_version=4)
    return "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))


def test_notebooks_share_the_kernel_but_not_its_namespace(tmp_path):
    first = notebook(tmp_path / "first.ipynb",
                     "import warnings, logging\nimport xml.dom.minidom as kept\nsecret = 42\n"
                     "warnings.warn('shown in every notebook')\nlogging.getLogger().addHandler(logging.NullHandler())\n"
                     "print('first', name)")
    second = notebook(tmp_path / "second.ipynb",
                      "import sys, logging, warnings\n"
                      "print('secret' in globals(), 'kept' in globals(), 'xml.dom.minidom' in sys.modules)\n"
                      "print('handlers', len(logging.getLogger().handlers))\n"
                      "warnings.warn('shown in every notebook')\nprint('second', name)")
    rc = chain.main(["notebook", first, str(tmp_path / "out1.ipynb"), str(tmp_path / "1.log"), "-p", "name", "one",
                     "::", "notebook", second, str(tmp_path / "out2.ipynb"), str(tmp_path / "2.log"),
                     "-r", "name", "two"])
    assert rc == 0
    assert "first one" in outputs_text(tmp_path / "out1.ipynb")
    text = outputs_text(tmp_path / "out2.ipynb")
    assert "False False True" in text          # the namespace is gone, the imported module stays
    assert "handlers 0" in text                # the root logger's handlers removed
    assert "second two" in text
    assert "shown in every notebook" in text   # the warning registry forgotten
    nb2 = nbformat.read(tmp_path / "out2.ipynb", as_version=4)
    counts = [c.execution_count for c in nb2.cells if c.cell_type == "code"]
    assert counts == list(range(1, len(counts) + 1))
    assert "Executing notebook" in (tmp_path / "2.log").read_text()


def test_a_failing_notebook_stops_the_chain(tmp_path, capsys):
    bad = notebook(tmp_path / "bad.ipynb", "raise ValueError('the reason, in the log')")
    after = notebook(tmp_path / "after.ipynb", "print('ran')")
    rc = chain.main(["notebook", bad, str(tmp_path / "bad_out.ipynb"), str(tmp_path / "bad.log"), "::",
                     "notebook", after, str(tmp_path / "after_out.ipynb"), str(tmp_path / "after.log")])
    assert rc == 1
    assert "step 1 (notebook bad.ipynb) failed" in capsys.readouterr().err
    assert "the reason, in the log" in (tmp_path / "bad.log").read_text()
    executed = json.loads((tmp_path / "bad_out.ipynb").read_text())     # papermill's copy, error shown
    assert any(o.get("ename") == "ValueError" for c in executed["cells"] for o in c.get("outputs", []))
    assert not (tmp_path / "after_out.ipynb").exists()


def test_a_failing_cli_step_stops_the_chain(tmp_path, capsys):
    after = notebook(tmp_path / "after.ipynb", "print('ran')")
    log = tmp_path / "events.log"
    # the events step with an SCE that does not exist: cmoffset's error, exit status 1 of its main
    rc = chain.main(["cli", "events", "--sce", str(tmp_path / "missing_SCE.txt"), "--out", str(tmp_path / "i.csv"),
                     "--trims-out", str(tmp_path / "t.csv"), "--report", str(tmp_path / "r.json"),
                     "--log", str(log), "::",
                     "notebook", after, str(tmp_path / "after_out.ipynb"), str(tmp_path / "after.log")])
    assert rc == 1
    assert "step 1 (cli events) failed" in capsys.readouterr().err
    assert "missing_SCE.txt" in log.read_text()
    assert not (tmp_path / "after_out.ipynb").exists()


@pytest.mark.skipif(sys.platform != "linux", reason="process listing")
def test_the_kernel_is_shut_down_after_a_failure(tmp_path):
    import psutil

    bad = notebook(tmp_path / "bad.ipynb", "raise SystemExit(3)")
    before = {p.pid for p in psutil.Process().children(recursive=True)}
    assert chain.main(["notebook", bad, str(tmp_path / "o.ipynb"), str(tmp_path / "l.log")]) == 1
    left = [p for p in psutil.Process().children(recursive=True) if p.pid not in before and p.is_running()
            and p.status() != psutil.STATUS_ZOMBIE]
    assert not left, [p.cmdline() for p in left]


def test_a_kernel_that_does_not_start_is_a_clear_error(tmp_path):
    nb = notebook(tmp_path / "a.ipynb", "print('ran')")
    with pytest.raises(chain.ChainError, match="the Jupyter kernel 'no-such-kernel' did not start"):
        chain.run_steps(chain.parse_steps(["notebook", nb, str(tmp_path / "o.ipynb"), str(tmp_path / "l.log")]),
                        kernel_name="no-such-kernel")
    assert not (tmp_path / "o.ipynb").exists()
