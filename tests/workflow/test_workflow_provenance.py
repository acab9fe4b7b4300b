"""Provenance of a workflow run: it reruns exactly what a change touches, a dry run writes
nothing, and sources never mix (a checkout that switches source gives what a fresh one gives)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
import yaml
from workflow_util import REPO, SMOKE_CONFIG, planned_jobs, snakemake, snapshot

from cmoffset.steps import provenance as prov
from cmoffset.config import load_config


def test_after_a_run_a_dry_run_plans_nothing(smoke_run):
    assert planned_jobs(snakemake(smoke_run, "-n")) == {}


def test_a_filter_edit_plans_the_filter_step_and_what_follows_and_writes_nothing(smoke_run, tmp_path):
    cfg = load_config(REPO / "config.yaml")
    cascade = cfg["filters"]["cascade"]
    cascade[-1]["cutoff_hz"] = 0.150                     # the low-pass: 0.166 -> 0.150 Hz
    overlay = tmp_path / "lowpass.yaml"
    overlay.write_text(yaml.safe_dump({"filters": {"cascade": cascade}}))
    before = snapshot(smoke_run / "results", smoke_run / "data")
    jobs = planned_jobs(snakemake(smoke_run, "-n", configfiles=(SMOKE_CONFIG, overlay)))
    # The event rule (windows and the three notebooks in one kernel: window detection band-passes
    # with the same cascade, so it would be planned on its own too) and config.used.yaml, which
    # records the new value; the simulated mission, the events and the fetch are not planned.
    assert set(jobs) == {"event", "aggregate", "used_config", "all"}, jobs
    assert snapshot(smoke_run / "results", smoke_run / "data") == before     # mtimes and bytes


def test_an_operational_key_plans_nothing(smoke_run, tmp_path):
    overlay = tmp_path / "ops.yaml"
    overlay.write_text("fetch: {retries: 2, progress: false, workers: 1}\n")
    assert planned_jobs(snakemake(smoke_run, "-n", configfiles=(SMOKE_CONFIG, overlay))) == {}


@pytest.fixture(scope="module")
def other_mirror(tmp_path_factory):
    """A second simulated mission (another seed, same dates) as a `source: local` mirror: the same
    days as the synthetic run, other bytes."""
    root = tmp_path_factory.mktemp("mirror") / "tree"
    cfg = load_config(REPO / "config.yaml", yaml.safe_load(SMOKE_CONFIG.read_text()))
    cfg["simulation"]["seed"] = cfg["simulation"]["seed"] + 1
    sub = prov.canonical_json(prov.step_config(cfg, "simulate_mission"))
    subprocess.run([sys.executable, "-m", "cmoffset.steps.cli", "simulate", "--config-json", sub, "--out", str(root)],
                   check=True, capture_output=True, timeout=600)
    return root


def _cm(work):
    return (work / "results" / "cm_offsets.csv").read_bytes()


def test_sources_never_mix(smoke_run, other_mirror, tmp_path):
    """synthetic then local (in one checkout) == local alone (fresh), and local then synthetic ==
    synthetic alone (the smoke run), byte for byte in cm_offsets.csv."""
    local = (f"local_root={other_mirror}", "source=local")
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    snakemake(fresh, config=local)                       # a fresh checkout, local mirror
    switched = tmp_path / "switched"
    shutil.copytree(smoke_run, switched, symlinks=True)  # a checkout that ran synthetic ...
    snakemake(switched, config=local)                    # ... now runs the local mirror
    assert _cm(switched) == _cm(fresh)
    assert _cm(fresh) != _cm(smoke_run)                  # the two sources do differ
    # the mirror is simulated: its files carry the simulator's mark, so the report says so
    # although the source is "local"
    prov_doc = json.loads((fresh / "results" / "provenance.json").read_text())
    assert prov_doc["sources"][0]["source"] == "local" and prov_doc["sources"][0]["simulated"]
    assert "SIMULATED DATA" in (fresh / "results" / "report.html").read_text()

    snakemake(fresh)                                     # the reverse: local, then synthetic
    assert _cm(fresh) == _cm(smoke_run)
