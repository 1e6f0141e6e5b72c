# The two commands (see README):  make run   |   make test-all (the complete suite, .ci/run)
# make test is the fast suite: the checks marked slow (the reproduction end to end, the
# engine matrix, the full-size datasets) are left to make test-all.
# Both create the virtual environment on first use.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
# Extra pip arguments, e.g. PIP_ARGS="--extra-index-url https://download.pytorch.org/whl/cpu"
PIP_ARGS ?=
ARGS ?=

.PHONY: run simulate test test-all bench venv clean

$(VENV)/.installed: pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q $(PIP_ARGS) -e '.[dev]'
	@touch $@

venv: $(VENV)/.installed

run: $(VENV)/.installed
	$(PY) scripts/train.py $(ARGS)

simulate: $(VENV)/.installed
	$(PY) scripts/simulate.py $(ARGS)

# One test process per core (at most 4), a test file to a process so that the shared
# session fixtures are built once; tests/conftest.py gives each process its share of
# threads. ARGS="-n0" runs the suite in this one process.
TEST_PROCS ?= auto
test: $(VENV)/.installed
	$(PY) -m ruff check .
	$(PY) -m pytest -n $(TEST_PROCS) --maxprocesses 4 --dist loadfile $(ARGS)

test-all: $(VENV)/.installed
	$(PY) -m ruff check .
	$(PY) -m pytest -n $(TEST_PROCS) --maxprocesses 4 --dist loadfile -m "" $(ARGS)

bench: $(VENV)/.installed
	$(PY) -m benchmarks $(or $(ARGS),all)

clean:
	rm -rf $(VENV) .cache .pytest_cache .ruff_cache
