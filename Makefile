# Two entry points: `make repro` runs the pipeline (default profile), `make test` runs the tests.
# Both create the virtual environment .venv from pyproject.toml when it is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: repro test lint env clean-env

env: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# params check first: `dvc repro` alone re-runs only stages whose declared params changed, so an
# unknown or misspelt key (e.g. drifters.max_gap_h) would pass unreported when no stage re-runs
repro: $(STAMP)
	$(BIN)/leeway params check params.yaml
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc repro

# both cores (pytest-xdist, one test file per worker at a time: module fixtures are built once) and
# the slowest tests named, so that a test heading for the 5-minute budget is seen
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 --dist loadfile --durations=25

clean-env:
	rm -rf $(VENV)

lint: $(STAMP)
	$(BIN)/ruff check .
