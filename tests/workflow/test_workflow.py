"""Snakemake plumbing: config validation at start, the SLURM profile, the DAG."""

import subprocess
import sys
from testpaths import REPO_ROOT

REPO = REPO_ROOT


def snakemake(tmp_path, *args):
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(REPO / "Snakefile"),
           "--directory", str(tmp_path), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_bad_config_value_is_a_one_line_error_naming_it(tmp_path):
    proc = snakemake(tmp_path, "-n", "--cores", "1", "--config", "source=ftp")
    assert proc.returncode != 0
    line = [l for l in (proc.stderr + proc.stdout).splitlines() if "config: source" in l]
    assert line, proc.stderr[-3000:]
    assert "ftp" in line[0]


def test_unknown_key_is_named(tmp_path):
    proc = snakemake(tmp_path, "-n", "--cores", "1", "--config", "sattelites=[C]")
    assert proc.returncode != 0
    assert "sattelites" in proc.stderr + proc.stdout


def test_slurm_profile_dry_run(tmp_path):
    proc = snakemake(tmp_path, "-n", "--profile", str(REPO / "workflow" / "profiles" / "slurm"),
                     "--config", "source=synthetic", f"data_root={tmp_path / 'data'}", f"results={tmp_path / 'results'}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    # Until the events checkpoint has run, the plan holds the simulated mission and the checkpoint.
    assert "simulate_mission" in out and "events" in out
