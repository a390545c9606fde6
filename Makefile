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

.PHONY: all demo test go-test lint unit bench results install clean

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

# The robot side in Go (hexa/skill), against the stand-in MIND drivers; needs Debian's Go and
# gorilla/websocket (.ci/run installs them). Without them, a clear line and the Python suite
# (whose Go tests then skip, saying why).
SKILL_DIR := src/hexfft_bringup/hexfft_bringup/hexa/skill
GO_ENV := GOFLAGS=-mod=mod GOPROXY=off GOSUMDB=off GO111MODULE=on \
	GOCACHE=$(CURDIR)/build/go-cache GOPATH=$(CURDIR)/build/go-path
GORILLA := /usr/share/gocode/src/github.com/gorilla/websocket

go-test:
	@if command -v go >/dev/null 2>&1 && [ -d $(GORILLA) ]; then \
		echo "go vet + go test of the HEXA skill ($$(go version))"; \
		cd $(SKILL_DIR) && $(GO_ENV) go vet ./... && $(GO_ENV) go test -count=1 ./...; \
	else \
		echo "NOTE: Go or gorilla/websocket missing: the HEXA skill is not built or tested" \
		     "(apt-get install golang-go golang-github-gorilla-websocket-dev)"; \
	fi

# Two phases on the 2 cores: everything but the wall-clock rate tests on two workers (the ROS
# graph tests in one of them, one graph at a time; tests/conftest.py marks them), then the
# rate tests (marked serial) alone. A failure in either fails the target; both always run.
test: lint go-test
	$(PY) -m pytest -n 2 --dist loadgroup -m "not serial"; first=$$?; \
	$(PY) -m pytest -m serial; second=$$?; \
	[ $$first -eq 0 ] && [ $$second -eq 0 ]

# The paper's experiment (9.5 cm holes) in closed loop with the fake robot.
# It also records every topic into the rosbag2 directory out/demo_bag (replaced on each run).
DEMO_ARGS ?= --steps 30 --summary out/demo_summary.json --plot out/demo_footfalls.png \
	--record out/demo_bag
demo: $(STAMP)
	mkdir -p out
	rm -rf out/demo_bag
	$(PY) -m hexfft_bringup.run $(DEMO_ARGS)

bench: $(STAMP)
	$(PY) -m hexfft_interfaces.bench

# Regenerates docs/results/: the sweep, the long run, the planning loop, the robustness table
# and the benchmarks, each page with its commands, the date and the machine load (20-40
# minutes on 2 cores, about an hour more for the robustness page).
results: $(STAMP)
	$(PY) -m hexfft_bringup.tools.results

clean:
	rm -rf $(VENV) .pytest_cache build
