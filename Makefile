# egcs: the two set-up commands are `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test test-ray compiled test-compiled wheel-check run bench learning models lint clean

install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[dev]'
	touch $(STAMP)

test: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -n 2
	$(MAKE) --no-print-directory wheel-check
	$(MAKE) --no-print-directory test-compiled

# The optional compiled build (setup.py: the simulator core and the heuristics compiled
# by mypyc from the same sources), installed, not editable, into a venv of its own. The
# tests then run against it: the pure-Python source is the reference it must equal.
VENV_COMPILED := .venv-compiled
COMPILED_STAMP := $(VENV_COMPILED)/.installed

$(COMPILED_STAMP): pyproject.toml setup.py _build/backend.py MANIFEST.in constraints.txt \
		$(shell git ls-files egcs baselines)
	test -x $(VENV_COMPILED)/bin/python || $(PYTHON) -m venv $(VENV_COMPILED)
	EGCS_COMPILE=1 PIP_CONSTRAINT=$(CURDIR)/constraints.txt $(VENV_COMPILED)/bin/python -m pip \
		install --quiet --disable-pip-version-check '.[dev]'
	rm -rf build
	touch $@

compiled: $(COMPILED_STAMP)

# pytest's own script, not `python -m`, so that the checkout's sources stay off sys.path
test-compiled: compiled
	EGCS_EXPECT_COMPILED=1 $(VENV_COMPILED)/bin/pytest -n 2 -p no:cacheprovider

# Ray RLlib pins its own gymnasium, so the optional clients (Ray, TorchRL) get a venv of
# their own.
VENV_RAY := .venv-ray

test-ray:
	test -x $(VENV_RAY)/bin/python || $(PYTHON) -m venv $(VENV_RAY)
	$(VENV_RAY)/bin/python -m pip install --quiet --disable-pip-version-check \
		-c constraints-ray.txt -e '.[ray,torchrl]' pytest
	EGCS_RAY_TESTS=1 $(VENV_RAY)/bin/python -m pytest tests/test_ray.py tests/test_marl_clients.py \
		-p no:cacheprovider

MODELS := $(basename $(notdir $(wildcard baselines/dqn/models/*.pt)))

# What users get: build the wheel, install it (not editable) into a fresh venv, and run
# the command from a folder outside the checkout, so bundled configs and the shipped
# models must ship inside it.
wheel-check: install
	@set -e; rm -rf build; tmp=$$(mktemp -d); trap 'rm -rf "$$tmp" "$(CURDIR)/build"' EXIT; \
	$(BIN)/python -m pip wheel --quiet --disable-pip-version-check --no-deps -w "$$tmp" . ; \
	$(PYTHON) -m venv "$$tmp/venv"; \
	"$$tmp/venv/bin/python" -m pip install --quiet --disable-pip-version-check \
		-c constraints.txt "$$tmp"/egcs-*.whl; \
	cd "$$tmp" && "$$tmp/venv/bin/egcs" configs && \
	"$$tmp/venv/bin/egcs" simulate --config paper --policy naive --seed 0 --json > day.json && \
	"$$tmp/venv/bin/egcs" replay --config paper --policy naive --window 08:30-09:00 --out day.html && \
	grep -q 'EgcsFrames' day.html && grep -q 'egcs-replay/1' day.html && \
	"$$tmp/venv/bin/python" -c "import json; m = json.load(open('day.json')); \
	assert m['delivered'] == m['passengers'] > 0, m; print('wheel-check: simulate delivered', m['delivered'])" && \
	"$$tmp/venv/bin/python" -c "from baselines.policy import shipped_models as s; \
	from egcs.config import bundled_configs as c; \
	assert sorted(s()) == sorted('$(MODELS)'.split()) and set(c()) <= set(s()), (s(), c()); \
	print('wheel-check: shipped models', *s())"

# The main job: train a shared DQN briefly on the four-car office, then compare it on ten
# held-out days with the heuristics, the shipped model and the base-line/n threshold.
RUN_DIR ?= runs/make-run
RUN_STEPS ?= 150000
# the shipped office_4car runs' settings (benchmarks/learning.py TARGETS), but with the
# gradient steps beside the stepping, on both cores (DQNConfig.overlap)
RUN_ARGS ?= --set env.reward=waiting --hp observation=group_lean --hp "hidden=[512, 512]" \
	--hp tail_s=60

run: install
	$(BIN)/egcs train --config office_4car --algo shared --steps $(RUN_STEPS) --out $(RUN_DIR) \
		$(RUN_ARGS)
	$(BIN)/egcs evaluate --config office_4car --seeds 0:10 --against eta \
		--policies naive,collective,eta,dqn:$(RUN_DIR),dqn:office_4car

bench: install compiled
	$(BIN)/python benchmarks/bench_sim.py --compiled $(VENV_COMPILED)/bin/python
	$(BIN)/python benchmarks/validate_uppeak.py

# The README's learning table: the shipped models against the heuristics on held-out days.
learning: install
	$(BIN)/python benchmarks/learning.py

# Retrain every shipped model from scratch (deterministic) and ship it into the package.
models: install
	$(BIN)/python benchmarks/learning.py --train --ship --out runs/models

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) $(VENV_RAY) $(VENV_COMPILED) .pytest_cache .ruff_cache .hypothesis
