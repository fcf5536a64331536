# Every target creates/uses .venv itself, so each works on a fresh clone.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev

.PHONY: setup setup-dev demo quick test test-fast lint bench clean

# What the program needs (no test tools, no Ray): enough for `make demo`.
$(STAMP): pyproject.toml
	@echo "setup: installing tdhl and its dependencies into $(VENV) (first run only, 1-2 min)"
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

# The dev tools and Ray on top, for `make test` / `make lint` (CI).
$(DEV_STAMP): $(STAMP)
	@echo "setup: adding the dev tools and Ray to $(VENV) (first run only)"
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(DEV_STAMP)

setup: $(STAMP)

setup-dev: $(DEV_STAMP)

# The main job: evaluate the shipped policies of every algorithm on every task, write the report.
demo: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/tdhl demo --out runs/demo

# Retrain every algorithm at the quick budget and ship their policies for `make demo` (~50 min).
quick: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/tdhl reproduce --preset quick --out runs/quick \
		--ship-policies src/tdhl/assets/policies/quick

test: $(DEV_STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q

test-fast: $(DEV_STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -m "not slow"

lint: $(DEV_STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/mypy

bench: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/tdhl bench --json

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
