"""``uav-bench replay`` against a live planner node (DDS on loopback, private domain)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros


def _domain() -> int:
    """A ROS domain id unlikely to collide with parallel test processes, inside the run's range
    ``UAV_TEST_DOMAINS="lo-hi"`` (as tests/ros/_rosnode.py; default 1-100)."""
    lo, _, hi = os.environ.get("UAV_TEST_DOMAINS", "1-100").partition("-")
    return int(lo) + os.getpid() % (int(hi) - int(lo) + 1)


def _node(args: list[str], env: dict[str, str]) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "uav_planner", "--ros-args", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _stop(p: subprocess.Popen[bytes]) -> None:
    p.send_signal(signal.SIGINT)
    try:
        p.wait(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def test_replay_reproduces_recorded_node_requests(tmp_path: Path) -> None:
    import rclpy  # a hard dependency: its absence is a failure, never a skip

    import uav_planner.ros.client as client_mod  # first-party: an import error is a failure, never a skip
    dom = _domain()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(dom))
    env.pop("RMW_IMPLEMENTATION", None)
    bag = tmp_path / "session"
    rec = _node(["-p", "record:=true", "-p", f"record_dir:={bag}", "-p", "waypoints:=5", "-p", "budget_base:=200",
                 "-p", "optimizer:=DE", "-p", "seed:=3"], env)
    try:
        import rclpy

        ctx = client_mod.init_context(dom)
        client = client_mod.PlannerClient(context=ctx)
        assert client.wait_ready(timeout=90), "the recording node did not become ready"
        for goal in ((870.0, 810.0, 0.0), (860.0, 600.0, 0.0)):
            plan = client.call_get_plan(client_mod.make_pose(*goal), timeout=60)
            assert plan is not None  # 7 poses, or none when the best path still crosses a threat
        client.close()
        rclpy.try_shutdown(context=ctx)
    finally:
        _stop(rec)
    from uavcore.records import read_runs

    runs = read_runs(bag)
    assert len(runs) == 2 and all(r.source == "node" and r.ok for r in runs)
    # a fresh node with other parameters: replay sets the recorded ones and must get the same paths
    other = _node(["-p", "optimizer:=PSO", "-p", "seed:=11", "-p", "waypoints:=8", "-p", "altitude_min:=120.0",
                   "-p", "altitude_max:=210.0"], env)
    from uavcore.records.replay import REPLAY_PARAMETERS

    ctx = client_mod.init_context(dom)
    client = client_mod.PlannerClient(context=ctx)
    try:
        assert client.wait_ready(timeout=90), "the replaying node did not become ready"
        before = client.get_parameters(list(REPLAY_PARAMETERS))
        assert before is not None and before["optimizer"] == "PSO" and before["seed"] == 11, before
        out = subprocess.run([sys.executable, "-m", "uavcore.cli", "replay", str(bag), "--timeout", "60"],
                             env=env, capture_output=True, text=True, timeout=150)
        # the node is as it was: every parameter the replay set has its value from before again
        after = client.get_parameters(list(REPLAY_PARAMETERS))
    finally:
        client.close()
        rclpy.try_shutdown(context=ctx)
        _stop(other)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "2/2 request(s) reproduced" in out.stdout and out.stdout.count(": match (") == 2
    assert "the node's parameters are restored" in out.stdout, out.stdout
    assert after == before, (before, after)
