"""Nav2's ``ComputePathToPose`` on the node (``compute_path_to_pose``), over real DDS: the node in a
subprocess, an ``rclpy`` action client in this process, and a client written as
``nav2_simple_commander``'s ``BasicNavigator.getPath()`` in a process of its own.

Goal -> path, ``planning_time``, feedback and ``SUCCEEDED``; ``use_start``; ``planner_id`` for one
goal; an unknown ``planner_id`` -> ``INVALID_PLANNER``; invalid goals -> their Nav2 codes; cancel
stops the optimizer within 0.2 s (measured: the cancel request sent -> the CANCELED result
received); a newer goal (action or ``goal_pose``) preempts an older action goal (ABORTED, the reason
in ``error_msg``); the managed node refuses goals unless active. The measured cancel times are
printed (``pytest -s``); docs/node.md has them.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _launch import launch
from _load import stretched
from _rosnode import FAST, RunningNode, close_node, start_node, wait_status, whole_path
from action_msgs.msg import GoalStatus
from nav2_msgs.action import ComputePathToPose

from uav_planner.ros.client import cost_values, make_pose

pytestmark = pytest.mark.ros

START = (145.5, 117.5)  # the default instance's start in map metres
GOAL = (800.0, 800.0)
THREAT_CENTRE = (487.5, 491.5)  # threat 1 of uav56-v1/00
CANCEL_S = 0.2
"""The issue's bound: cancel request -> the goal's CANCELED result."""
LONG = {"budget_evaluations": 5_000_000, "time_limit": 2.5}
"""Parameters of a plan that runs long enough to be cancelled or preempted (2.5 s, then its best path)."""
HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def node(tmp_path_factory: pytest.TempPathFactory) -> Any:
    n = start_node(tmp_path_factory.mktemp("nav2"), *FAST)
    assert n.client.path_action().wait_for_server(timeout_sec=30.0), n.log.read_text()
    yield n
    assert close_node(n) == 0, n.log.read_text()


class Sent:
    """One goal sent: its handle, the feedback seen, its result and when things happened."""

    def __init__(self, node: RunningNode, goal: ComputePathToPose.Goal) -> None:
        self.node = node
        self.feedback = 0
        self.t_sent = time.monotonic()
        fut = node.client.path_action().send_goal_async(goal, feedback_callback=self._fb)
        assert node.client.wait_for(fut.done, 20.0), "no goal response"
        self.handle = fut.result()
        assert self.handle.accepted
        self.result_future = self.handle.get_result_async()
        self.t_result: float | None = None  # when the result arrived (the client's wait polls every 0.1 s)
        self.result_future.add_done_callback(self._done)

    def _done(self, _fut: Any) -> None:
        self.t_result = time.monotonic()

    def _fb(self, _msg: Any) -> None:
        self.feedback += 1

    def result(self, timeout: float = 60.0) -> tuple[int, Any]:
        assert self.node.client.wait_for(self.result_future.done, timeout), "no result"
        r = self.result_future.result()
        return r.status, r.result


def goal_msg(x: float, y: float, z: float = 0.0, *, planner_id: str = "", start: tuple[float, float] | None = None,
             frame: str = "map") -> ComputePathToPose.Goal:
    g = ComputePathToPose.Goal()
    g.goal = make_pose(x, y, z, frame)
    g.planner_id = planner_id
    if start is not None:
        g.start, g.use_start = make_pose(*start), True
    return g


def _poses(result: Any) -> np.ndarray:
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in result.path.poses])


def test_goal_gives_path_planning_time_and_feedback(node: RunningNode) -> None:
    n_cost, n_plan = len(node.client.costs), len(node.client.plans)
    sent = Sent(node, goal_msg(*GOAL))
    status, res = sent.result()
    assert status == GoalStatus.STATUS_SUCCEEDED, res
    assert res.error_code == ComputePathToPose.Result.NONE and res.error_msg == ""
    pts = _poses(res)
    assert res.path.header.frame_id == "map" and whole_path(res.path, 5)
    assert np.allclose(pts[0, :2], START) and np.allclose(pts[-1, :2], GOAL)
    t = res.planning_time.sec + 1e-9 * res.planning_time.nanosec
    vals = node.client.wait_for(lambda: next((v for v in map(cost_values, node.client.costs[n_cost:])
                                              if v.get("source") == "compute_path_to_pose"), None), 5.0)
    assert vals is not None and vals["status"] == "OK" and vals["optimizer"] == "EA4eig", vals
    assert t > 0 and abs(t - float(vals["planning_time"])) < 1e-6, (t, vals["planning_time"])
    assert sent.feedback > 0, "no feedback at the progress rate"
    # the same path went out on `plan`, as Nav2's planner server publishes its paths
    assert node.client.wait_for(lambda: len(node.client.plans) > n_plan, 5.0)
    assert len(node.client.plans[-1].poses) == len(pts)


def test_use_start_and_planner_id(node: RunningNode) -> None:
    start = (300.0, 150.0)
    status, res = Sent(node, goal_msg(*GOAL, start=start, planner_id="de")).result()
    assert status == GoalStatus.STATUS_SUCCEEDED, res
    assert np.allclose(_poses(res)[0, :2], start)
    vals = node.client.last_status()
    assert vals["optimizer"] == "DE" and vals["source"] == "compute_path_to_pose", vals
    # use_start false: the start field is ignored (here an off-map one), the node's start is used
    g = goal_msg(*GOAL)
    g.start = make_pose(-5000.0, 0.0)
    status, res = Sent(node, g).result()
    assert status == GoalStatus.STATUS_SUCCEEDED and np.allclose(_poses(res)[0, :2], START), res
    # planner_id was for that goal only: the node's optimizer is unchanged
    assert node.client.last_status()["optimizer"] == "EA4eig"


@pytest.mark.parametrize(("goal", "code", "words"), [
    (goal_msg(*GOAL, planner_id="NoSuchPlanner"), 201, ["INVALID_PLANNER", "NoSuchPlanner", "LSHADE", "EA4eig"]),
    (goal_msg(-50.0, 100.0), 204, ["GOAL_OUTSIDE_MAP", "outside the map"]),
    (goal_msg(*THREAT_CENTRE), 206, ["GOAL_OCCUPIED", "inside threat"]),
    (goal_msg(*GOAL, frame="odom"), 202, ["TF_ERROR", "odom"]),
    (goal_msg(*GOAL, start=(-20.0, 5.0)), 203, ["START_OUTSIDE_MAP"]),
    (goal_msg(*GOAL, z=5000.0), 204, ["GOAL_ALTITUDE_OUT_OF_BAND"]),
])
def test_invalid_goal_is_aborted_with_its_nav2_code(node: RunningNode, goal: Any, code: int,
                                                    words: list[str]) -> None:
    status, res = Sent(node, goal).result()
    assert status == GoalStatus.STATUS_ABORTED, res
    assert res.error_code == code and len(res.path.poses) == 0, res
    assert all(w in res.error_msg for w in words), res.error_msg


def test_cancel_stops_the_optimizer_within_0_2_s(node: RunningNode) -> None:
    assert node.client.set_parameters(LONG) == []
    try:
        seen = []
        for _ in range(3):
            sent = Sent(node, goal_msg(*GOAL))
            # in the optimizer: feedback comes from its progress callback
            assert node.client.wait_for(lambda s=sent: s.feedback > 0, 10.0), "no feedback before the cancel"
            t = time.monotonic()
            cfut = sent.handle.cancel_goal_async()
            status, res = sent.result(10.0)
            dt = sent.t_result - t
            assert node.client.wait_for(cfut.done, 5.0) and len(cfut.result().goals_canceling) == 1
            assert status == GoalStatus.STATUS_CANCELED, (status, res)
            assert "CANCELLED" in res.error_msg and "cancel request" in res.error_msg, res.error_msg
            seen.append(round(dt, 4))
            assert dt <= stretched(CANCEL_S), seen
            vals = node.client.last_status()
            assert vals["status"] == "CANCELLED" and vals["stop_reason"] == "cancelled", vals
            assert "stage_optimizer" in vals and "in the optimizer" in vals["error_msg"], vals
        print("\ncancel request -> CANCELED result (s):", seen)
    finally:
        assert node.client.set_parameters({"budget_evaluations": 3000, "time_limit": 0.0}) == []


def test_a_newer_goal_preempts_an_older_action_goal(node: RunningNode) -> None:
    assert node.client.set_parameters(LONG) == []
    try:
        older = Sent(node, goal_msg(*GOAL))
        assert node.client.wait_for(lambda: older.feedback > 0, 10.0)
        newer = Sent(node, goal_msg(GOAL[0], GOAL[1] - 50.0))  # a newer action goal
        status, res = older.result(10.0)
        assert status == GoalStatus.STATUS_ABORTED and res.error_code == 200, (status, res)
        assert "PREEMPTED" in res.error_msg and "superseded by request" in res.error_msg, res.error_msg
        assert node.client.wait_for(lambda: newer.feedback > 0, 10.0)
        node.client.goal_pub.publish(make_pose(*GOAL))  # a goal_pose preempts an action goal too
        status, res = newer.result(10.0)
        assert status == GoalStatus.STATUS_ABORTED and "PREEMPTED" in res.error_msg, (status, res)
        # the topic goal runs to its time limit and is published (its best path)
        vals = wait_status(node, lambda v: v.get("source") == "goal_pose" and v["status"] != "PREEMPTED"
                           and int(v["request_id"]) > int(res.error_msg.split("request ")[1].split()[0]), 15.0)
        assert vals is not None and vals["status"] == "OK", vals
    finally:
        assert node.client.set_parameters({"budget_evaluations": 3000, "time_limit": 0.0}) == []


def test_a_long_plan_logs_its_progress(node: RunningNode) -> None:
    assert node.client.set_parameters({**LONG, "progress_log_interval": 0.5}) == []
    try:
        _plan, vals = node.client.send_goal(*GOAL, timeout=30.0)
        assert vals is not None and vals["status"] == "OK" and vals["stop_reason"] == "time_limit", vals
        rid = vals["request_id"]
        lines = re.findall(rf"request {rid} \(goal_pose\): planning, optimizer EA4eig at (\d+)/5000000 evaluations, "
                           r"best cost ([0-9.e+]+), ([0-9.]+) s in", node.log.read_text())
        assert len(lines) >= 2, node.log.read_text()[-2000:]  # 2.5 s of planning, a line every 0.5 s
        evals = [int(n) for n, _, _ in lines]
        assert evals == sorted(evals) and float(lines[0][2]) >= 0.5
    finally:
        assert node.client.set_parameters({"budget_evaluations": 3000, "time_limit": 0.0,
                                           "progress_log_interval": 3.0}) == []


def test_get_plan_and_topic_goals_still_work(node: RunningNode) -> None:
    plan = node.client.call_get_plan(make_pose(*GOAL))
    assert whole_path(plan, 5)
    topic_plan, vals = node.client.send_goal(*GOAL)
    assert vals["status"] == "OK" and whole_path(topic_plan, 5)


def _basic_navigator(node: RunningNode, *args: str) -> dict[str, Any]:
    import os

    env = dict(os.environ, ROS_DOMAIN_ID=str(node.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    r = subprocess.run([sys.executable, str(HERE / "_nav2_getpath.py"), node.namespace, *args], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_basic_navigator_get_path(node: RunningNode) -> None:
    out = _basic_navigator(node, str(GOAL[0]), str(GOAL[1]))
    assert out["status"] == GoalStatus.STATUS_SUCCEEDED and out["error_code"] == 0, out
    pts = np.array(out["poses"])
    assert out["frame"] == "map" and 2 <= len(pts) <= 7 and out["planning_time"] > 0
    assert np.min(np.linalg.norm(np.diff(pts, axis=0), axis=1)) > 0  # no zero-length step
    assert np.allclose(pts[0, :2], START) and np.allclose(pts[-1, :2], GOAL)
    bad = _basic_navigator(node, str(GOAL[0]), str(GOAL[1]), "GridBased")  # Nav2's default planner name
    assert bad["status"] == GoalStatus.STATUS_ABORTED and bad["error_code"] == 201, bad
    assert "GridBased" in bad["error_msg"], bad


def test_managed_node_serves_the_action_only_when_active(tmp_path: Path) -> None:
    from lifecycle_msgs.msg import Transition
    from test_lifecycle import CMD, Lifecycle

    node = launch(CMD, tmp_path, *FAST, name="managed")
    try:
        lc = Lifecycle(node)
        assert lc.transition(Transition.TRANSITION_CONFIGURE)
        assert node.client.path_action().wait_for_server(timeout_sec=30.0)
        status, res = Sent(node, goal_msg(*GOAL)).result()
        assert status == GoalStatus.STATUS_ABORTED and res.error_code == 200, res
        assert "NOT_READY" in res.error_msg and "inactive" in res.error_msg, res.error_msg
        assert lc.transition(Transition.TRANSITION_ACTIVATE)
        status, res = Sent(node, goal_msg(*GOAL)).result()
        assert status == GoalStatus.STATUS_SUCCEEDED and whole_path(res.path, 5), res
        assert lc.transition(Transition.TRANSITION_DEACTIVATE)
        assert lc.transition(Transition.TRANSITION_CLEANUP)  # the action server goes with the rest
        assert node.client.wait_for(lambda: not node.client.path_action().server_is_ready(), 10.0)
    finally:
        close_node(node)
