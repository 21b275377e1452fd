# egcs: the two set-up commands are `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test run bench learning lint clean

install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev]'
	touch $(STAMP)

test: install
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2

# The main job: train a shared DQN briefly on the paper's building, then compare it on
# ten held-out days with the heuristics and the base-line/n threshold.
RUN_DIR ?= runs/make-run
RUN_STEPS ?= 300000

run: install
	$(BIN)/egcs train --config paper --algo shared --steps $(RUN_STEPS) --out $(RUN_DIR)
	$(BIN)/egcs evaluate --config paper --policies naive,collective,eta,dqn:$(RUN_DIR) --seeds 0:10

bench: install
	$(BIN)/python benchmarks/bench_sim.py
	$(BIN)/python benchmarks/validate_uppeak.py

learning: install
	$(BIN)/python benchmarks/learning.py

lint: install
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
