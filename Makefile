# Two commands do all the setup: `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean venv system-deps

venv: $(STAMP)

# Re-install only when the project metadata changed; otherwise this is a no-op.
$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,bench,all]'
	@touch $(STAMP)

# Debian packages for headless rendering: installs what is missing when it can (root or
# passwordless sudo), else one line says what to install; a no-op once all are there. It is
# phony and no prerequisite of $(STAMP), so it never makes the venv re-install.
system-deps:
	@scripts/system-deps

# The flagship evolution: a CGP controller for the thesis quadruped on MuJoCo (seed 002),
# under two minutes on 2 cores, with a video of the champion walking, its graph (cgp.svg)
# and its code for a real robot (controller.c, controller.py).
# `make demo DEMO=quadruped-sine DEMO_ARGS=` runs another preset.
DEMO ?= quadruped-cgp
DEMO_ARGS ?= --seed 1 --workers 2 --set optimizer.population=50 --set optimizer.generations=30
demo: system-deps $(STAMP)
	$(BIN)/evobots run $(DEMO) $(DEMO_ARGS) --out runs/demo --force

# -rfEs: pytest's summary of failures and errors, plus each skip's reason (a GL test names
# the packages it is missing). -n: the suite runs on TEST_WORKERS processes (pytest-xdist),
# a test file to each in turn, so a file's module fixtures are made once; 2 keeps it under
# 10 minutes on 2 cores. `make test TEST_WORKERS=0` runs it in this one process.
TEST_WORKERS ?= 2
test: system-deps $(STAMP)
	$(BIN)/python -m pytest -rfEs -n $(TEST_WORKERS) --dist loadfile

# lint-imports checks the layers of docs/architecture.md (the contracts in .importlinter).
lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy
	$(BIN)/lint-imports --no-cache

bench: $(STAMP)
	$(BIN)/python benchmarks/ga_vs_deap.py
	$(BIN)/python benchmarks/light_seeker.py
	$(BIN)/python benchmarks/sim_throughput.py
	$(BIN)/python benchmarks/thesis_full.py --generations 10
	$(BIN)/python benchmarks/scaling.py

clean:
	rm -rf $(VENV) runs .pytest_cache .mypy_cache .ruff_cache
