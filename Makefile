# make test: create .venv if needed, install the project, run the whole test suite.
# make run:  create .venv if needed, install, run the default optimisation (baseline population;
#            results and figures under outputs/).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: test run bench install clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

run: $(STAMP)
	$(PY) -m jaxarrival.optimize

bench: $(STAMP)
	$(PY) scripts/bench_evaluate.py
	$(PY) scripts/bench_optimize.py
	$(PY) scripts/bench_scale.py

clean:
	rm -rf $(VENV) outputs multirun .pytest_cache
