# The two set-up commands of the README: `make demo` and `make test`.
# Each creates .venv when it is missing; nothing else is needed beyond Python, pip and gcc.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Tests run on every core (pytest-xdist), a file's tests in one worker so that its module
# fixtures (a trained run, a compare folder) are built once; PARALLEL= runs them in turn.
PARALLEL ?= -n auto --dist loadfile
# What `pip install -e` puts into .venv: the dev extra, and more where asked (.ci/run adds the
# optional extras and RotorPy its slow checks need, in the same pip call).
EXTRAS ?= dev
PIP_EXTRA ?=

.PHONY: demo test test-slow lint format clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[$(EXTRAS)]' $(PIP_EXTRA)
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/uavnav compare paper --out runs/demo --force

test: $(STAMP)
	$(BIN)/ruff check src tests bench
	$(BIN)/ruff format --check src tests bench
	$(BIN)/python -m pytest $(PARALLEL)

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow $(PARALLEL) --durations=25

lint: $(STAMP)
	$(BIN)/ruff check src tests bench

format: $(STAMP)
	$(BIN)/ruff format src tests bench
	$(BIN)/ruff check --fix src tests bench

clean:
	rm -rf $(VENV) runs .pytest_cache
