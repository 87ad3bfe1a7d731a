# Two commands do all the setup: `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean venv

venv: $(STAMP)

# Re-install only when the project metadata changed; otherwise this is a no-op.
$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	@touch $(STAMP)

# The flagship evolution: a sine gait for the thesis quadruped on MuJoCo, about a minute on
# 2 cores, with a video of the champion walking. `make demo DEMO=light-seeker DEMO_ARGS=`
# runs another preset.
DEMO ?= quadruped-sine
DEMO_ARGS ?= --workers 2 --set ga.population=40 --set ga.generations=30
demo: $(STAMP)
	$(BIN)/evobots run $(DEMO) $(DEMO_ARGS) --out runs/demo --force

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python benchmarks/ga_vs_deap.py
	$(BIN)/python benchmarks/light_seeker.py
	$(BIN)/python benchmarks/sim_throughput.py

clean:
	rm -rf $(VENV) runs .pytest_cache .mypy_cache .ruff_cache
