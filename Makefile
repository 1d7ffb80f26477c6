# Two commands on a fresh machine with only Python:
#   make run    set up .venv and run the paper's 2-D simulation (results and figures in out/paper-2d)
#   make test   set up .venv (with the test tools) and run the linters (ruff, the import-linter
#               contract of the layers) and the whole test suite
#   make test-fast  the linters and the tests outside the slow tiers (the inner loop)
#   make figures  regenerate the paper's figures and animations under docs/figures
#   make docs   set up .venv with the docs extra and build the site into site/ (strict)
#   make pages  write the generated reference pages (docs/scenario-reference.md, docs/cli.md,
#               docs/api.md's tables of names; it installs the docs extra, whose griffe reads them)
# `make run` installs the base package only (what the paper's cases need, figures included);
# `make test` installs every extra (pyproject.toml: flight, sweep, video, export, docs, test).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
TSTAMP := $(VENV)/.installed-test
DSTAMP := $(VENV)/.installed-docs
CSRC   := src/coopgvf/model/_core.h src/coopgvf/model/_avoid.h src/coopgvf/model/_core.c src/coopgvf/model/_rk4.c

.PHONY: run test test-fast lint figures docs pages clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# the install also compiles the C core (src/coopgvf/model/_core.*, _rk4.c, see setup.py) and byte-compiles
# the sources, so that no command pays for compiling them (PYTHONDONTWRITEBYTECODE may be set)
$(STAMP): pyproject.toml setup.py $(CSRC) | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	$(BIN)/python -m compileall -q src
	touch $@

$(TSTAMP): pyproject.toml setup.py $(CSRC) | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/python -m compileall -q src
	touch $@ $(STAMP)

# the docs extra (already there after the test install, which holds every extra)
$(DSTAMP): pyproject.toml setup.py $(CSRC) | $(BIN)/python
	test -f $(TSTAMP) -a $(TSTAMP) -nt pyproject.toml || $(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $@ $(STAMP)

run: $(STAMP)
	$(BIN)/coopgvf run paper-2d --out out/paper-2d --force

lint: $(TSTAMP)
	$(BIN)/ruff check src tests
	$(BIN)/lint-imports --no-cache

# The test tiers are the markers registered in pyproject.toml: `make test` runs every test (it is
# CI's command) and lists the slowest; `make test-fast` leaves the tiers out (tests/test_markers.py
# checks that FAST names exactly the registered ones)
FAST := not slow and not docs and not browser and not dask and not video

test: $(TSTAMP)
	$(BIN)/ruff check src tests
	$(BIN)/lint-imports --no-cache
	$(BIN)/python -m pytest --durations=15

test-fast: $(TSTAMP)
	$(BIN)/ruff check src tests
	$(BIN)/lint-imports --no-cache
	$(BIN)/python -m pytest -m "$(FAST)" --durations=5

# Regenerate the figures and animations of the paper's two cases committed under docs/figures
# (drawn into out/docs-figures, then copied: coopgvf never replaces a file it did not write,
# and the committed ones came from git)
figures: $(STAMP)
	$(BIN)/coopgvf run paper-2d --out out/paper-2d --force --quiet
	$(BIN)/coopgvf run paper-3d --out out/paper-3d --force --quiet
	mkdir -p out/docs-figures
	$(BIN)/coopgvf animate out/paper-2d --fps 10 --out out/docs-figures/paper-2d.gif
	$(BIN)/coopgvf animate out/paper-3d --fps 10 --out out/docs-figures/paper-3d.gif
	$(BIN)/coopgvf field circle --out out/docs-figures/field-figure1.png
	$(BIN)/coopgvf field paper-2d --theta 0.7 --out out/docs-figures/field-paper-2d.png
	$(BIN)/coopgvf field lemniscate --theta 0.7 --out out/docs-figures/field-lemniscate.png
	cp out/paper-2d/figures/summary.png docs/figures/paper-2d-summary.png
	cp out/paper-3d/figures/summary.png docs/figures/paper-3d-summary.png
	cp out/docs-figures/*.gif out/docs-figures/*.png docs/figures/

pages: $(DSTAMP)
	$(BIN)/python docs/gen_pages.py

docs: $(DSTAMP)
	$(BIN)/python docs/gen_pages.py
	$(BIN)/python -m mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) out build site src/*.egg-info src/coopgvf/model/*.so
