"""Run one event's steps in one Jupyter kernel: 01_filter (which finds its windows), 02_spectra, 03_estimate.

Each notebook run by papermill in a kernel of its own pays the kernel's start-up and the imports of
numpy, xarray, scipy and matplotlib again: about 4.4 CPU s, more than the work of 02 and 03. Here
the steps share one kernel. Between two steps the kernel is reset (``%reset -f``: the user
namespace, ``In``/``Out`` and the execution count; the figures closed, the root logger's handlers
removed, the warning filters restored to those at start-up), so that a notebook sees nothing of
the one before it except the modules already imported: what it computes is what it computes in a
kernel of its own (``tests/workflow/test_notebooks.py`` holds the workflow's results against the
notebooks run one by one).

::

    python -m cmoffset.steps.chain \\
        notebook 01_filter.ipynb OUT.ipynb STDERR.log -p event_id C_2018-06-06 ... -r config_json '{...}' :: \\
        notebook 02_spectra.ipynb ...

A step is ``cli ARGS`` (``cmoffset.steps.cli`` with those arguments, run in the kernel) or
``notebook INPUT OUTPUT LOG [-p NAME VALUE]... [-r NAME VALUE]...`` (papermill's ``-p``/``-r``;
``-p`` values are strings here, as every per-event parameter is). Steps are separated by ``::``.
A failing step stops the chain (exit status 1); the executed copy of a failing notebook is
written, as papermill writes it, and its traceback goes to its log.
"""

from __future__ import annotations

import logging
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from cmoffset.errors import CmoffsetError

log = logging.getLogger(__name__)

SEPARATOR = "::"

#: what the kernel runs between two steps (see the module docstring)
RESET = """\
%reset -f
def _cmoffset_reset():
    import logging, warnings
    import matplotlib.pyplot as plt
    plt.close("all")
    root = logging.getLogger()
    for handler in list(root.handlers):
        root.removeHandler(handler)
        handler.close()
    root.setLevel(logging.WARNING)
    warnings.filters[:] = _CMOFFSET_WARNING_FILTERS
    warnings._filters_mutated()          # forget the "once" registries: warnings show again
    get_ipython().execution_count = 1    # the next notebook's cells count from 1
_cmoffset_reset()
del _cmoffset_reset
"""

#: what the kernel runs first: the warning filters to restore between steps
START = """\
import builtins, warnings
builtins._CMOFFSET_WARNING_FILTERS = list(warnings.filters)
del builtins, warnings
get_ipython().execution_count = 1
"""


class ChainError(CmoffsetError):
    """A malformed step list, or a step that failed."""


@dataclass
class CliStep:
    """``python -m cmoffset.steps.cli ARGS``, run in the kernel.

    Parameters
    ----------
    args : list of str
        The step's arguments, its name first (``windows --config-json ... --log ...``).
    """

    args: list[str]

    def describe(self) -> str:
        """``cli <step>``, for messages.

        Returns
        -------
        str
        """
        return f"cli {self.args[0] if self.args else ''}"

    def code(self) -> str:
        """The kernel code: the step's ``main``; an exception it raises is logged to the step's log
        (``--log``, set up by ``main``) and raised, a non-zero exit status raised as a failure.

        Returns
        -------
        str
            Python source for one cell.
        """
        return (f"import logging as _cmoffset_logging\n"
                f"from cmoffset.steps.cli import main as _cmoffset_main\n"
                f"try:\n"
                f"    _cmoffset_rc = _cmoffset_main({self.args!r})\n"
                f"except Exception:\n"
                f"    _cmoffset_logging.getLogger('cmoffset.steps.chain').exception('cmoffset {self.args[0]} failed')\n"
                f"    raise\n"
                f"if _cmoffset_rc != 0:\n"
                f"    raise RuntimeError('cmoffset {self.args[0]} failed (its log has the reason)')\n")


@dataclass
class NotebookStep:
    """A notebook run by papermill with these parameters.

    Parameters
    ----------
    notebook : str
        The notebook to run.
    output : str
        Its executed copy.
    log : str
        The kernel's stderr and papermill's log while it runs (and the traceback if it fails).
    parameters : dict
        papermill's parameters, injected after the ``parameters`` cell.
    """

    notebook: str
    output: str
    log: str
    parameters: dict = field(default_factory=dict)

    def describe(self) -> str:
        """``notebook <file name>``, for messages.

        Returns
        -------
        str
        """
        return f"notebook {Path(self.notebook).name}"


class _SharedKernelClients(logging.Filter):
    """papermill leaves the channels of its kernel client open when it does not own the kernel (it
    must not stop them: the kernel goes on); the client's zmq context then cannot be destroyed when
    it is collected, which traitlets reports as a warning. That is expected here and not logged."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Could not destroy zmq context")


def parse_steps(argv: list[str]) -> list[CliStep | NotebookStep]:
    """The steps of a command line (see the module docstring).

    Parameters
    ----------
    argv : list of str
        Steps separated by ``::``, each ``cli ARGS`` or ``notebook INPUT OUTPUT LOG [-p|-r NAME VALUE]...``.

    Returns
    -------
    list of CliStep or NotebookStep
        In the order given.

    Raises
    ------
    ChainError
        An empty step, an unknown kind, a notebook step without its three paths, or a parameter
        option other than ``-p``/``-r`` or without its name and value.
    """
    groups, current = [], []
    for token in argv:
        if token == SEPARATOR:
            groups.append(current)
            current = []
        else:
            current.append(token)
    groups.append(current)
    steps = []
    for n, group in enumerate(groups, 1):
        if not group:
            raise ChainError(f"step {n} is empty (two '{SEPARATOR}' in a row, or one at an end)")
        kind, rest = group[0], group[1:]
        if kind == "cli":
            if not rest:
                raise ChainError(f"step {n}: 'cli' needs the step's arguments")
            steps.append(CliStep(rest))
        elif kind == "notebook":
            if len(rest) < 3:
                raise ChainError(f"step {n}: 'notebook' needs INPUT OUTPUT LOG, got {rest}")
            steps.append(NotebookStep(*rest[:3], parameters=_parameters(rest[3:], n)))
        else:
            raise ChainError(f"step {n}: unknown kind {kind!r} (expected 'cli' or 'notebook')")
    return steps


def _parameters(tokens: list[str], n: int) -> dict:
    if len(tokens) % 3:
        raise ChainError(f"step {n}: parameters come as '-p NAME VALUE' or '-r NAME VALUE', got {tokens}")
    params = {}
    for i in range(0, len(tokens), 3):
        opt, name, value = tokens[i:i + 3]
        if opt not in ("-p", "-r"):
            raise ChainError(f"step {n}: unknown option {opt!r} (expected -p or -r)")
        params[name] = value
    return params


def _run_code(km, code: str, kernel_name: str) -> None:
    """Run ``code`` in the kernel of ``km`` (one cell, through nbclient); raise on an error."""
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(code)])
    client = NotebookClient(nb, km=km, kernel_name=kernel_name, timeout=None)
    try:
        client.execute()
    finally:
        if client.kc is not None:
            client.kc.stop_channels()


def _run_notebook(km, step: NotebookStep, kernel_name: str) -> None:
    import papermill

    Path(step.log).parent.mkdir(parents=True, exist_ok=True)
    with open(step.log, "w") as stderr:
        handler = logging.StreamHandler(stderr)
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        pm_log = logging.getLogger("papermill")
        pm_log.addHandler(handler)
        pm_log.setLevel(logging.INFO)
        try:
            # the executed copy is written when the notebook ends, or at the failing cell (not
            # after every cell: that is a write of the whole notebook, its figures included, per cell)
            papermill.execute_notebook(step.notebook, step.output, parameters=step.parameters,
                                       kernel_name=kernel_name, progress_bar=False,
                                       request_save_on_cell_execute=False, stderr_file=stderr, km=km)
        except Exception:
            stderr.write(traceback.format_exc())
            raise
        finally:
            pm_log.removeHandler(handler)


def _kernel(kernel_name: str):
    """A started Jupyter kernel, as papermill starts one (jupyter_client's kernel manager)."""
    from jupyter_client.manager import AsyncKernelManager
    from jupyter_core.utils import run_sync

    km = AsyncKernelManager(kernel_name=kernel_name)
    try:
        run_sync(km.start_kernel)()
    except Exception as exc:
        raise ChainError(f"the Jupyter kernel {kernel_name!r} did not start ({type(exc).__name__}: {exc}); "
                         "`make venv` installs the project's python3 kernel") from exc
    return km


def run_steps(steps: list[CliStep | NotebookStep], kernel_name: str = "python3") -> None:
    """Run ``steps`` in order in one kernel, reset between two of them.

    Parameters
    ----------
    steps : list of CliStep or NotebookStep
        From :func:`parse_steps`.
    kernel_name : str
        The Jupyter kernel (the project's ``python3``, installed by ``make venv``).

    Raises
    ------
    ChainError
        The kernel did not start, or a step failed (the chain stops there; the kernel is shut down).
    """
    from jupyter_core.utils import run_sync

    km = _kernel(kernel_name)
    try:
        _run_code(km, START, kernel_name)
        for i, step in enumerate(steps):
            if i:
                _run_code(km, RESET, kernel_name)
            log.info("step %d/%d: %s", i + 1, len(steps), step.describe())
            try:
                if isinstance(step, CliStep):
                    _run_code(km, step.code(), kernel_name)
                else:
                    _run_notebook(km, step, kernel_name)
            except Exception as exc:
                raise ChainError(f"step {i + 1} ({step.describe()}) failed: {str(exc).strip()[-2000:]}") from exc
    finally:
        run_sync(km.shutdown_kernel)(now=True)


def main(argv: list[str] | None = None) -> int:
    """``python -m cmoffset.steps.chain STEP :: STEP ...`` (see the module docstring).

    Parameters
    ----------
    argv : list of str, optional
        The steps (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 when every step ran, 1 when one failed or the steps do not parse (the reason on stderr).
    """
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("traitlets").addFilter(_SharedKernelClients())
    try:
        run_steps(parse_steps(sys.argv[1:] if argv is None else argv))
    except ChainError as exc:
        print(f"cmoffset chain: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
