"""Shared pytest settings. Module-specific fixtures live beside their tests."""

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest
from testpaths import REPO_ROOT


#: Tests are grouped by layer: ``unit/<layer>/`` (the library, one folder per package layer),
#: ``package/`` (the package as a whole: layering, docstrings, packaging), ``workflow/`` (Snakemake
#: runs, dry runs and notebook kernels) and ``validation/`` (Monte Carlo accuracy, ``slow``).
#: Everything under ``workflow/``, and every test taking one of the fixtures that run the workflow
#: or a notebook kernel, is marked ``workflow`` and left out of ``make test-fast``; so are the
#: tests marked ``integration`` where they are defined (a fresh venv, a whole simulated event).
WORKFLOW_DIR = REPO_ROOT / "tests" / "workflow"
WORKFLOW_FIXTURES = {"smoke_run", "by_hand", "aggregated", "other_mirror"}


def pytest_collection_modifyitems(config, items):
    """Mark the workflow tests ``workflow`` (by folder, or by the fixtures they take)."""
    for item in items:
        if Path(str(item.path)).is_relative_to(WORKFLOW_DIR) or WORKFLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.workflow)


def shared_dir(tmp_path_factory, name: str, build) -> Path:
    """A directory made once per test session by ``build(path)``, also across pytest-xdist workers.

    Under xdist every worker is its own session; the first to ask builds the directory under the
    run's common temporary root while holding a file lock, the others wait for the lock and reuse
    it. A failed build is recorded beside it, so the others fail at once with the same message
    instead of building it again.

    Parameters
    ----------
    tmp_path_factory : pytest.TempPathFactory
        The session's factory.
    name : str
        Name of the directory under the common root.
    build : callable
        ``build(path)`` fills the (existing, empty) directory.

    Returns
    -------
    Path
        The built directory.
    """
    import fcntl

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent                          # shared by the workers of this run
    work, done, failed = base / name, base / f"{name}.done", base / f"{name}.failed"
    with open(base / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if failed.exists():
            raise AssertionError(f"shared {name} run failed in another worker:\n{failed.read_text()}")
        if not done.exists():
            work.mkdir(exist_ok=True)
            try:
                build(work)
            except BaseException as exc:
                failed.write_text(str(exc))
                raise
            done.touch()
    return work


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """One simulated event end to end (the smoke configuration), shared read-only by the tests
    (one run per test session, shared by the pytest-xdist workers)."""
    from workflow_util import snakemake

    return shared_dir(tmp_path_factory, "smoke", snakemake)


@pytest.fixture(scope="session")
def real_dir():
    """The real GRACE-FO Level-1 fragments: ``$CMOFFSET_SHARED/real``, else ``<repo>/../shared/real``.

    CI has ``../shared`` beside the checkout; a git worktree elsewhere sets ``CMOFFSET_SHARED``.
    The tests that need the files are skipped only when the directory is truly absent.
    """
    shared = os.environ.get("CMOFFSET_SHARED")
    base = Path(shared) if shared else REPO_ROOT.parent / "shared"
    real = base / "real"
    if not real.is_dir():
        pytest.skip(f"the real GRACE-FO fragments are not at {real} (set CMOFFSET_SHARED)")
    return real
