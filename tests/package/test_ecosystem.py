"""Ecosystem conventions: the Snakemake report, the conda environments in step with
the pins, SLURM (downloads on the submitting host, per-event grouping, the profile's resources
kept, also in the documented commands), licence, citation and changelog."""

from __future__ import annotations

import collections
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import yaml

from workflow_util import SMOKE_CONFIG, snapshot
from testpaths import REPO_ROOT

REPO = REPO_ROOT
RULES = sorted((REPO / "workflow" / "rules").glob("*.smk"))
SLURM_PROFILE = REPO / "workflow" / "profiles" / "slurm"
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
#: the package version, from its one home (pyproject.toml reads it dynamically)
VERSION = __import__("cmoffset.version").version.__version__

#: conda-forge name -> the pip distribution it packages (matplotlib-base: matplotlib without Qt)
CONDA_TO_PIP = {"matplotlib-base": "matplotlib"}
#: the workflow engine: the submitting environment runs it, a rule's environment does not need it
ENGINE = {"snakemake", "snakemake-executor-plugin-slurm"}
#: environment entries that are no pip pin: the interpreter, pip itself, and earthaccess (the
#: optional source=podaac client, not in requirements.txt, so left unpinned)
NOT_PINS = {"python", "pip", "earthaccess"}


def _norm(name: str) -> str:
    name = re.sub(r"[-_.]+", "-", name.strip().lower())
    return CONDA_TO_PIP.get(name, name)


def requirement_pins(path: Path) -> dict[str, str]:
    """{name: version} of the `name==version` lines of a pip requirements file (and the files
    it includes with -r)."""
    pins = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("-r "):
            pins.update(requirement_pins(path.parent / line[3:].strip()))
            continue
        name, sep, version = line.partition("==")
        assert sep, f"{path.name}: '{line}' is not pinned with =="
        pins[_norm(name)] = version.strip()
    return pins


def env_pins(path: Path) -> dict[str, str | None]:
    """{name: version or None} of a conda environment file, its pip: section included."""
    doc = yaml.safe_load(path.read_text())
    specs = []
    for dep in doc["dependencies"]:
        if isinstance(dep, dict):
            specs += dep.get("pip", [])
        else:
            specs.append(dep)
    out = {}
    for spec in specs:
        m = re.fullmatch(r"\s*([A-Za-z0-9_.\-]+)\s*(?:(==|=)\s*([^\s,;]+))?\s*", str(spec))
        assert m, f"{path.name}: cannot read the dependency '{spec}'"
        name = _norm(m.group(1))
        assert name not in out, f"{path.name}: {name} listed twice"
        out[name] = m.group(3)
    return out


def _drift(env: dict, pins: dict, expected: set[str]) -> list[str]:
    problems = [f"{n}: missing (requirements pin {pins[n]})" for n in sorted(expected - set(env))]
    for name, version in sorted(env.items()):
        if name in NOT_PINS:
            continue
        if name not in pins:
            problems.append(f"{name}: not pinned in the requirements files")
        elif version != pins[name]:
            problems.append(f"{name}: {version} here, {pins[name]} in the requirements")
    return problems


def test_rule_environment_has_the_pinned_versions():
    pins = requirement_pins(REPO / "requirements.txt")
    env = env_pins(REPO / "workflow" / "envs" / "cmoffset.yaml")
    problems = _drift(env, pins, set(pins) - ENGINE)
    assert not problems, "workflow/envs/cmoffset.yaml drifts from requirements.txt: " + "; ".join(problems)


def test_environment_yml_has_the_pinned_versions():
    pins = requirement_pins(REPO / "requirements-dev.txt")       # includes requirements.txt
    env = env_pins(REPO / "environment.yml")
    problems = _drift(env, pins, set(pins))
    assert not problems, "environment.yml drifts from requirements(-dev).txt: " + "; ".join(problems)


def test_both_environments_have_one_python_the_package_accepts():
    versions = {p: env_pins(p)["python"] for p in (REPO / "environment.yml", REPO / "workflow" / "envs" / "cmoffset.yaml")}
    assert len(set(versions.values())) == 1, versions
    (version,) = set(versions.values())
    minimum = re.fullmatch(r">=\s*(\d+)\.(\d+)", PYPROJECT["project"]["requires-python"]).groups()
    assert tuple(map(int, version.split(".")[:2])) >= tuple(map(int, minimum)), (version, minimum)


def rule_blocks() -> dict[str, str]:
    """{rule name: its text} of every rule and checkpoint in workflow/rules/*.smk."""
    blocks = {}
    for path in RULES:
        text = path.read_text()
        heads = list(re.finditer(r"(?m)^[ \t]*(?:rule|checkpoint)\s+(\w+)\s*:", text))
        for head, nxt in zip(heads, heads[1:] + [None]):
            end = nxt.start() if nxt else len(text)
            blocks[head.group(1)] = text[head.start():end]
    return blocks


def test_every_shell_rule_runs_in_the_conda_environment():
    blocks = rule_blocks()
    shell_rules = {n: b for n, b in blocks.items() if re.search(r"(?m)^\s+shell:", b)}
    assert {"simulate_mission", "fetch_event", "event", "aggregate"} <= set(shell_rules)
    missing = [n for n, b in shell_rules.items() if not re.search(r"(?m)^\s+conda:\s*\n\s+CONDA_ENV\b", b)]
    assert not missing, f"rules without `conda: CONDA_ENV`: {missing}"
    common = (REPO / "workflow" / "rules" / "common.smk").read_text()
    env = re.search(r'(?m)^CONDA_ENV = "([^"]+)"', common).group(1)
    assert (REPO / "workflow" / "rules" / env).resolve() == REPO / "workflow" / "envs" / "cmoffset.yaml"


def test_downloads_are_localrules_and_per_event_steps_one_job():
    blocks = rule_blocks()
    fetch = [n for n in blocks if n.startswith("fetch_")]
    assert fetch, "no fetch_* rules found"
    remote = [n for n in fetch if not re.search(r"(?m)^\s+localrule:\s*True\b", blocks[n])]
    assert not remote, f"fetch rules that would run on a compute node: {remote}"
    # an event's three notebooks are the one rule `event`, run in one kernel: one job per event
    steps = re.findall(r'notebook_step\("(\w+)\.ipynb"', blocks["event"])
    assert steps == ["01_filter", "02_spectra", "03_estimate"]
    assert "kernel_chain(" in blocks["event"]
    profile = yaml.safe_load((SLURM_PROFILE / "config.yaml").read_text())
    assert not set(fetch) & set(profile.get("groups") or {}), "a download in a compute-node group"


#: the user documentation: the README and docs/*.md
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def _shell_blocks(path: Path) -> list[str]:
    """The fenced shell code blocks (```bash or plain ```) of a markdown file."""
    return re.findall(r"```(?:bash)?\n(.*?)```", path.read_text(), flags=re.S)


def test_documented_slurm_commands_keep_the_profiles_resources():
    """docs/cluster.md shows the SLURM command, and no documented command through the SLURM
    profile passes --default-resources or --set-resources (each replaces the profile's block)."""
    cluster = "\n".join(_shell_blocks(REPO / "docs" / "cluster.md"))
    assert "--profile workflow/profiles/slurm" in cluster
    for path in DOCS:
        for block in _shell_blocks(path):
            if "workflow/profiles/slurm" not in block:
                continue
            for flag in ("--default-resources", "--set-resources"):
                assert flag not in block, (f"{path.relative_to(REPO)}: a SLURM command passes {flag} "
                                           "(it replaces the profile's block)")


def test_the_documents_the_code_points_at_exist_and_hold_it():
    """Docstrings and config comments point at docs/*.md and config/README.md: those files exist,
    and hold the result columns, every config key and the conventions they are pointed at for."""
    sources = [*(REPO / "src").rglob("*.py"), *(REPO / "src").rglob("*.yaml"), REPO / "config.yaml",
               *(REPO / "workflow").rglob("*.smk"), REPO / "Snakefile"]
    named = {m for p in sources for m in re.findall(r"(?:docs/[\w.-]+\.md|config/README\.md)", p.read_text())}
    assert {"docs/formats.md", "docs/frames.md", "docs/outputs.md", "config/README.md"} <= named
    missing = sorted(n for n in named if not (REPO / n).is_file())
    assert not missing, f"named in the code but absent: {missing}"

    from cmoffset.mission.aggregate import CM_COLUMNS, COMPARISON_COLUMNS
    from cmoffset.mission.timeseries import TS_COLUMNS

    outputs = (REPO / "docs" / "outputs.md").read_text()
    absent = [c for c in {*CM_COLUMNS, *COMPARISON_COLUMNS, *TS_COLUMNS, "time_scale"} if c not in outputs]
    assert not absent, f"docs/outputs.md does not describe the columns {absent}"

    schema = yaml.safe_load((REPO / "src" / "cmoffset" / "data" / "config.schema.yaml").read_text())
    keys = {k for k in schema["properties"]}
    # the sections' keys; trims_files (C, D) and af_to_srf (x, y, z) are mappings, listed as values
    keys |= {k for name, sec in schema["properties"].items() for k in sec.get("properties", {})
             if sec.get("type") == "object" and name not in ("trims_files", "af_to_srf")}
    config_doc = (REPO / "config" / "README.md").read_text()
    undocumented = sorted(k for k in keys if f"`{k}`" not in config_doc)
    assert not undocumented, f"config/README.md does not list the keys {undocumented}"

    formats = (REPO / "docs" / "formats.md").read_text()
    for product in ("ACC1A", "CLK1B", "TIM1B", "SCA1B", "MAG1B", "THR1B", "TN-01_SOE.txt", "TN-01a_SCE.txt"):
        assert f"## {product}" in formats or f"`{product}`" in formats, f"docs/formats.md: no section on {product}"
    frames = (REPO / "docs" / "frames.md").read_text()
    for fact in ("af_to_srf", "X_AF = Y_SRF, Y_AF = Z_SRF, Z_AF = X_SRF", "scalar first", "v_inertial = R(q) v_SRF"):
        assert fact in frames, f"docs/frames.md does not state {fact!r}"


def _snakemake(workdir: Path, *args) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(REPO / "Snakefile"),
           "--directory", str(workdir), *args, "--configfile", str(SMOKE_CONFIG),
           "--config", "data_root=data", "results=results"]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def test_slurm_dry_run_asks_for_the_profiles_resources(smoke_run):
    """A dry run through the SLURM profile after a run (downloads forced, so the per-event jobs
    are planned): each rule asks for the profile's mem_mb and runtime, the event rule (its four
    steps in one kernel) and the aggregate among them."""
    proc = _snakemake(smoke_run, "-n", "--profile", str(SLURM_PROFILE), "--forcerun", "fetch_event")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout + proc.stderr
    asked = {m.group(1): dict(kv.split("=", 1) for kv in m.group(2).split(", "))
             for m in re.finditer(r"(?m)^\s*rule (\w+):\n(?:\s+\w+:.*\n)*?\s+resources: (.*)$", out)}
    profile = yaml.safe_load((SLURM_PROFILE / "config.yaml").read_text())
    checked = 0
    for rule, res in profile["set-resources"].items():
        if rule in asked:
            for key in ("mem_mb", "runtime"):
                assert int(asked[rule][key]) == int(res[key]), (rule, key, asked[rule], res)
            checked += 1
    assert {"event", "aggregate"} <= set(asked) & set(profile["set-resources"]), sorted(asked)
    assert checked >= 2


def test_report_zip_holds_every_figure_and_table_with_its_caption(smoke_run, tmp_path):
    res = smoke_run / "results"
    before = snapshot(res, smoke_run / "data")
    zpath = tmp_path / "report.zip"
    proc = _snakemake(smoke_run, "--cores", "1", "--report", str(zpath))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert snapshot(res, smoke_run / "data") == before            # a report writes no result

    with zipfile.ZipFile(zpath) as z:
        names = z.namelist()
        html = z.read("report/report.html").decode()
    text = re.sub(r"<[^>]+>", "", html)          # captions are rendered rst: markup between words
    # Every figure (PNG) and table (CSV) the run wrote is in the report, once per file.
    produced = collections.Counter(p.name for p in res.rglob("*") if p.suffix in (".png", ".csv"))
    included = collections.Counter(Path(n).name for n in names if n.startswith("report/data/raw/"))
    assert produced and included == produced, (sorted(produced.elements()), sorted(included.elements()))
    # ... with its caption: each caption's first words appear in the report.
    captions = sorted((REPO / "workflow" / "report").glob("*.rst"))
    assert {c.stem for c in captions} >= {Path(n).stem for n in produced} | {"workflow"}
    for cap in captions:
        first = cap.read_text().split("{", 1)[0].strip().replace("*", "").splitlines()[0]
        words = " ".join(first.split()[:8])
        assert words in text, f"{cap.name}: '{words}' not in the report"
    # Per-event items under Events / <event id>, the mission's under Mission.
    events = [p.name for p in (res / "events").iterdir() if p.is_dir()]
    assert events and all(e in html for e in events) and "Events" in html and "Mission" in html


def test_citation_cff_has_the_required_keys_and_the_package_version():
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text())
    missing = {"cff-version", "message", "title", "authors", "version"} - set(cff)
    assert not missing, missing
    assert str(cff["version"]) == VERSION
    assert cff["authors"] and all("name" in a or "family-names" in a for a in cff["authors"])
    paper = cff["preferred-citation"]
    assert paper["type"] == "article" and int(paper["year"]) == 2024
    assert [a["family-names"] for a in paper["authors"]] == ["Liu", "Gu", "Huang", "Wang", "Liu"]
    if "doi" in paper:    # the paper's text gives none; a DOI, once added, must look like one
        assert re.fullmatch(r"10\.\d{4,9}/\S+", str(paper["doi"])), paper["doi"]


def test_license_and_changelog():
    lic = (REPO / "LICENSE").read_text()
    assert lic.startswith("MIT License") and "the cmoffset developers" in lic
    assert PYPROJECT["project"]["license"] == "MIT"
    log = (REPO / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in log
    assert f"## [{VERSION}]" in log
