"""Deadlines and stops on large scenes, over real DDS: node in a subprocess, client in this process.

The scenes are the default instance with many small threats (radius 1-3 cells,
``uavcore.bench.oracle_scale.scale_scene``), given to the node as its start-up ``instance`` file;
the node plans with its defaults (EA4eig, DV 10, free heading, route seeding), where the route
oracle's layered search is the slow part: about 1 s of wall time with 3 000 threats and 3-4 s with
10 000 on the loaded 2-core machine, so a request is "in the oracle" for a while after it starts.

* ``time_limit = 1 s`` with 3 000 threats is answered within 1.3 s of the goal's publication, with
  ``stop_reason = time_limit`` and the seconds of each stage on ``~/cost``;
* a newer goal during the oracle preempts the older within 0.2 s (its ``~/cost`` shows it never
  reached the optimizer); a ``get_plan`` call whose caller left (its client destroyed, the only
  one on the graph) is cancelled within 0.2 s;
* SIGINT (and SIGTERM) during the oracle: the process exits within 1 s, the run is recorded
  ``CANCELLED`` and the bag is read by both ``rosbags`` and ``mcap``.

The measured times are printed (``pytest -s``); docs/node.md (Timing) has them.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest
from _load import stretched
from _rosnode import RunningNode, close_node, read_everything, start_node, wait_status

from uav_planner.ros.client import cost_values, make_pose
from uavcore.bench.oracle_scale import scale_scene

pytestmark = pytest.mark.ros

ANSWER_SLACK_S = 0.3
"""What a goal -> answer may take past ``time_limit``: the issue's bound (1 s -> 1.3 s)."""

STOP_S = 0.2
"""How soon a preemption ends the older goal (its PREEMPTED status received)."""

EXIT_S = 1.0
"""How soon the process ends after SIGINT during the oracle."""

QUIET = ("-p", "progress_rate:=0.0")


def _scene(tmp: Path, n: int) -> tuple[Path, tuple[float, float], float]:
    """The scene file, its goal in map metres (cell - 0.5 at 1 m/cell, origin 0) and the terrain there."""
    inst = scale_scene(n, radius=(1.0, 3.0))
    gx, gy = float(inst.goal[0]), float(inst.goal[1])
    return inst.save(tmp / f"scene{n}.npz"), (gx - 0.5, gy - 0.5), float(inst.terrain_at(gx, gy))


def _answers(node: RunningNode, n: int) -> list[dict[str, str]]:
    return [v for v in map(cost_values, node.client.costs[n:]) if "request_id" in v]


def _wait_log(node: RunningNode, text: str, timeout: float) -> bool:
    """Wait until the node's log (its stdout and stderr) contains ``text``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if text in node.log.read_text(errors="replace"):
            return True
        time.sleep(0.02)
    return False


def _wait_exit(node: RunningNode, timeout: float) -> int:
    """The node process's exit code; should it not exit within ``timeout`` s, fail with every
    thread's stack (the node dumps them to its log on SIGUSR1) and the log."""
    try:
        return node.proc.wait(timeout)
    except subprocess.TimeoutExpired:
        node.proc.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
        pytest.fail(f"the node did not exit within {timeout} s of the signal; its log:\n{node.log.read_text()}")


def _timed_goal(node: RunningNode, x: float, y: float, z: float = 0.0,
                timeout: float = 30.0) -> tuple[dict[str, str] | None, float]:
    """Publish a goal; its answer's ``~/cost`` values and the seconds from publication to their arrival."""
    n = len(node.client.costs)
    t = time.monotonic()
    node.client.goal_pub.publish(make_pose(x, y, z))
    vals = node.client.wait_for(lambda: next((v for v in _answers(node, n) if v["status"] != "PREEMPTED"), None),
                                timeout)
    return vals, time.monotonic() - t


def test_time_limit_1s_on_3000_threats_is_answered_within_1_3_s(tmp_path: Path) -> None:
    scene, goal, _ = _scene(tmp_path, 3000)
    node = start_node(tmp_path, *QUIET, "-p", f"instance:={scene}", "-p", "time_limit:=1.0")
    try:
        seen = []
        for _ in range(3):
            vals, dt = _timed_goal(node, *goal)
            assert vals is not None and vals["stop_reason"] == "time_limit", vals
            assert vals["status"] in ("OK", "NO_VALID_PATH"), vals
            stages = {k: float(v) for k, v in vals.items() if k.startswith("stage_")}
            assert {"stage_scene", "stage_oracle", "stage_seed", "stage_optimizer"} <= set(stages), vals
            assert vals["threats"] == "3000" and float(vals["planning_time"]) <= 1.0 + stretched(ANSWER_SLACK_S)
            seen.append((round(dt, 3), vals["planning_time"], stages))
            assert dt <= 1.0 + stretched(ANSWER_SLACK_S), seen
        print("\ntime_limit 1 s, 3000 threats: goal -> answer (s), planning_time, stages:", *seen, sep="\n  ")
    finally:
        assert close_node(node) == 0


@pytest.fixture(scope="module")
def big(tmp_path_factory: pytest.TempPathFactory) -> tuple[RunningNode, tuple[float, float], float]:
    """A node on the scene of 10 000 small threats, ``time_limit = 3 s`` (the oracle may use 1.5 s)."""
    tmp = tmp_path_factory.mktemp("big")
    scene, goal, ground = _scene(tmp, 10000)
    node = start_node(tmp, *QUIET, "-p", f"instance:={scene}", "-p", "time_limit:=3.0")
    yield node, goal, ground
    assert close_node(node) == 0


def test_a_newer_goal_during_the_oracle_preempts_the_older_within_0_2_s(big) -> None:  # noqa: ANN001
    node, goal, ground = big
    n = len(node.client.costs)
    node.client.goal_pub.publish(make_pose(*goal))
    node.client.wait_for(lambda: False, 0.6)  # the older goal is in its oracle (1.5 s of its 3 s limit)
    assert _answers(node, n) == []
    t = time.monotonic()
    node.client.goal_pub.publish(make_pose(goal[0], goal[1], ground + 160.0))  # same place, another altitude
    old = node.client.wait_for(lambda: next((v for v in _answers(node, n) if v["status"] == "PREEMPTED"), None),
                               10.0)
    dt = time.monotonic() - t
    assert old is not None, _answers(node, n)
    assert "superseded by request" in old["error_msg"] and "in the route oracle" in old["error_msg"], old
    assert "stage_oracle" in old and "stage_optimizer" not in old, old
    new = node.client.wait_for(lambda: next((v for v in _answers(node, n) if v["status"] != "PREEMPTED"), None),
                               20.0)
    dt_new = time.monotonic() - t
    assert new is not None and int(new["request_id"]) > int(old["request_id"]), new
    assert new["stop_reason"] == "time_limit", new
    print(f"\npreempted {dt:.3f} s after the newer goal's publication (stages {old['stage_oracle']} s oracle); "
          f"the newer goal answered after {dt_new:.3f} s (time_limit 3 s)")
    assert dt < stretched(STOP_S), dt
    assert dt_new <= 3.0 + stretched(ANSWER_SLACK_S), dt_new


def test_a_get_plan_call_whose_caller_left_during_the_oracle_is_cancelled(big) -> None:  # noqa: ANN001
    from nav_msgs.srv import GetPlan

    node, goal, _ = big
    client = node.client
    name = client.get_plan.srv_name
    assert client.get_plan.wait_for_service(timeout_sec=10.0)
    n = len(client.costs)
    client.get_plan.call_async(GetPlan.Request(goal=make_pose(*goal)))
    client.wait_for(lambda: False, 0.6)  # in the oracle
    assert _answers(node, n) == []
    t = time.monotonic()
    client.node.destroy_client(client.get_plan)  # the only get_plan client on the graph leaves
    try:
        gone = client.wait_for(lambda: next((v for v in _answers(node, n) if v["status"] == "CANCELLED"), None),
                               10.0)
        dt = time.monotonic() - t
        assert gone is not None and gone["source"] == "get_plan", _answers(node, n)
        assert "cancelled by its caller leaving" in gone["error_msg"] and "in the route oracle" in gone["error_msg"]
        assert "stage_optimizer" not in gone, gone
        print(f"\nget_plan caller gone during the oracle: cancelled {dt:.3f} s after its client was destroyed")
        assert dt < stretched(STOP_S), dt
    finally:
        client.get_plan = client.node.create_client(GetPlan, name)


SIGNAL_PAUSES_S = (0.3, 0.8, 1.5)
"""Pauses from the goal's log line to the signal, tried in turn while the signal lands before the
oracle: the scene build of 10 000 threats takes 0.1-0.3 s (the longer on a loaded machine), the
oracle 1-4 s after it."""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_the_oracle_exits_within_1_s_and_records_the_run_cancelled(tmp_path: Path, sig: int) -> None:
    """The signal must land inside the oracle; the node does not say when the oracle starts, so a
    signal that landed before it (in the scene build, whose record says "after the scene build": a
    stop there is also recorded CANCELLED; or before the request started, when nothing is
    recorded) is tried again, in a new node, with the next longer pause."""
    from uavcore.records import read_runs

    scene, goal, _ = _scene(tmp_path, 10000)
    for attempt, pause in enumerate(SIGNAL_PAUSES_S):
        bag = tmp_path / f"bag{attempt}"
        node = start_node(tmp_path, *QUIET, "-p", f"instance:={scene}", "-p", "record:=true",
                          "-p", f"record_dir:={bag}")
        try:
            assert wait_status(node, lambda v: v.get("status") == "READY") is not None
            n = len(node.client.costs)
            node.client.goal_pub.publish(make_pose(*goal))
            # the node logs the goal when it takes it; the pause is not stretched by the load (a
            # stretched one could outlast the oracle)
            assert _wait_log(node, "goal 1: (", 30.0), node.log.read_text()
            node.client.wait_for(lambda: False, pause)
            assert _answers(node, n) == []
            t = time.monotonic()
            node.proc.send_signal(sig)
            code = _wait_exit(node, 30.0)
            dt = time.monotonic() - t
        finally:
            close_node(node)
        print(f"\n{signal.Signals(sig).name} {pause} s after the goal: exit {code} after {dt:.3f} s")
        assert code == 0
        log = node.log.read_text()
        assert "RCLError" not in log and "context is invalid" not in log, log
        runs = read_runs(bag) if bag.exists() else []
        if not runs:  # the signal came before the request started: nothing ran, nothing to record
            continue
        (run,) = runs
        assert run.config["status"] == "CANCELLED" and "shutdown" in run.config["message"], run.config
        if "after the scene build" not in run.config["message"]:
            break
    assert "in the route oracle" in run.config["message"], run.config["message"]
    assert "oracle" in run.config["stages"] and "optimizer" not in run.config["stages"], run.config["stages"]
    assert read_everything(bag) == (1, 1)  # the bag was closed: both standard readers read it
    assert dt < stretched(EXIT_S), dt
