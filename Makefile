# Two commands on a fresh machine with only Python:
#   make run    set up .venv and run the paper's 2-D simulation (results and figures in out/paper-2d)
#   make test   set up .venv (with the test tools) and run the linter and the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
TSTAMP := $(VENV)/.installed-test

.PHONY: run test lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(TSTAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(STAMP)

run: $(STAMP)
	$(BIN)/coopgvf run paper-2d --out out/paper-2d --force

lint: $(TSTAMP)
	$(BIN)/ruff check src tests

test: $(TSTAMP)
	$(BIN)/ruff check src tests
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) out build src/*.egg-info
