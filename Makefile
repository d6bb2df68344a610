# The README's two commands: `make demo` and `make test`. Each sets up .venv on first use.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
# .installed: what runs (`make demo`); .installed-dev: that plus the [dev] extra (tests, lint; it includes [ray]).
STAMP := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev

.PHONY: setup demo test test-fast lint format bench clean

setup: $(DEV_STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh $(PYTHON) $(VENV)
	touch $(STAMP)

$(DEV_STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh $(PYTHON) $(VENV) dev
	touch $(STAMP) $(DEV_STAMP)

demo: $(STAMP)
	$(BIN)/rfgrasp run single_target --seed 0 --rerun runs/demo.rrd

lint: $(DEV_STAMP)
	$(BIN)/ruff check rfgrasp_bt skills sim tests benchmarks scripts
	$(BIN)/ruff format --check rfgrasp_bt skills sim tests benchmarks scripts
	$(BIN)/mypy  # the files of [tool.mypy] in pyproject.toml

format: $(DEV_STAMP)
	$(BIN)/ruff format rfgrasp_bt skills sim tests benchmarks scripts
	$(BIN)/ruff check --fix rfgrasp_bt skills sim tests benchmarks scripts

test: $(DEV_STAMP) lint
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup

test-fast: $(DEV_STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup -m "not slow"

bench: $(DEV_STAMP)
	for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
