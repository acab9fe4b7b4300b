# cmoffset: every target creates .venv from the pinned requirements on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
CORES  ?= 2
SNAKE  := $(BIN)/snakemake --profile workflow/profiles/default --cores $(CORES)

.PHONY: help venv demo test test-fast test-all smoke reproduce plan verdict lab bench lint clean-results slurm-test

help:
	@echo "make demo       simulated mission, 25 events, figures and report (offline)"
	@echo "make test       the test suite without the slow Monte Carlo tests (what CI runs; includes the workflow runs)"
	@echo "make test-fast  unit tests only (no workflow run, notebook kernel, venv or public-call run): the edit-test loop"
	@echo "make test-all   every test, the Monte Carlo accuracy and calibration tests included (tens of minutes)"
	@echo "make smoke      one simulated event end to end"
	@echo "make reproduce  real GRACE-FO data from GFZ ISDC (downloads, see README)"
	@echo "make plan       what a run would fetch and do: events, days, archives, cache, bytes (no download)"
	@echo "make verdict    what became of the last run's events (as printed at its end)"
	@echo "make lab        JupyterLab on notebooks/"
	@echo "make bench      benchmarks (print ratios)"
	@echo "make lint       ruff, and snakemake --lint on the workflow"
	@echo "make slurm-test one event through a throwaway single-node SLURM on 127.0.0.1 (root, apt-get; opt-in)"

venv: $(STAMP)

$(STAMP): requirements.txt requirements-dev.txt pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements-dev.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	@# rfc3987-syntax (pulled in by jupyter-events' jsonschema[format-nongpl]) compiles ~35 Earley
	@# parsers when jsonschema is imported: 2.2 s in every papermill run and config validation, for an
	@# IRI format check no schema here uses (python-jsonschema/jsonschema#1428). jsonschema works without it.
	$(BIN)/python -m pip uninstall --quiet --yes rfc3987-syntax
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	@touch $(STAMP)

demo: $(STAMP)
	$(SNAKE) --config source=synthetic

reproduce: $(STAMP)
	$(SNAKE) --config source=isdc

# what a run would do, before it does it (no Level-1 download): `make plan`, or e.g.
# `make plan CONFIG="source=local local_root=/data/mirror"` (top-level keys, as snakemake --config)
plan: $(STAMP)
	$(BIN)/python -m cmoffset.steps.cli plan --config config.yaml $(foreach c,$(CONFIG),--set $(c))

# the verdict of the last run, as printed at its end (exit status 1 when it solved no event)
verdict: $(STAMP)
	$(BIN)/python -m cmoffset.steps.cli verdict --config config.yaml $(foreach c,$(CONFIG),--set $(c))

smoke: $(STAMP)
	$(BIN)/python -m pytest -q tests/workflow/test_smoke.py

# pytest-xdist on $(CORES) cores; --dist loadfile keeps a module's tests (and its module-scoped
# workflow fixtures) on one worker; the session's smoke run is shared between workers (conftest.py).
PYTEST := $(BIN)/python -m pytest -q -n $(CORES) --dist loadfile

test: $(STAMP)
	$(PYTEST) -m "not slow"

test-fast: $(STAMP)
	$(PYTEST) -m "not slow and not workflow and not integration"

test-all: $(STAMP)
	$(PYTEST)

lab: $(STAMP)
	$(BIN)/jupyter lab notebooks/

# ruff on the Python (the notebooks' py:percent sources included) and `snakemake --lint` on the
# workflow, with the simulated mission and with the default (real-data) config, whose rules differ.
# The workflow lint is also a test (tests/workflow/test_snakemake_lint.py), so `make test` (CI) fails on it.
lint: $(STAMP)
	$(BIN)/ruff check --select F,E9 src tests benchmarks notebooks workflow/scripts
	$(BIN)/snakemake --lint --config source=synthetic
	$(BIN)/snakemake --lint

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_io.py
	$(BIN)/python benchmarks/step_timing.py

# Opt-in (needs root and the Debian package archive): not part of make test.
slurm-test: $(STAMP)
	.test/slurm/run.sh

clean-results:
	rm -rf results .snakemake/incomplete
