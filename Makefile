# One-command entry points. Each target creates or reuses .venv and installs what it needs; the
# install is skipped when pyproject.toml has not changed since the last one (stamp file).
PY ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.tirdtrack-installed
EXTRAS ?= dev,sensors,train,video,robot
DEMO_OUT ?= runs/demo

.PHONY: demo test lint install bench fuzz clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e ".[$(EXTRAS)]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/tirdtrack demo --out $(DEMO_OUT)

test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest -q -p no:cacheprovider $(PYTEST_ARGS)

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

# The fuzz suite with a larger budget (CI runs it with 30 inputs per test): FUZZ_EXAMPLES inputs
# per test, outcome counts printed and written to FUZZ_REPORT (docs/robustness.md).
FUZZ_EXAMPLES ?= 400
FUZZ_REPORT ?= runs/fuzz_report.json
fuzz: $(STAMP)
	mkdir -p $(dir $(FUZZ_REPORT))
	TIRDTRACK_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) TIRDTRACK_FUZZ_REPORT=$(FUZZ_REPORT) \
		$(BIN)/python -m pytest -q -p no:cacheprovider tests/fuzz

bench: $(STAMP)
	$(BIN)/python -m benchmarks.run_all

clean:
	rm -rf runs results .pytest_cache .ruff_cache
