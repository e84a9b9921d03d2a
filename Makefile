# armguard: `make demo` and `make test` set up .venv on first use (python3 only), then run.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.armguard-installed

.PHONY: demo test test-fast durations lint setup clean bench figures validation docs

setup: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --upgrade pip
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/armguard check
	$(BIN)/armguard compare fig4_7
	$(BIN)/armguard run fig4_7 --html
	@echo "open out/fig4_7/playback.html in a browser: the run in meshcat, offline"

BENCH_STAMP := $(VENV)/.armguard-bench-installed

# the peers (pink, daqp, proxsuite, quadprog, qpsolvers) are in the bench extra
$(BENCH_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev,bench]'
	@touch $(BENCH_STAMP)

# every committed benchmarks/results/*.md but the validation, regenerated (about 25 minutes on
# 2 cores)
bench: $(BENCH_STAMP)
	cd benchmarks && for s in tick realtime scaling collision peers local_scenarios robustness global_planning playback long_run; do \
	  ../$(BIN)/python $$s.py || exit 1; done
	cd benchmarks && ../$(BIN)/python sweeps.py step-size && ../$(BIN)/python sweeps.py scaling

# the random validation of both on-line forms on both thesis arms (about 75 minutes on 2 cores;
# resumable: make validation RESUME=--resume)
validation: $(STAMP)
	cd benchmarks && ../$(BIN)/python sweeps.py validation --count 1000 --method single-step $(RESUME) \
	  && ../$(BIN)/python sweeps.py validation --count 500 --method local $(RESUME)

PY_SOURCES := robots avoidance controllers tests benchmarks

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check $(PY_SOURCES)

test: lint
	$(BIN)/python -m pytest -n 2 --dist worksteal --durations=25

# the inner loop (<= 2 minutes on 2 cores): no test recorded over 1 s in tests/data/durations.json,
# no browser or network, a tenth of the property examples (tests/fast.py); make test runs all
test-fast: lint
	ARMGUARD_PROPERTY_SCALE=0.1 $(BIN)/python -m pytest -n 2 --dist worksteal --fast -q

# the durations record test-fast chooses from, from a full run
durations: $(STAMP)
	$(BIN)/python -m pytest -n 2 --dist worksteal -q --record-durations tests/data/durations.json

# the documentation (Sphinx, MyST pages, API from the docstrings): warnings are errors
docs: $(STAMP)
	$(BIN)/python -m sphinx -E -W --keep-going -q -b html docs docs/_build/html
	@echo "open docs/_build/html/index.html"

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache *.egg-info

# the thesis's figures as armguard reproduces them, committed under docs/figures/
figures: $(STAMP)
	mkdir -p docs/figures
	for s in fig4_5 fig4_6 fig4_7 fig4_8 fig4_12 moving_wall; do \
	  $(BIN)/armguard run $$s --out out/figures --no-progress > /dev/null && \
	  cp out/figures/$$s/path.png docs/figures/$$s.png; done
	$(BIN)/armguard compare fig4_7 --out out/figures > /dev/null
	cp out/figures/fig4_7/compare.png docs/figures/fig4_7_compare.png
