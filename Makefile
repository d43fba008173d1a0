# Magic Mirror. `make run` and `make test` each do everything from a clean clone.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev
TRAIN_STAMP := $(VENV)/.installed-train
MODELS_STAMP := $(VENV)/.models
WEB := clients/web
WEB_STAMP := $(WEB)/node_modules/.installed
WEB_DIST := $(WEB)/dist/index.html
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: setup native models web web-types browser validator proto run test test-fast bench train lint clean

setup: $(STAMP)

# What serving needs (`make run`): no torch, no test stack. Training adds torch, testing adds both.
# pip compiles the loops in magicmirror/*/*.pyx (Cython, a build-time dependency only) in place.
$(STAMP): pyproject.toml $(wildcard magicmirror/*/*.pyx)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e .
	touch $@

# The compiled loops in place, for a checkout that runs on another checkout's venv (a git worktree):
# `pip install -e .` builds them only in the checkout it installs.
native:
	$(PY) -c "from setuptools import setup; setup(script_args=['build_ext', '--inplace'])"

$(DEV_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

$(TRAIN_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[train]'
	touch $@

models: $(MODELS_STAMP)

$(MODELS_STAMP): $(STAMP) magicmirror/assets/fetch.py
	$(PY) -m magicmirror.cli.main models fetch
	$(PY) -m magicmirror.cli.main pack build-ict --if-present
	touch $@

proto: $(DEV_STAMP)
	$(PY) -m magicmirror.protogen

web:
	@if [ -f $(WEB)/package.json ]; then $(MAKE) --no-print-directory $(WEB_DIST); fi

$(WEB_STAMP): $(WEB)/package.json
	cd $(WEB) && npm ci --no-audit --no-fund --loglevel=error
	touch $@

$(WEB_DIST): $(WEB_STAMP) $(shell find $(WEB)/src $(WEB)/index.html proto -type f 2>/dev/null)
	cd $(WEB) && npm run build --silent

# The browser's generated types: the gateway's OpenAPI schema -> src/gen/openapi.ts, proto/ -> src/gen/.
web-types: setup $(WEB_STAMP)
	$(PY) -m services.gateway.openapi_export $(WEB)/openapi.json
	cd $(WEB) && npm run gen --silent

# The Khronos glTF validator (npm gltf-validator) the GLB tests run.
VALIDATOR := tools/gltf-validate
validator: $(VALIDATOR)/node_modules/.installed

$(VALIDATOR)/node_modules/.installed: $(VALIDATOR)/package.json
	cd $(VALIDATOR) && npm ci --no-audit --no-fund --loglevel=error
	touch $@

run: models web
	$(PY) -m services.launcher

# Debian's Chromium and Firefox ESR (with Xvfb, for Firefox's WebGL) for the end-to-end tests, and
# the Firefox driver (puppeteer-core over WebDriver BiDi); each test skips with the reason when its
# browser cannot be installed.
FIREFOX_DRIVER := tests/e2e/firefox
VRM_PAGE := tests/e2e/vrm
browser: $(FIREFOX_DRIVER)/node_modules/.installed $(VRM_PAGE)/node_modules/.installed
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null; } || \
	  echo "note: chromium could not be installed; browser tests will be skipped"
	@{ command -v firefox-esr && command -v xvfb-run; } >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq firefox-esr xvfb xauth >/dev/null; } || \
	  echo "note: firefox-esr could not be installed; the Firefox smoke test will be skipped"

$(FIREFOX_DRIVER)/node_modules/.installed: $(FIREFOX_DRIVER)/package.json
	cd $(FIREFOX_DRIVER) && npm ci --no-audit --no-fund --loglevel=error
	touch $@

# three.js + @pixiv/three-vrm for the VRM test page (tests/e2e/test_vrm.py)
$(VRM_PAGE)/node_modules/.installed: $(VRM_PAGE)/package.json
	cd $(VRM_PAGE) && npm ci --no-audit --no-fund --loglevel=error
	touch $@

test: $(DEV_STAMP) models web browser validator lint
	@if [ -f $(WEB)/package.json ]; then cd $(WEB) && npm test --silent; fi
	$(PY) -m pytest

test-fast: $(DEV_STAMP) models
	$(PY) -m pytest -m "not slow and not integration and not e2e"

bench: $(DEV_STAMP) models
	$(PY) -m bench.run_all

train: $(TRAIN_STAMP) models
	$(PY) -m magicmirror.cli.main train --face-model builtin

# ruff (with the line limit) and mypy (magicmirror/ and services/, config in pyproject.toml); `make test` runs both.
lint: $(DEV_STAMP)
	$(VENV)/bin/ruff check magicmirror services tests bench clients/python tools
	$(PY) -m mypy

clean:
	rm -rf $(VENV) $(WEB)/node_modules $(WEB)/dist
