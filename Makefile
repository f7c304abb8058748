# Two entry points for a new user (see README): `make lab` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed
OUT    ?= dist

.PHONY: lab test lint unit install chromium student slides clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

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

test: $(STAMP) chromium lint
	$(BIN)/python -m pytest

student: $(STAMP)
	$(BIN)/lecture12 student $(OUT)/student

slides: $(STAMP)
	$(BIN)/lecture12 slides $(OUT)/slides

clean:
	rm -rf $(VENV) $(OUT) test-artifacts
