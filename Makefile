# The README's two commands: `make run` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
HOST ?= 127.0.0.1
PORT ?= 8000
# pytest-xdist workers of `make test` (tests/conftest.py groups a file's tests on one worker):
# two a core, as many tests wait (on a subprocess, a socket, a timer, the database) rather than
# compute, and a second worker a core computes meanwhile.
TEST_WORKERS ?= $(shell echo $$(( 2 * $$(nproc 2>/dev/null || echo 1) )))

.PHONY: run test lint lint-js bench clean

$(STAMP): pyproject.toml
	@echo "make: installing Shimcast and its dependencies into $(VENV) (first run: a few minutes) …"
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

## Set up, migrate the embedded SQLite database, load the demo fleet if empty, serve on :8000
## (make run PORT=8080 for another port; links in e-mails, webhooks and the calendar feed then
## point at that port unless SHIMCAST_PUBLIC_BASE_URL is set). exec: no shell between make and the server, which
## a Ctrl-C or SIGTERM stops quietly.
run: $(STAMP)
	@echo "make run: starting shimcast serve on $(HOST):$(PORT) …"
	exec env SHIMCAST_PUBLIC_READ=$${SHIMCAST_PUBLIC_READ:-true} SHIMCAST_PUBLIC_BASE_URL=$${SHIMCAST_PUBLIC_BASE_URL:-http://$(HOST):$(PORT)} $(BIN)/shimcast serve --host $(HOST) --port $(PORT) --demo-if-empty

## The whole suite. PostgreSQL tests run when TEST_DATABASE_URL is set (.ci/run sets it).
## The layering is checked first: import-linter's contracts (pyproject.toml) and, where the
## workspace's shared tools sit beside the clone (CI), its layering script; then mypy against its
## recorded baseline (tools/typecheck.py: strict for the core, may only shrink elsewhere).
test: $(STAMP) lint-js
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	if [ -f ../shared/tools/layering.py ]; then $(BIN)/python ../shared/tools/layering.py; fi
	$(BIN)/python tools/typecheck.py
	$(BIN)/pytest -n $(TEST_WORKERS) --dist loadgroup --no-loadscope-reorder

lint: $(STAMP) lint-js
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

## The dashboard's JavaScript lint: Biome, pinned in frontend/package.json and its lockfile,
## installed with `npm ci` on first use; skipped (saying so) on a machine without Node and npm.
lint-js:
	@if command -v npm >/dev/null 2>&1; then \
	  test -x frontend/node_modules/.bin/biome || npm ci --prefix frontend --no-audit --no-fund --loglevel=error; \
	  cd frontend && node_modules/.bin/biome lint --error-on-warnings static/js; \
	else \
	  echo "lint-js: Node/npm not found, JavaScript lint skipped"; \
	fi

clean:
	rm -rf $(VENV) shimcast.db shimcast.db-wal shimcast.db-shm
