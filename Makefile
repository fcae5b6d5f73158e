# Two commands on a fresh machine: `make run` and `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test lint bench baselines warm clean

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	$(VENV)/bin/sasslab warm
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/sasslab train soccer QS --agent study_assets/reference/soccer/qs_shift_mirror.py

test: $(STAMP)
	$(VENV)/bin/ruff check app worker benchmarks tests
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports
	$(VENV)/bin/pytest

bench: $(STAMP)
	$(VENV)/bin/sasslab bench

baselines: $(STAMP)
	$(VENV)/bin/sasslab baselines

clean:
	rm -rf $(VENV)
