# Two entry points for a new user (see README): `make lab` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed
COURSE_STAMP = $(VENV)/.installed-course
OUT    ?= dist

.PHONY: lab test lint unit install node chromium bubblewrap podman student slides grade clean graph hub hub-env

# `make lab`: the course and what it needs at run time, nothing else (a student's Lab shows the course, not
# our test tools: no nbgrader panel, no playwright). `make test` and `make install` add the test tools.
# Quiet: one line per step; pip's own output goes to $(VENV)/install.log, shown only if a step fails.
INSTALL_LOG = $(VENV)/install.log
$(COURSE_STAMP): pyproject.toml
	@echo "lecture12 [1/3] virtual environment: $(VENV)"
	@[ -x $(BIN)/python ] || $(PYTHON) -m venv $(VENV)
	@echo "lecture12 [2/3] updating pip"
	@$(BIN)/python -m pip install --upgrade pip > $(INSTALL_LOG) 2>&1 || { tail -40 $(INSTALL_LOG); exit 1; }
	@echo "lecture12 [3/3] installing the course and JupyterLab (3-10 minutes the first time; log: $(INSTALL_LOG))"
	@$(BIN)/python -m pip install -e . >> $(INSTALL_LOG) 2>&1 || { tail -40 $(INSTALL_LOG); exit 1; }
	@touch $(COURSE_STAMP)

$(STAMP): pyproject.toml
	[ -x $(BIN)/python ] || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[test]'
	touch $(STAMP) $(COURSE_STAMP)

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

lab: $(COURSE_STAMP)
	@echo "lecture12: starting JupyterLab on chapter 0"
	@$(BIN)/lecture12 lab $(if $(NO_BROWSER),--no-browser)

# Debian's Chromium for the browser tests; needs root and apt. Without it those tests skip (fail under CI).
chromium:
	@if [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
	      || echo "note: could not install chromium; browser tests will skip"; \
	  else echo "note: /usr/bin/chromium missing (apt-get install chromium as root); browser tests will skip"; fi; \
	fi

# Debian's bubblewrap: `lecture12 grade` runs student code only inside its sandboxes (and refuses without
# it). As root it is installed when missing; otherwise install it yourself (apt-get install bubblewrap).
bubblewrap:
	@if [ ! -x /usr/bin/bwrap ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq bubblewrap >/dev/null; \
	  else echo "error: /usr/bin/bwrap missing: apt-get install bubblewrap (lecture12 grade needs it)"; exit 1; fi; \
	fi

# Debian's podman, mmdebstrap and runc: tests/test_images.py builds deploy/Dockerfile's images with them (as
# root; no Docker daemon or image registry needed). Installed when missing, as root; otherwise the test skips.
podman:
	@if ! command -v podman >/dev/null || ! command -v mmdebstrap >/dev/null || ! command -v runc >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
	      podman mmdebstrap runc uidmap fuse-overlayfs >/dev/null) || echo "note: could not install podman; the image tests will skip"; \
	  else echo "note: podman/mmdebstrap missing (apt-get install podman mmdebstrap runc as root); the image tests will skip"; fi; \
	fi

# The class's environment for `lecture12 hub`: students' servers run as their own Unix users, who cannot
# enter root's home (where pyenv's python lives). So: a venv from the system's python3 under HUB_HOME, with
# the course installed from this checkout (not editable: the files are copied, world-readable), and the
# pinned node tools. The quiz bank goes in without its key (the hub's quiz service checks the answers).
# Rebuilt when the package, the notebooks or the pins change.
HUB_HOME   ?= /opt/lecture12-hub
HUB_PYTHON ?= /usr/bin/python3
HUB_STAMP   = $(HUB_HOME)/.installed
$(HUB_STAMP): pyproject.toml setup.py package.json package-lock.json $(shell find lecture12 notebooks -type f -not -path '*/__pycache__/*' 2>/dev/null)
	@test -x $(HUB_PYTHON) || { echo "error: $(HUB_PYTHON) missing (apt-get install python3 python3-venv)"; exit 1; }
	umask 022; mkdir -p $(HUB_HOME) && chmod 755 $(HUB_HOME)
	umask 022; [ -x $(HUB_HOME)/venv/bin/python ] || $(HUB_PYTHON) -m venv $(HUB_HOME)/venv
	umask 022; $(HUB_HOME)/venv/bin/python -m pip install --quiet --upgrade pip
	rm -rf build  # a stale build/ would put deleted files in the install
	umask 022; LECTURE12_QUIZ_KEY=service $(HUB_HOME)/venv/bin/python -m pip install --quiet '.[hub]'
	umask 022; cp package.json package-lock.json $(HUB_HOME)/ && npm ci --prefix $(HUB_HOME) --no-audit --no-fund --loglevel=error
	chmod -R a+rX $(HUB_HOME)/venv $(HUB_HOME)/node_modules
	touch $(HUB_STAMP)

hub-env: $(HUB_STAMP)

# A hub for a quick try: 3 demo students (pass HUB_ARGS="--roster FILE --instructor NAME" for a class)
HUB_ARGS ?= --demo 3
hub: $(STAMP) $(NODE_STAMP) $(HUB_STAMP)
	$(BIN)/lecture12 hub $(HUB_ARGS)

lint: $(STAMP)
	$(BIN)/ruff check
	$(BIN)/ruff format --check

test: $(STAMP) $(NODE_STAMP) chromium bubblewrap podman lint $(if $(filter 0,$(shell id -u)),hub-env)
	$(BIN)/python -m pytest -m "slow or not slow" --durations=25  # every test; plain `pytest` skips the slow ones

student: $(COURSE_STAMP)
	$(BIN)/lecture12 student $(OUT)/student

slides: $(COURSE_STAMP)
	$(BIN)/lecture12 slides $(OUT)/slides

# Grade a class: make grade SUBMISSIONS=path/to/submissions OUT=path/to/grades
grade: $(COURSE_STAMP)
	@if [ -z "$(SUBMISSIONS)" ]; then echo "usage: make grade SUBMISSIONS=DIR OUT=OUTDIR"; exit 2; fi
	$(BIN)/lecture12 grade $(SUBMISSIONS) --out $(OUT)

clean:
	rm -rf $(VENV) $(OUT) test-artifacts

# The import diagram in DEVELOPERS.md, regenerated from the real imports (tests/test_imports.py checks it)
graph: $(STAMP)
	$(BIN)/python tools/import_graph.py --write
