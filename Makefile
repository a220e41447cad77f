# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast bench lint demo-deps system-deps lerobot-env rlds-env clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# Debian packages, only as root via apt: Mesa EGL/OSMesa for headless MuJoCo rendering
# (demo and tests); PostgreSQL and Chromium for the hub's database and browser tests (the
# tests start their own throwaway PostgreSQL cluster; Playwright drives Debian's Chromium);
# FFmpeg's libraries for torchcodec, through which the real LeRobot reads exports in the tests.
DEMO_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6
TEST_PACKAGES := $(DEMO_PACKAGES) postgresql chromium ffmpeg
APT_INSTALL = if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  missing=$$(for p in $(1); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	  if [ -n "$$missing" ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; fi; \
	fi

demo-deps:
	@$(call APT_INSTALL,$(DEMO_PACKAGES))

system-deps:
	@$(call APT_INSTALL,$(TEST_PACKAGES))

# robosuite is installed for its model files only: its own code and dependencies do not work
# with MuJoCo 4 (docs/original.md), hence --no-deps.
$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e ".[test,bench,sim,hub,cluster]"
	$(PY) -m pip install --quiet --no-deps robosuite==1.5.2
	touch $(STAMP)

# The tests load LeRobot exports with the real lerobot. lerobot 0.4.4 pins torch<2.11, which
# PyPI serves only as a multi-GB CUDA build, so it lives in an environment of its own: the
# local CPU torch, lerobot without its dependencies, and those its dataset reader imports
# (torchcodec decodes video; tests/lerobot_env has an import stub for torchvision).
LEROBOT_VENV := .venv-lerobot
LEROBOT_STAMP := $(LEROBOT_VENV)/.installed
$(LEROBOT_STAMP):
	$(PYTHON) -m venv $(LEROBOT_VENV)
	$(LEROBOT_VENV)/bin/pip install --quiet torch==2.13.0 torchcodec==0.13.0 "datasets>=4,<5" \
	  "huggingface-hub>=0.34.2,<0.36" "av>=15,<16" "accelerate>=1.10,<2" pillow
	$(LEROBOT_VENV)/bin/pip install --quiet --no-deps lerobot==0.4.4
	touch $(LEROBOT_STAMP)

lerobot-env: $(LEROBOT_STAMP)

# RLDS export needs TensorFlow, which must not share an environment with torch's tensorboard:
# tensorboard imports TensorFlow whenever it is installed (every training run then loads it,
# and MuJoCo's EGL context crashed beside it). The export runs from an environment of its
# own, with robonet's core and the rlds extra only.
RLDS_VENV := .venv-rlds
RLDS_STAMP := $(RLDS_VENV)/.installed
$(RLDS_STAMP): pyproject.toml
	$(PYTHON) -m venv $(RLDS_VENV)
	$(RLDS_VENV)/bin/pip install --quiet -e ".[rlds]"
	touch $(RLDS_STAMP)

rlds-env: $(RLDS_STAMP)

demo: demo-deps $(STAMP)
	$(VENV)/bin/robonet demo --out demo_out

test: system-deps $(STAMP) $(LEROBOT_STAMP) $(RLDS_STAMP)
	$(PY) -m pytest -q -n auto --dist loadgroup --durations=25

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

bench: system-deps $(STAMP)
	$(PY) benchmarks/bench_io.py
	$(PY) benchmarks/bench_loader.py
	$(PY) benchmarks/bench_model.py
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_hub.py

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks

clean:
	rm -rf demo_out .pytest_cache
