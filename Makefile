# uav-planner: the README's two commands are `make run` and `make test`.
# Each creates the project virtual environment (.venv) and installs what it needs.
PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

# DDS never leaves loopback (SPEC §6.5).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export MPLBACKEND := Agg

.PHONY: setup run test test-slow bench clean ela-setup

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,dask,ioh]'
	touch $(STAMP)

setup: $(STAMP)

## The main job: plan one example goal on the default instance and record it.
run: setup
	ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-42} $(PY) -m uav_planner.demo --record-dir out/node_bag

## The tests (default: everything but the long benchmarks and sweeps).
test: setup
	bash scripts/run_tests.sh $(PY)

test-slow: setup
	$(PY) -m pytest -m slow

bench: setup
	$(PY) -m uavcore.cli bench

## Optional landscape-analysis extra (t-SNE; pflacco for cross-checks). pflacco 1.2.2 pins
## numpy~=1.24 / scipy~=1.10, so it goes in with --no-deps next to the [ela] extra.
ela-setup: setup
	$(PY) -m pip install --quiet -e '.[ela]'
	$(PY) -m pip install --quiet --no-deps pflacco==1.2.2

clean:
	rm -rf $(VENV) out .pytest_cache
