# Set-up is two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test wheel-test lint bench fuzz notebooks clean

$(STAMP): pyproject.toml setup.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p out
	$(BIN)/reactionless plan planar_table1 --out out/planar_table1.npz
	$(BIN)/reactionless check out/planar_table1.npz
	$(BIN)/reactionless plot out/planar_table1.npz --out out/planar_table1.png
	$(BIN)/reactionless replay out/planar_table1.npz --html out/planar_table1.html
	@echo "figure: $(CURDIR)/out/planar_table1.png"
	@echo "replay: $(CURDIR)/out/planar_table1.html (open it in a browser)"

test: $(STAMP)
	$(BIN)/ruff check reactionless_pin tests benchmarks fuzz
	$(BIN)/ruff format --check reactionless_pin tests benchmarks fuzz
	$(BIN)/python -m pytest -q -n 2

# The built wheel in a fresh venv outside the checkout: plans, checks, a notebook (a few minutes).
wheel-test:
	PYTHON=$(PYTHON) bash .ci/wheel-test

# Execute the notebooks in place, in a fresh kernel of this venv, and store their outputs
# (minutes of CPU; commit the notebooks afterwards). tests/test_notebooks.py checks that the
# stored notebooks carry the outputs of such a run.
notebooks: $(STAMP)
	$(BIN)/python -m tests.test_notebooks

lint: $(STAMP)
	$(BIN)/ruff check --fix reactionless_pin tests benchmarks
	$(BIN)/ruff format reactionless_pin tests benchmarks

fuzz: $(STAMP)
	$(BIN)/python fuzz/fuzz_scenario.py --count 10000
	$(BIN)/python fuzz/fuzz_trajectory.py --count 10000

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[bench]'
	$(BIN)/python benchmarks/latency.py --suite-count 50 --suite-seed 0 1
	$(BIN)/python benchmarks/plan.py
	$(BIN)/python benchmarks/plan.py --search-only
	$(BIN)/python benchmarks/compare_toppra.py
	$(BIN)/python benchmarks/compare_toppra.py --scenario planar_table1 --out benchmarks/results/toppra_planar_table1.md
	$(BIN)/python benchmarks/quality.py
	$(BIN)/python benchmarks/clearance.py
	$(BIN)/python benchmarks/compare_ompl.py
	$(BIN)/python benchmarks/compare_ompl.py --control acceleration --out benchmarks/results/ompl_acceleration.md
	$(BIN)/python benchmarks/compare_ompl.py --seeds 5 --budget 120 --out benchmarks/results/ompl_long.md
	$(BIN)/python benchmarks/compare_drake.py
	$(BIN)/python benchmarks/batch_dask.py
	$(BIN)/python benchmarks/servicer.py --count 10 --seed 0
	rm -rf out/robust-suite && $(BIN)/reactionless generate --count 12 --seed 0 --out out/robust-suite
	$(BIN)/python benchmarks/robust_plans.py --slack 0.15 --samples 500 --seed 0 --suite out/robust-suite
	mkdir -p out && rm -rf out/suite-0 && $(BIN)/reactionless generate --count 50 --seed 0 --out out/suite-0
	$(BIN)/python benchmarks/suite.py out/suite-0 --workers 2 --markdown benchmarks/results/suite.md
	rm -rf out/suite-1 && $(BIN)/reactionless generate --count 50 --seed 1 --out out/suite-1
	$(BIN)/python benchmarks/suite.py out/suite-1 --workers 2 --markdown benchmarks/results/suite_second.md
	$(BIN)/python benchmarks/report.py

clean:
	rm -rf $(VENV) out build dist *.egg-info
