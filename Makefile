# Two entry points for a new user (see README): `make lab` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed
OUT    ?= dist

.PHONY: lab test lint unit install node chromium student slides grade clean graph

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[test]'
	touch $(STAMP)

# Node tools pinned in package-lock.json (configurable-http-proxy for the hub, axe-core for the accessibility
# tests), installed into ./node_modules. Needs node and npm; as root they come from Debian when missing.
NODE_STAMP = node_modules/.installed
$(NODE_STAMP): package.json package-lock.json
	@if ! command -v npm >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm >/dev/null; \
	  else echo "error: npm is missing (install Node.js 20 or newer)"; exit 1; fi; \
	fi
	npm ci --no-audit --no-fund --loglevel=error
	touch $(NODE_STAMP)

node: $(NODE_STAMP)

install: $(STAMP) $(NODE_STAMP)

lab: $(STAMP)
	$(BIN)/lecture12 lab $(if $(NO_BROWSER),--no-browser)

# Debian's Chromium for the browser tests; needs root and apt. Without it those tests skip (fail under CI).
chromium:
	@if [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	      || echo "note: could not install chromium; browser tests will skip"; \
	  else echo "note: /usr/bin/chromium missing (apt-get install chromium as root); browser tests will skip"; fi; \
	fi

lint: $(STAMP)
	$(BIN)/ruff check
	$(BIN)/ruff format --check

test: $(STAMP) $(NODE_STAMP) chromium lint
	$(BIN)/python -m pytest

student: $(STAMP)
	$(BIN)/lecture12 student $(OUT)/student

slides: $(STAMP)
	$(BIN)/lecture12 slides $(OUT)/slides

# Grade a class: make grade SUBMISSIONS=path/to/submissions OUT=path/to/grades
grade: $(STAMP)
	@if [ -z "$(SUBMISSIONS)" ]; then echo "usage: make grade SUBMISSIONS=DIR OUT=OUTDIR"; exit 2; fi
	$(BIN)/lecture12 grade $(SUBMISSIONS) --out $(OUT)

clean:
	rm -rf $(VENV) $(OUT) test-artifacts

# The import diagram in DEVELOPERS.md, regenerated from the real imports (tests/test_imports.py checks it)
graph: $(STAMP)
	$(BIN)/python tools/import_graph.py --write
