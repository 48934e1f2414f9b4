# uav-planner: the README's two commands are `make run` and `make test`.
# Each creates the project virtual environment and installs what it needs.
# PYTHON picks the interpreter (3.11, 3.12 or 3.13): `make test PYTHON=python3.12`.
# Python 3.11 uses .venv; any other version its own .venv-X.Y, so they live side by side.
PYTHON ?= python3.11
PYBIN  := $(shell bash scripts/find_python.sh $(PYTHON))
PYVER  := $(if $(PYBIN),$(shell $(PYBIN) -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null))
ifeq ($(PYVER),)
$(error no working $(PYTHON): install it, or name another one with PYTHON=python3.X)
endif
VENV   ?= $(if $(filter 3.11,$(PYVER)),.venv,.venv-$(PYVER))
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# the interface package nav2_msgs (Nav2's ComputePathToPose action), built once into the venv
IFACE  := $(VENV)/.nav2_msgs
IFACE_SRC := $(wildcard uav_planner/interfaces/nav2_msgs/* uav_planner/interfaces/nav2_msgs/action/*)

# DDS never leaves loopback (docs/requirements.md: Node).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export MPLBACKEND := Agg

.PHONY: setup run test test-install test-slow bench clean ela-setup

$(STAMP): pyproject.toml setup.py
	$(PYBIN) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,dask,ioh,interfaces]'
	touch $(STAMP)

# nothing is built when nav2_msgs already imports (a Nav2 install, or an earlier build)
$(IFACE): $(STAMP) $(IFACE_SRC) uav_planner/tools/interfaces.py
	$(PY) -m uav_planner.tools.interfaces
	touch $(IFACE)

setup: $(STAMP) $(IFACE)

## The main job: plan one example goal on the default instance and record it.
## `make run MANAGED=1`: the same with the managed (lifecycle) node, configured and activated first.
run: setup
	ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-42} $(PY) -m uav_planner.tools.demo --record-dir out/node_bag $(if $(MANAGED),--managed)

## The tests (default: everything but the long benchmarks and sweeps and the install tests).
## TEST_ARGS: extra pytest arguments, e.g. TEST_ARGS="-k lifecycle"
test: setup
	bash scripts/run_tests.sh $(PY) $(TEST_ARGS)

## The install tests: a wheel in a fresh venv, pip --prefix and a colcon workspace, each run as
## `ros2 run` runs it (about 4 minutes; .ci/run runs them after the default suite)
test-install: setup
	bash scripts/run_tests.sh $(PY) -m 'install and not slow' $(TEST_ARGS)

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
	rm -rf .venv .venv-3.* out .pytest_cache
