# hexfft: the two set-up commands are `make demo` and `make test`.
# Both create .venv (CPython 3.11) when it is missing, install the pinned dependencies and the
# four ament_python packages in editable mode, then run. A second run reinstalls nothing that did
# not change (the stamp file depends on the pins and the package metadata).

PYTHON ?= python3.11
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.hexfft-installed
PACKAGES := hexfft_interfaces hexfft_perception hexfft_cpg hexfft_bringup
PKG_META := $(foreach p,$(PACKAGES),src/$(p)/setup.py src/$(p)/package.xml)
# Network safety: DDS discovery stays on loopback for everything make starts.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: all demo test lint unit bench results install clean

all: test

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): requirements.txt constraints.txt $(PKG_META) | $(PY)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements.txt -c constraints.txt
	$(PY) -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation \
		$(foreach p,$(PACKAGES),-e src/$(p))
	touch $(STAMP)

install: $(STAMP)

lint: $(STAMP)
	$(PY) -m ruff check src tests

test: lint
	$(PY) -m pytest

# The paper's experiment (9.5 cm holes) in closed loop with the fake robot.
DEMO_ARGS ?= --steps 30 --summary out/demo_summary.json --plot out/demo_footfalls.png
demo: $(STAMP)
	mkdir -p out
	$(PY) -m hexfft_bringup.run $(DEMO_ARGS)

bench: $(STAMP)
	$(PY) -m hexfft_interfaces.bench

# Regenerates docs/results/: the sweep, the long run, the planning loop and the benchmarks, each
# page with its commands, the date and the machine load (20-40 minutes on 2 cores).
results: $(STAMP)
	$(PY) -m hexfft_bringup.tools.results

clean:
	rm -rf $(VENV) .pytest_cache build
