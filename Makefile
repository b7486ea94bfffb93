# pinswarm — the two entry points are `make demo` and `make test` (see README).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup demo test lint format clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	$(PY) -m pinswarm.kernels >/dev/null  # compile the tick kernels into their cache once
	touch $(STAMP)

setup: $(STAMP)

## Set up and run the default scenario (paper-navigation) in-process; the record lands in runs/demo
## (--force: a second `make demo` replaces the record of the first).
demo: $(STAMP)
	$(VENV)/bin/pinswarm simulate paper-navigation --out runs/demo --force --rerun

## Lint, then the whole test suite: two worker processes (pytest-xdist), each test module on one worker
## (--dist loadfile: a module's gateway, mission and recorded runs are made once, by the worker running it).
test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/pytest -q -n 2 --dist loadfile

lint: $(STAMP)
	$(VENV)/bin/ruff check .

format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
