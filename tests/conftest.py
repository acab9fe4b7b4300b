"""Shared pytest settings. Module-specific fixtures live beside their tests."""

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """One simulated event end to end (the smoke configuration), shared read-only by the tests."""
    from workflow_util import snakemake

    work = tmp_path_factory.mktemp("smoke")
    snakemake(work)
    return work


@pytest.fixture(scope="session")
def real_dir():
    """The real GRACE-FO Level-1 fragments: ``$CMOFFSET_SHARED/real``, else ``<repo>/../shared/real``.

    CI has ``../shared`` beside the checkout; a git worktree elsewhere sets ``CMOFFSET_SHARED``.
    The tests that need the files are skipped only when the directory is truly absent.
    """
    shared = os.environ.get("CMOFFSET_SHARED")
    base = Path(shared) if shared else Path(__file__).resolve().parents[1].parent / "shared"
    real = base / "real"
    if not real.is_dir():
        pytest.skip(f"the real GRACE-FO fragments are not at {real} (set CMOFFSET_SHARED)")
    return real
