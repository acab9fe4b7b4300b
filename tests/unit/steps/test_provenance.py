"""cmoffset.steps.provenance: the config a step may read, the code it runs, the bytes it used."""

from __future__ import annotations

import hashlib
import json
import pickle
import shutil

import pytest

from cmoffset.steps import provenance as prov
from cmoffset.config import load_config
from cmoffset.errors import ConfigError, Level1ChangedError
from testpaths import REPO_ROOT

REPO = REPO_ROOT
NOTEBOOKS = {"nb_filter": "01_filter", "nb_spectra": "02_spectra", "nb_estimate": "03_estimate",
             "aggregate": "04_aggregate"}


@pytest.fixture(scope="module")
def cfg():
    return load_config(REPO / "config.yaml", {"source": "synthetic"})


def test_a_step_sees_only_the_config_its_rule_declares(cfg):
    sub = prov.step_config(cfg, "nb_filter")
    assert set(sub) == {"windows", "filters", "estimate", "events", "af_to_srf"}
    assert sub["events"] == {"pad_s": cfg["events"]["pad_s"],        # two keys of the section only
                             "match_tolerance_s": cfg["events"]["match_tolerance_s"]}
    scoped = prov.scoped_config("nb_filter", prov.canonical_json(sub))
    assert scoped["windows"]["period_s"] == cfg["windows"]["period_s"]
    with pytest.raises(ConfigError, match=r"step 'nb_filter' read config key 'sca1b'"):
        scoped.get("sca1b", {})          # a default does not hide an undeclared read
    with pytest.raises(ConfigError, match=r"'events\.merge_gap_h'"):
        scoped["events"]["merge_gap_h"]
    # the scoping survives a process pool (pickling) and a deep copy
    back = pickle.loads(pickle.dumps(scoped))
    with pytest.raises(ConfigError):
        back["sca1b"]
    assert back["windows"] == scoped["windows"]


def test_operational_keys_are_passed_but_not_tracked(cfg):
    tracked = prov.step_config(cfg, "fetch_event")
    assert "retries" not in tracked.get("fetch", {}) and "progress" not in tracked.get("fetch", {})
    ops = prov.operational_config(cfg, "fetch_event")
    scoped = prov.scoped_config("fetch_event", prov.canonical_json(tracked), prov.canonical_json(ops))
    assert scoped["fetch"]["retries"] == cfg["fetch"]["retries"]
    assert scoped["fetch"]["isdc_url"] == cfg["fetch"]["isdc_url"]


def test_one_value_changes_exactly_the_steps_that_read_it(cfg):
    edited = json.loads(json.dumps(cfg))
    edited["filters"]["cascade"][2]["cutoff_hz"] = 0.150
    changed = {s for s in prov.STEP_CONFIG
               if prov.canonical_json(prov.step_config(cfg, s)) != prov.canonical_json(prov.step_config(edited, s))}
    # the steps that read filters.cascade (the aggregate: the calibrated acc_cal solution is
    # re-solved from filtered.nc with the event's cascade)
    assert changed == {"nb_filter", "nb_estimate", "aggregate"}


def _package_copy(tmp_path, monkeypatch):
    pkg = tmp_path / "cmoffset"
    shutil.copytree(prov.PACKAGE_DIR, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(prov, "PACKAGE_DIR", pkg)
    return pkg


@pytest.fixture(scope="module")
def baseline_digests():
    """Every step's code digest on the package as it is (content only: a copy elsewhere has the
    same, which the docstring test below checks), computed once for the edit tests."""
    return _all_step_digests()


def _all_step_digests():
    out = {}
    for step in prov.STEP_CONFIG:
        nb = REPO / "notebooks" / f"{NOTEBOOKS[step]}.ipynb" if step in NOTEBOOKS else None
        out[step] = prov.step_code_digest(step, nb)
    return out


@pytest.mark.parametrize("module, expected", [
    ("steps/report.py", {"aggregate"}),
    ("estimator/windows.py", {"nb_filter"}),   # 01_filter finds the windows
    # the simulator writes the SOE, the events step checks MTEA, the aggregate reads the MTEA
    # moves (the trim advice's µm-per-mm ratio)
    ("io/soe.py", {"events", "simulate_mission", "aggregate"}),
    ("io/sce.py", {"events"}),   # the events come from the SCE (the simulator's writer is simulate/sce_log.py)
    # the log's tokens: read by the events step; the simulator's writer and the JPL table (paired in
    # the aggregate) name satellites with them
    ("io/sce_text.py", {"events", "simulate_mission", "aggregate"}),
    ("io/coverage.py", {"events"}),   # the checks within each document's reach, the run's trims
    ("io/jpl.py", {"aggregate", "simulate_mission"}),   # the JPL table: paired in the aggregate, simulated
    ("simulate/orbit.py", {"simulate_mission"}),
    # the sources package re-exports its modules: an edit of any reruns every fetch step, as one
    # fetch module did
    ("sources/http.py", {"fetch_soe", "fetch_sce", "fetch_event"}),
    ("sources/event_inputs.py", {"fetch_soe", "fetch_sce", "fetch_event"}),
    ("event/datasets.py", {"nb_estimate"}),   # the event's solution only: filtered.nc comes from prepare
    # 02_spectra takes the noise runs from it; the aggregate reads filtered.nc and runs none of it
    # (it reached prepare only through the SCA1B module while the square wave lived there)
    ("estimator/prepare.py", {"nb_filter", "nb_spectra", "nb_estimate"}),
    # the torque's square wave: the window search, the filters' edge model, the SCA1B model, the
    # mission's dipole and filtered square-wave basis
    ("estimator/signal_model.py", {"nb_filter", "nb_spectra", "nb_estimate", "aggregate"}),
    ("attitude/parametric.py", {"nb_estimate"}),
    ("mission/dipole.py", {"aggregate"}),
])
def test_a_library_edit_changes_the_code_digest_of_the_steps_that_run_it(tmp_path, monkeypatch, module, expected,
                                                                         baseline_digests):
    pkg = _package_copy(tmp_path, monkeypatch)
    before = baseline_digests
    with open(pkg / module, "a") as fh:
        fh.write("\n_AN_EDIT = 1\n")
    after = _all_step_digests()
    assert {s for s in before if before[s] != after[s]} == expected


def test_docstring_comment_and_layout_edits_keep_the_code_digest_and_code_edits_change_it(tmp_path, monkeypatch,
                                                                                         baseline_digests):
    pkg = _package_copy(tmp_path, monkeypatch)
    before = _all_step_digests()
    assert before == baseline_digests      # the digests are of the code, not of where it lies
    src = (pkg / "estimator" / "lsq.py").read_text()
    # a docstring reworded, a comment and blank lines added: the code that runs is the same
    edited = src.replace('"""', '"""Reworded. ', 1).replace("\nimport ", "\n# a comment\n\n\nimport ", 1)
    assert edited != src
    (pkg / "estimator" / "lsq.py").write_text(edited)
    assert _all_step_digests() == before
    # one literal changed inside a function: every step that runs lsq reruns
    i = edited.index("def weighted_least_squares")
    j = edited.index("return", i)
    (pkg / "estimator" / "lsq.py").write_text(edited[:j] + "_unused = 0.5\n    " + edited[j:])
    after = _all_step_digests()
    assert {s for s in before if before[s] != after[s]} >= {"nb_estimate"}
    # a string statement after the first one of a body is not a docstring: it counts
    (tmp_path / "x.py").write_text(edited[:j] + "'not a docstring'\n    " + edited[j:])
    (tmp_path / "y.py").write_text(edited)
    assert prov.code_text(tmp_path / "x.py") != prov.code_text(tmp_path / "y.py")


def test_lazy_imports_count_only_where_they_are_reached():
    mods = prov.module_closure(["cmoffset.steps.cli:cmd_events"])
    assert "cmoffset.io.soe" in mods and "cmoffset.estimator.windows" not in mods and not any(m.startswith("cmoffset.sources") for m in mods)
    assert "cmoffset.estimator.windows" in prov.module_closure(["cmoffset.steps.pipeline:event_windows"])
    with pytest.raises(ValueError, match="not a module"):
        prov.module_closure(["numpy"])


def test_notebook_entries_follow_attribute_calls():
    entries = prov.notebook_entries(REPO / "notebooks" / "01_filter.ipynb")
    assert "cmoffset.estimator.prepare:prepare_event" in entries and "cmoffset.estimator.filters:butterworth_cascade" in entries
    assert "cmoffset.steps.pipeline:notebook_config" in entries
    assert not any(e.startswith("cmoffset.event") for e in entries)     # 01 prepares, never solves


def test_code_version_names_the_code():
    v = prov.code_version()
    assert v["package"] == "cmoffset" and len(v["code_digest"]) == 64
    # taken over every module directly: the same digest as following their imports
    assert v["code_digest"] == prov.code_digest(prov._all_modules())


def test_a_run_hands_its_code_version_to_its_steps(monkeypatch):
    env = {}
    handed = prov.export_code_version(env)
    assert handed == prov._computed_code_version()
    # a step of the run reads the record rather than computing it
    monkeypatch.setenv(prov.CODE_VERSION_ENV, env[prov.CODE_VERSION_ENV])
    monkeypatch.setattr(prov, "_computed_code_version", lambda: pytest.fail("computed again"))
    assert prov.code_version() == handed
    # a record made for another copy of the package is not taken
    other = json.dumps({"package_dir": "/elsewhere/cmoffset", "code_version": {"code_digest": "0" * 64}})
    monkeypatch.setenv(prov.CODE_VERSION_ENV, other)
    monkeypatch.setattr(prov, "_computed_code_version", lambda: {"package": "cmoffset", "code_digest": "own"})
    assert prov.code_version()["code_digest"] == "own"


def test_level1_file_changed_since_fetch_is_refused(tmp_path):
    f = tmp_path / "ACC1A_2018-06-06_C_04.txt"
    f.write_bytes(b"header:\n# End of YAML header\n1 2 3\n")
    inputs = {"files": {"ACC1A": [str(f)]}, "identities": {"ACC1A": [prov.file_identity(f)]}}
    assert prov.verified_inputs(inputs, "ACC1A") == [str(f)]
    f.write_bytes(b"header:\n# End of YAML header\n1 2 4\n")     # one byte, same size
    with pytest.raises(Level1ChangedError, match="bytes differ"):
        prov.verified_inputs(inputs, "ACC1A")
    assert prov.file_identity(f)["sha256"] == hashlib.sha256(f.read_bytes()).hexdigest()


def test_simulated_files_carry_the_mark_and_real_layout_samples_do_not(tmp_path):
    from cmoffset import io

    sample = REPO.parent / "shared" / "samples" / "ACC1A_2018-06-06_C_04.sample.txt"
    if sample.exists():
        assert not io.marked_simulated(sample)
    ds = io.read_acc1a(sample) if sample.exists() else None
    if ds is not None:
        from cmoffset.simulate import level1

        out = level1.write_acc1a(tmp_path / "ACC1A_2018-06-06_C_04.txt", ds)
        assert io.marked_simulated(out)
