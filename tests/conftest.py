"""Shared pytest settings. Module-specific fixtures live beside their tests."""

import os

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
    """The real GRACE-FO Level-1 fragments: ``$CMOFFSET_SHARED/real``, else ``<repo>/../shared/real``
    (CI has ../shared beside the checkout); the test is skipped only when neither exists."""
    from pathlib import Path

    base = os.environ.get("CMOFFSET_SHARED")
    d = Path(base) / "real" if base else Path(__file__).resolve().parents[1].parent / "shared" / "real"
    if not d.is_dir():
        pytest.skip(f"no real GRACE-FO fragments at {d} (set CMOFFSET_SHARED)")
    return d
