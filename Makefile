# gaitopt: `make demo` runs the main job, `make test` the test suite. Both set everything up first:
# Debian system packages (when absent), a virtual environment in .venv and the pinned dependencies.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# EGL/OSMesa for offscreen rendering, Chromium for the report test, Xvfb for the viewer test.
SYSTEM_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 libglfw3 chromium xvfb xauth
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
DEMO_DIR ?= runs/demo

.PHONY: setup system-deps demo test test-slow bench clean

system-deps:
	@missing=""; for p in $(SYSTEM_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing system packages:$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends $$missing >/dev/null; \
	fi

$(STAMP): requirements.lock pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --disable-pip-version-check -r requirements.lock
	$(BIN)/pip install -q --disable-pip-version-check --no-deps -e .
	touch $(STAMP)

setup: system-deps $(STAMP)

demo: setup
	MUJOCO_GL=egl $(BIN)/gaitopt optimize --out $(DEMO_DIR)
	@echo "report: $(abspath $(DEMO_DIR))/report/index.html"

test: setup
	MUJOCO_GL=egl $(BIN)/python -m pytest -q

test-slow: setup
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -m slow

bench: setup
	$(BIN)/python benchmarks/sim_speed.py

clean:
	rm -rf $(VENV) .pytest_cache build src/*.egg-info
