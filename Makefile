# invland: `make reproduce` regenerates every figure and report (the Snakemake workflow in workflow/);
# `make test` runs the fast tests, `make test-all` every test.
# Both set up .venv first when it is missing (or when pyproject.toml or requirements.lock changed).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
LOCK := requirements.lock
# torch's pin comes from the lock file, the one place that names exact versions.
TORCH := $(shell grep -m1 '^torch==' $(LOCK))
PROFILE ?= quick
DRY_RUN ?=
# MUJOCO_GL is left alone: every render goes through invland_lib.sim.render.setup_gl, which keeps a
# MUJOCO_GL that is set and, where it is unset, sets it to the first of egl, osmesa that renders here
# (each tried in a throw-away process), so EGL is chosen only where it exists.

.PHONY: demo setup test test-slow test-all lint reproduce results bench clean-outputs help

help:
	@echo "make reproduce [PROFILE=quick|paper]  regenerate figures, tables, reports/PROFILE/index.html, README's results"
	@echo "make reproduce DRY_RUN=1              list the jobs that would run, and why (snakemake -n)"
	@echo "make results                          rewrite README's results block from the tables in data/"
	@echo "make demo                             map and landing GIF of the shipped policy (figures/demo/), no training"
	@echo "make test                             the fast tests (not marked slow; a few minutes)"
	@echo "make test-slow                        the slow tests: the whole workflow, learning, the notebooks"
	@echo "make test-all                         every test"
	@echo "make lint                             ruff (lint + format check) and the layer contract (import-linter)"
	@echo "make bench                            simulator, training and leg-search benchmarks"
	@echo "make setup                            create .venv with the exact versions of requirements.lock"
	@echo "make clean-outputs                    remove what make reproduce wrote"

setup: $(STAMP)

# torch goes in on its own, first: any looser torch request pulls a multi-GB CUDA build. Then the
# exact versions of the lock file, then the package itself without resolving anything again.
$(STAMP): pyproject.toml $(LOCK)
	@date +%s > .setup_start
	@bash scripts/system-deps.sh || echo "note: system packages (headless rendering, libode) could not be installed; rendering and ODE tests will skip"
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet "$(TORCH)"
	$(PY) -m pip install --quiet -r $(LOCK)
	$(PY) -m pip install --quiet --no-deps -e .
	@echo $$(( $$(date +%s) - $$(cat .setup_start) )) > $(VENV)/.setup_seconds && rm -f .setup_start  # for make bench
	touch $(STAMP)

# A landing-rate map and a landing GIF of the shipped policy in figures/demo/, no training (about a minute).
demo: $(STAMP)
	$(VENV)/bin/invland demo

# Exit code 5 is pytest's "no test was collected": a tier with nothing in it is not a failure.
# The tests spread over TEST_WORKERS processes (pytest-xdist; "auto": one per core), a test file
# per process so that a file's module fixtures are built once; TEST_WORKERS=0 runs them in one.
TEST_WORKERS ?= auto
PYTEST = $(PY) -m pytest -q $(if $(filter 0,$(TEST_WORKERS)),,-n $(TEST_WORKERS) --dist loadfile) $(PYTEST_ARGS)
test: $(STAMP)
	$(PYTEST) -m "not slow" || [ $$? -eq 5 ]

test-slow: $(STAMP)
	$(PYTEST) -m slow || [ $$? -eq 5 ]

test-all: $(STAMP)
	$(PYTEST) || [ $$? -eq 5 ]

# The codebase's own checks: style, and the layer contract of pyproject.toml [tool.importlinter].
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports

# The Snakemake workflow (workflow/Snakefile); it ends by rewriting README's results block
# (invland_lib/report/readme.py). DRY_RUN=1 lists the jobs that would run and why, and runs nothing.
# SNAKEMAKE_ARGS passes more options (e.g. --executor slurm, docs/pipeline.md).
reproduce: $(STAMP)
	$(VENV)/bin/snakemake --cores all --rerun-incomplete --config profile=$(PROFILE) $(if $(DRY_RUN),-n) $(SNAKEMAKE_ARGS)

# README's "What was measured" block from data/summary_<profile>.parquet, claims and bench tables.
results: $(STAMP)
	$(PY) -m invland_lib.report.readme

# Each benchmark writes its figures to data/bench_*.parquet (with provenance); then the README.
bench: $(STAMP)
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_sac.py --repeats 3
	$(PY) benchmarks/bench_pipeline.py
	$(PY) benchmarks/bench_quickstart.py
	$(PY) benchmarks/bench_leg_search.py
	$(PY) -m invland_lib.report.readme
	$(PY) -m invland_lib.report.readme --targets

# Everything `make reproduce` wrote, except what is kept in git (the reference curves and the
# summary and claims tables in data/, figures/robot.png). Cleaning is never needed for
# correctness: re-runs redo every job whose inputs, config or code digest changed.
clean-outputs:
	rm -rf data/runs .snakemake figures/*_quick.* figures/*_paper.* figures/landing.gif \
	  reports/*/*.html reports/*/*.ipynb
	find data -maxdepth 1 -type f \( -name '*_quick.*' -o -name '*_paper.*' \) \
	  ! -name 'summary_*.parquet' ! -name 'claims_*.parquet' ! -name 'fidelity_*.parquet' \
	  ! -name 'ablation_effects_*.parquet' ! -name 'landing_rates_authors_gazebo_*.parquet' \
	  ! -name 'seed_trends_*.parquet' -delete
