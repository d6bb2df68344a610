# The README's two commands: `make demo` and `make test`. Each sets up .venv on first use.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-fast lint format bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh $(PYTHON) $(VENV)
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/rfgrasp run trees/single_target.yaml --seed 0 --rerun runs/demo.rrd

lint: $(STAMP)
	$(BIN)/ruff check rfgrasp_bt skills sim tests benchmarks
	$(BIN)/ruff format --check rfgrasp_bt skills sim tests benchmarks

format: $(STAMP)
	$(BIN)/ruff format rfgrasp_bt skills sim tests benchmarks
	$(BIN)/ruff check --fix rfgrasp_bt skills sim tests benchmarks

test: $(STAMP) lint
	$(BIN)/python -m pytest -q

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
