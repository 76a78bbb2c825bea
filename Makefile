# GearWatch: `make run` and `make test` do all set-up on a fresh machine.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test test-all bench lint validate screenshots chromium clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	@$(BIN)/gearwatch library build || echo "reference library not built: diagnoses report condition unknown" >&2
	MALLOC_ARENA_MAX=2 $(BIN)/gearwatch serve --host 127.0.0.1 --port 8000

# Debian's chromium for the Playwright browser tests (never a browser download).
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing Debian's chromium for browser tests"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }

test: $(STAMP) chromium
	$(BIN)/python -m pytest -q --durations=25

test-all: $(STAMP) chromium
	$(BIN)/python -m pytest -q -m ''

bench: $(STAMP)
	@for f in bench/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# A screenshot of every dashboard page at 1280x800 and at 390 px width, under var/screenshots/.
screenshots: $(STAMP) chromium
	GEARWATCH_SCREENSHOT_DIR=var/screenshots $(BIN)/python -m pytest -q tests/frontend \
	  -k "layout_fits or mesh_marker_at_its_teeth or alarm_asset_above or accepted_and_rejected"

lint: $(STAMP)
	$(BIN)/ruff check app simulator diagnostics tests bench

validate: $(STAMP)
	$(BIN)/python bench/validate.py

clean:
	rm -rf $(VENV) var build *.egg-info
