# One-stop set-up: every target builds .venv from environment.lock first, so a fresh machine
# with python3, make and gcc needs nothing else.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
FAST   ?= 0
# optional notebook parameters: make study SEED=3 TRIALS=50
SEED   ?=
TRIALS ?=

.PHONY: all setup browser test study fmu fmu-check lock bench lab clean

all: test

$(STAMP): environment.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --require-hashes --no-deps -r environment.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

setup: $(STAMP)

# Debian's Chromium, for the test that opens results/index.html as a person would (installed if missing,
# when we may: as root with apt-get; otherwise that one test is skipped outside CI)
browser:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium >/dev/null; } || \
	  echo "chromium is not installed: the page test will be skipped"

test: $(STAMP) browser
	$(BIN)/python -m pytest -q

study: $(STAMP)
	$(BIN)/tea-cosim study --fast $(FAST) $(if $(SEED),--set seed=$(SEED)) $(if $(TRIALS),--set n_trials=$(TRIALS))

fmu: $(STAMP)
	$(BIN)/tea-cosim fmu build --model all

fmu-check: $(STAMP)
	$(BIN)/tea-cosim fmu check

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

lab: $(STAMP)
	$(BIN)/jupyter lab --ip=127.0.0.1 --no-browser $$( [ "$$(id -u)" = 0 ] && echo --allow-root ) notebooks/

# Refresh the pinned lock from requirements.in (needs network access to PyPI).
lock:
	$(BIN)/uv pip compile requirements.in --generate-hashes --python-version 3.11 -o environment.lock

clean:
	rm -rf $(VENV) results build *.egg-info
