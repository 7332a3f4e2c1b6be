# hdgear: `make demo` and `make test` each create the virtual environment when it is missing.
VENV   ?= .venv
PYTHON ?= python3
PY      = $(VENV)/bin/python

.PHONY: demo test test-e2e test-all test-slow test-sweep bench install clean

$(VENV)/.installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,study]"
	touch $@

install: $(VENV)/.installed

demo: $(VENV)/.installed
	$(VENV)/bin/hdgear build

# the fast suite: every module, about 5 minutes on 2 cores, one pytest-xdist worker per core (README: "Development")
test: $(VENV)/.installed
	$(PY) -m pytest -n auto

# the end-to-end build of the default design through the CLI, files re-imported
test-e2e: $(VENV)/.installed
	$(PY) -m pytest -m e2e

# everything: the fast suite, the end-to-end build, more designs and CLI builds, the long sweeps
test-all: $(VENV)/.installed
	$(PY) -m pytest -n auto -m "slow or not slow"

test-slow: $(VENV)/.installed
	$(PY) -m pytest -n auto -m slow

# issue 14's 500-design sweep alone: check, build and re-read every file, two designs at a time
test-sweep: $(VENV)/.installed
	$(PY) -m pytest -m slow -n 2 tests/test_sweep_builds.py

bench: $(VENV)/.installed
	$(PY) benchmarks/bench_solve.py
	$(PY) benchmarks/bench_check.py
	$(PY) benchmarks/bench_cad.py
	$(PY) benchmarks/bench_build.py

clean:
	rm -rf $(VENV) outputs/*/ .pytest_cache
