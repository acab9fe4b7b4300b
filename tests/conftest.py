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
