# armguard: `make demo` and `make test` set up .venv on first use (python3 only), then run.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.armguard-installed

.PHONY: demo test lint setup clean bench

setup: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev,viz]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/armguard check
	$(BIN)/armguard compare fig4_7
	$(BIN)/armguard run fig4_7

bench: $(STAMP)
	cd benchmarks && ../$(BIN)/python global_planning.py && ../$(BIN)/python local_scenarios.py

lint: $(STAMP)
	$(BIN)/ruff check .

test: lint
	$(BIN)/python -m pytest -n 2

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache *.egg-info
