"""The node's main loop (:func:`uav_planner.ros.spin.spin`) when a signal shuts the context down
between the loop's ``rclpy.ok()`` and the executor's wait set: rcl refuses the wait set ("the given
context is not valid"), which is the shutdown, so the node is destroyed and the process ends with
0 (a node under CI once exited 1 with that traceback). Any other error of the executor is raised.

Each case runs in its own process (rclpy's default context and signal handlers stay out of
pytest's), with a stand-in executor whose ``spin_once`` does what the race does."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from _rosnode import next_domain_id

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]

SCRIPT = """
import sys
import rclpy
from uav_planner.ros import spin as s

MODE = sys.argv[1]

class Executor:
    def __init__(self, num_threads):
        pass
    def add_node(self, node):
        pass
    def spin_once(self, timeout_sec):
        if MODE == "shutdown":
            rclpy.shutdown()  # what a SIGINT does after the loop's ok() check
        raise RuntimeError("failed to initialize wait set: the given context is not valid")
    def shutdown(self, timeout_sec=None):
        pass

class Node:
    def destroy_node(self):
        print("destroyed")

s.MultiThreadedExecutor = Executor
rclpy.init(domain_id=int(sys.argv[2]))
try:
    print("returned", s.spin(Node, end=False))
except RuntimeError as exc:
    print("raised", exc)
"""


def _run(mode: str) -> list[str]:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    r = subprocess.run([sys.executable, "-c", SCRIPT, mode, str(next_domain_id())], capture_output=True, text=True,
                       env=env, cwd=REPO, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout.split("\n")


def test_a_context_shut_down_under_the_wait_set_is_the_shutdown() -> None:
    out = _run("shutdown")
    assert out[:2] == ["destroyed", "returned 0"], out


def test_an_executor_error_while_the_context_is_valid_is_raised() -> None:
    out = _run("error")
    assert out[0] == "destroyed" and out[1].startswith("raised failed to initialize wait set"), out
