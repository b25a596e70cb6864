# Quick start: `make demo` runs the main job, `make test` runs the test suite.
# Each target bootstraps .venv with the pinned dependencies on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

$(STAMP): requirements.lock pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.lock
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

.PHONY: venv demo test validate bench clean
venv: $(STAMP)

demo: $(STAMP)
	$(PY) -m auvsim.training.pipeline --out out/pipeline

test: $(STAMP)
	$(VENV)/bin/ruff check auvsim train experiments tests benchmarks generate.py
	$(VENV)/bin/ruff format --check auvsim train experiments tests benchmarks generate.py
	$(PY) -m pytest -q tests

validate: $(STAMP)
	$(PY) -m auvsim.dynamics.validate remus100_fossen

bench: $(STAMP)
	$(PY) benchmarks/bench_dynamics.py
	$(PY) benchmarks/bench_generate.py
	$(PY) benchmarks/bench_training.py

clean:
	rm -rf $(VENV) out
