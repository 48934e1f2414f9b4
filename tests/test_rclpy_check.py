"""The node's programs started by a Python that cannot import rclpy (a ``pip install --prefix`` run
with another Python): a clear message - what is missing, which Python, how to install it - and
exit code 1, no traceback. The bare interpreter this project's environment was made from has no
ROS wheels; it runs this checkout's sources through ``PYTHONPATH``."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from uav_planner.rclpy_check import ROS_REQUIREMENTS

REPO = Path(__file__).resolve().parents[1]
BARE = getattr(sys, "_base_executable", "") or ""


def _bare(*args: str, prog: str | None = None) -> subprocess.CompletedProcess[str]:
    if not BARE or BARE == sys.executable:
        pytest.skip("no base interpreter apart from this environment's")
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONHOME", "LD_LIBRARY_PATH")
           and not k.startswith(("PYTEST", "_ROS_WHEELS"))}
    env["PYTHONPATH"] = str(REPO)
    probe = subprocess.run([BARE, "-c", "import rclpy"], capture_output=True, env=env)
    if probe.returncode == 0:
        pytest.skip(f"{BARE} can import rclpy")
    cmd = [BARE, *args] if prog is None else [BARE, "-c", prog]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=60)


def _clear(r: subprocess.CompletedProcess[str], program: str) -> None:
    assert r.returncode == 1, r.stdout + r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith(f"{program}: error: ROS 2 Jazzy's rclpy"), r.stderr
    assert "No module named 'rclpy'" in r.stderr and BARE in r.stderr
    assert "-m pip install 'ros-jazzy-rclpy[fastrtps]==7.1.6'" in r.stderr and "docs/install.md" in r.stderr


def test_python_m_uav_planner_says_what_is_missing() -> None:
    _clear(_bare("-m", "uav_planner", "--ros-args", "-p", "waypoints:=5"), "python -m uav_planner")


@pytest.mark.parametrize("module", ["uav_planner.ros.lifecycle_node", "uav_planner.tools.demo"])
def test_the_documented_python_m_programs_say_what_is_missing(module: str) -> None:
    # docs/node.md and docs/install.md start the managed node and make run's demo this way
    _clear(_bare("-m", module), f"python -m {module}")


@pytest.mark.parametrize(("script", "entry"), [("uav_planner_node", "main"), ("uav-planner", "main"),
                                               ("uav_planner_lifecycle_node", "lifecycle_main")])
def test_the_console_scripts_say_what_is_missing(script: str, entry: str) -> None:
    # what a console script does: argv[0] is its path, then the entry point is called
    prog = f"import sys; sys.argv[0] = '/prefix/bin/{script}'; from uav_planner.__main__ import {entry}; {entry}()"
    _clear(_bare(prog=prog), script)


BLOCK_RCLPY = """
import sys
class _NoRclpy:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "rclpy":
            raise ModuleNotFoundError("No module named 'rclpy'", name="rclpy")
sys.meta_path.insert(0, _NoRclpy())
"""
"""Run first in this environment's Python: ``import rclpy`` fails as where it is not installed."""


def test_uav_bench_replay_says_what_is_missing() -> None:
    # uavcore's dependencies are needed before replay runs: this environment's Python, rclpy blocked
    prog = BLOCK_RCLPY + "from uavcore.cli import main; sys.exit(main(['replay', 'bags/node_session']))"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    r = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, env=env, cwd=REPO, timeout=120)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and r.stderr.startswith("uav-bench replay: error: ROS 2 Jazzy's rclpy"), r.stderr
    assert "No module named 'rclpy'" in r.stderr and sys.executable in r.stderr


def test_the_message_names_the_pinned_ros_wheels() -> None:
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    assert set(ROS_REQUIREMENTS) <= set(deps)
    eps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert eps["uav_planner_node"] == eps["uav-planner"] == "uav_planner.__main__:main"
    assert eps["uav_planner_lifecycle_node"] == "uav_planner.__main__:lifecycle_main"
