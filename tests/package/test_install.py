"""The package installed (not editable) works from outside the checkout: docs/library.md's example.

A fresh virtual environment under tmp_path (``--system-site-packages``; the running
interpreter's site-packages appended by a ``.pth`` line, so numpy, pip and setuptools are found
without network, its ``.pth`` files, the editable install among them, not processed) gets
``pip install --no-deps --no-build-isolation`` of a copy of the project (pyproject.toml,
README.md, LICENSE, src/: pip builds in the source tree, and the checkout is left alone).
Then, in a folder outside the checkout and with ``python -I`` (no PYTHONPATH, no user site, no
working directory on sys.path), the fenced Python block of docs/library.md runs as it is on a
simulated event written there by this process: cmoffset must come from the new environment's
site-packages, its config schema (package data) must be there, and the estimate must hold
the simulated offset within 3σ. About 30-40 s on a free core (the estimate most of it).
"""

import json
import re
import shutil
import subprocess
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from testpaths import REPO_ROOT

#: a fresh venv and a pip install: the package end to end, not the edit-test loop's unit tests
pytestmark = pytest.mark.integration

#: ``project.license`` as an SPDX string (PEP 639) is read by setuptools from version 77 on.
SETUPTOOLS_MIN = (77,)


def library_example() -> str:
    """The first fenced ``python`` block of docs/library.md (the README's library example)."""
    text = (REPO_ROOT / "docs" / "library.md").read_text()
    blocks = re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)
    assert blocks, "docs/library.md: no ```python fenced block"
    return blocks[0]


def _setuptools_version() -> tuple:
    try:
        return tuple(int(p) for p in re.findall(r"\d+", metadata.version("setuptools"))[:2])
    except metadata.PackageNotFoundError:
        return ()


def _env() -> dict:
    import os

    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "PIP_", "VIRTUAL_ENV"))}
    env.update(PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INPUT="1")
    return env


def _run(cmd, cwd, timeout=300) -> subprocess.CompletedProcess:
    out = subprocess.run([str(c) for c in cmd], cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, f"{' '.join(map(str, cmd))} failed ({out.returncode}):\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    return out


def test_library_example_is_a_python_block():
    code = library_example()
    compile(code, "docs/library.md", "exec")
    assert "cmoffset.estimate_event(" in code and "schema_defaults(" in code


def test_the_readme_shows_the_tested_library_example():
    readme = (REPO_ROOT / "README.md").read_text()
    section = readme.split("## Library", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"^```python\n(.*?)^```", section, flags=re.S | re.M)
    assert blocks == [library_example()], "README.md's Library example differs from docs/library.md's (the one tested)"


def test_installed_package_runs_the_library_example(tmp_path):
    # requirements-dev.txt pins a setuptools that can build it: without one this is a failure, not a skip
    assert _setuptools_version() >= SETUPTOOLS_MIN, (
        f"setuptools {metadata.version('setuptools')} cannot build cmoffset without build isolation "
        "(its license = \"MIT\" needs setuptools >= 77): install requirements-dev.txt (make venv)")
    # a copy of what pip builds from: the build writes into its source tree
    src = tmp_path / "cmoffset-src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(REPO_ROOT / name, src / name)
    shutil.copytree(REPO_ROOT / "src", src / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", venv], tmp_path)
    py = venv / "bin" / "python"
    purelib = Path(_run([py, "-I", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                        tmp_path).stdout.strip())
    # the running interpreter's packages after the new environment's own (a plain path line: the
    # .pth files there, the checkout's editable install among them, are not processed)
    (purelib / "zz_running_interpreter.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([py, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "--no-index", "--ignore-installed",
          "--no-cache-dir", "--quiet", src], tmp_path)
    assert (purelib / "cmoffset" / "data" / "config.schema.yaml").is_file(), "the config schema is not installed"

    # the event, simulated by this process, in a folder outside the checkout
    sys.path.insert(0, str(REPO_ROOT / "tests" / "unit"))
    try:
        from test_api import write_simulated_event
    finally:
        sys.path.remove(str(REPO_ROOT / "tests" / "unit"))
    work = tmp_path / "user"
    work.mkdir()
    _, _, truth = write_simulated_event(work)
    (work / "example.py").write_text(library_example())
    check = ("import json, runpy, cmoffset\n"
             "ns = runpy.run_path('example.py', run_name='__main__')\n"
             "acc = ns['result']['acc']\n"
             "print('RESULT', json.dumps({'file': cmoffset.__file__, 'status': acc['status'], "
             "'d': acc['d_srf_um'], 'sigma': acc['sigma_total_srf_um']}))\n")
    out = _run([py, "-I", "-c", check], work).stdout
    res = json.loads(out.split("RESULT ", 1)[1])
    where = Path(res["file"]).resolve()
    assert where.is_relative_to(purelib.resolve()) and not where.is_relative_to(REPO_ROOT), where
    assert "filter cascade:" in out and "highpass" in out           # schema_defaults from the package data
    assert res["status"] == "ok"
    err = np.asarray(res["d"]) - 1e6 * np.asarray(truth["d_srf_m"])
    assert np.all(np.abs(err) < 3 * np.asarray(res["sigma"])), (err, res["sigma"])
