"""Running the Snakemake workflow from tests: one place for the command line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from testpaths import REPO_ROOT

REPO = REPO_ROOT
SMOKE_CONFIG = REPO / ".test" / "config-smoke.yaml"


def snakemake(workdir: Path, *args, configfiles=(SMOKE_CONFIG,), config=(), check=True, timeout=900):
    """Run the workflow in ``workdir`` with results/ and data/ relative to it (so that a copied
    workdir is the same checkout, metadata included)."""
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(REPO / "Snakefile"),
           "--directory", str(workdir), "--profile", str(REPO / "workflow" / "profiles" / "default"),
           *args]
    if configfiles:
        cmd += ["--configfile", *map(str, configfiles)]
    cmd += ["--config", "data_root=data", "results=results", *config]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stderr[-6000:]}")
    return proc


def planned_jobs(proc) -> dict[str, int]:
    """{rule: count} of a dry run's "Job stats" table ({} when nothing is to be done)."""
    out = proc.stdout + proc.stderr
    if "Job stats:" not in out:
        return {}
    table = out.split("Job stats:", 1)[1].splitlines()
    jobs = {}
    for line in table[3:]:
        parts = line.split()
        if len(parts) != 2 or not parts[1].isdigit():
            break
        if parts[0] != "total":
            jobs[parts[0]] = int(parts[1])
    return jobs


def snapshot(*roots: Path) -> dict:
    """(mtime_ns, bytes digest) of every file under ``roots``."""
    import hashlib

    out = {}
    for root in roots:
        for p in sorted(Path(root).rglob("*")):
            if p.is_file():
                out[str(p)] = (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
    return out
