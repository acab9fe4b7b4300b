"""`snakemake --lint` finds nothing in the workflow: log directives on every rule, no path built
with '+', no hard-coded path prefix in params, no long run: blocks, a software environment per
rule. Linted with the simulated mission and with the real-data default config (which defines the
SOE and SCE downloads), since which rules exist depends on the config. Parsing writes nothing."""

import subprocess
import sys

import pytest
from workflow_util import REPO


@pytest.mark.parametrize("config", [["source=synthetic"], []], ids=["synthetic", "default"])
def test_snakemake_lint_is_clean(tmp_path, config):
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(REPO / "Snakefile"), "--directory", str(tmp_path),
           "--lint"]
    if config:
        cmd += ["--config", *config]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "Lints for" not in out, f"snakemake --lint {' '.join(config)}:\n{out[-6000:]}"
    assert "in a good condition" in out, out[-3000:]
    written = sorted(p.name for p in tmp_path.iterdir() if p.name != ".snakemake")     # its own metadata
    assert not written, f"the lint wrote {written}"
