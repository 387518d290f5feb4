# make test:  create .venv if needed, install the project, run the whole test suite (CI).
# make check: the fast tier (no end-to-end runs, notebooks or wheel build): under 90 s.
# make docs: build the documentation site into build/site (strict, offline).
# make run:  create .venv if needed, install, run the default optimisation (baseline population;
#            results and figures under outputs/).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp

.PHONY: test check run bench docs install clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# One pytest process on two workers. The tests that share one finished run (xdist_group
# "finished_run") go to one worker, so that its optimisation runs once (--dist loadgroup).
test: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadgroup
	$(MAKE) docs

# The documentation site (mkdocs.yml), built offline and strictly: any warning fails.
docs: $(STAMP)
	$(PY) -m mkdocs build --strict --site-dir build/site

check: $(STAMP)
	$(PY) -m pytest -q -n 2 -m "not slow"

run: $(STAMP)
	$(PY) -m jaxarrival.optimize

bench: $(STAMP)
	$(PY) scripts/bench_evaluate.py
	$(PY) scripts/bench_optimize.py
	$(PY) scripts/bench_scale.py
	$(PY) scripts/bench_search.py

clean:
	rm -rf $(VENV) outputs multirun .pytest_cache build dist
