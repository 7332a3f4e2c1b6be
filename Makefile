# hdgear: `make demo` and `make test` each create the virtual environment when it is missing.
VENV   ?= .venv
PYTHON ?= python3
PY      = $(VENV)/bin/python

.PHONY: demo test test-slow bench install clean

$(VENV)/.installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $@

install: $(VENV)/.installed

demo: $(VENV)/.installed
	$(VENV)/bin/hdgear build

test: $(VENV)/.installed
	$(PY) -m pytest

test-slow: $(VENV)/.installed
	$(PY) -m pytest -m slow

bench: $(VENV)/.installed
	$(PY) benchmarks/bench_solve.py
	$(PY) benchmarks/bench_check.py
	$(PY) benchmarks/bench_cad.py
	$(PY) benchmarks/bench_build.py

clean:
	rm -rf $(VENV) outputs/*/ .pytest_cache
