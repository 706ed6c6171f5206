# invland: `make reproduce` regenerates every figure and report; `make test` runs the tests.
# Both set up .venv first when it is missing (or when pyproject.toml changed).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PROFILE ?= quick
export MUJOCO_GL ?= egl

.PHONY: setup test lint reproduce bench clean-outputs help

help:
	@echo "make reproduce [PROFILE=quick|paper]  regenerate figures, tables and reports/index.html"
	@echo "make test                             run the test suite"
	@echo "make lint                             ruff (lint + format check) and the layer contract (import-linter)"
	@echo "make bench                            simulator and training benchmarks"
	@echo "make setup                            create .venv with the pinned dependencies"
	@echo "make clean-outputs                    remove what make reproduce wrote"

setup: $(STAMP)

# torch goes in on its own, first: any looser torch request pulls a multi-GB CUDA build.
$(STAMP): pyproject.toml
	@bash scripts/system-deps.sh || echo "note: headless rendering packages could not be installed; rendering tests will skip"
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

# The codebase's own checks: style, and the layer contract of pyproject.toml [tool.importlinter].
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports

reproduce: $(STAMP)
	$(PY) scripts/reproduce.py --profile $(PROFILE)

bench: $(STAMP)
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_sac.py
	$(PY) benchmarks/bench_pipeline.py

# Everything `make reproduce` wrote (not the committed reference curves in data/ or figures/robot.png).
# Re-runs skip work whose inputs (config, seed, policy, grid, notebook) did not change; after a
# change to the library itself, clean first to recompute.
clean-outputs:
	rm -rf data/runs data/*_quick.* data/*_paper.* figures/*_quick.* figures/*_paper.* figures/landing.gif \
	  reports/*.html reports/*.ipynb reports/.*.inputs.json
