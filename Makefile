# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast bench lint system-deps clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# Debian packages for headless rendering (Mesa EGL/OSMesa) and video; only as root via apt.
system-deps:
	@if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  missing=$$(for p in libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6; do \
	    dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	  if [ -n "$$missing" ]; then apt-get update -qq && apt-get install -y -qq $$missing; fi; \
	fi

# robosuite is installed for its model files only: its own code and dependencies do not work
# with MuJoCo 4 (DESIGN.md section 6), hence --no-deps.
$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e ".[test,bench,sim]"
	$(PY) -m pip install --quiet --no-deps robosuite==1.5.2
	touch $(STAMP)

demo: system-deps $(STAMP)
	$(VENV)/bin/robonet demo --out demo_out

test: system-deps $(STAMP)
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

bench: system-deps $(STAMP)
	$(PY) benchmarks/bench_io.py
	$(PY) benchmarks/bench_loader.py
	$(PY) benchmarks/bench_model.py
	$(PY) benchmarks/bench_sim.py

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks

clean:
	rm -rf demo_out .pytest_cache
