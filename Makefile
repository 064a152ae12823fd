# binpick: `make demo` sets up and runs the main job; `make test` sets up, checks the import layers
# (lint-imports, contracts in pyproject.toml) and runs the tests.
# Both create .venv/ when it is missing and install every Python package pinned in requirements.lock.
# The cell renders offscreen with Mesa through EGL, and the dashboard test runs in headless Chromium; missing
# Debian packages are installed with apt-get.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEBIAN_PACKAGES := libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libgles2 libglvnd0 chromium
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: install system-deps demo test bench clean

install: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	@$(MAKE) --no-print-directory system-deps
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $(STAMP)

system-deps:
	@missing=""; for p in $(DEBIAN_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

demo: install
	$(BIN)/binpick demo

test: install
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -n 2 -q

bench: install
	$(BIN)/binpick bench sim --json runs/bench_sim.json

clean:
	rm -rf $(VENV) runs .pytest_cache
