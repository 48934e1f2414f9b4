"""Integration tests of the planner node over real DDS (node in a subprocess, client here).

One node on the default instance is shared by the tests of this module (each test leaves
the environment as it found it); tests that need other start-up arguments start their own.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from _checker import check_path, instance_cylinders
from _rosnode import (
    FAST,
    RunningNode,
    close_node,
    next_domain_id,
    publish_start,
    start_node,
    wait_status,
    whole_path,
)
from sensor_msgs.msg import Image
from visualization_msgs.msg import Marker, MarkerArray

import uavcore
from uav_planner.ros.client import cost_values, make_pose
from uav_planner.ros.msgs import heightmap_to_image, path_msg_to_array

pytestmark = pytest.mark.ros

START = (145.5, 117.5)  # the default instance's start (cell 146, 118) in map metres
GOAL = (800.0, 800.0)
THREAT_CENTRE = (487.5, 491.5)  # threat 1 of uav56-v1/00 (cell 488, 492, R = 86)


def _expect_error(node: RunningNode, status: str, words: str, **goal: float) -> dict[str, str]:
    plan, vals = node.client.send_goal(goal.get("x", GOAL[0]), goal.get("y", GOAL[1]), goal.get("z", 0.0))
    assert vals is not None, "no status on ~/cost"
    assert vals["status"] == status, vals
    assert words in vals["error_msg"], vals
    assert plan is not None and len(plan.poses) == 0  # an empty plan replaces the old one
    return vals


def test_goal_gives_path_from_start_to_goal_with_breakdown(planner: RunningNode) -> None:
    plan, vals = planner.client.send_goal(*GOAL, 0.0)
    assert vals is not None and vals["status"] == "OK", vals
    assert plan is not None and plan.header.frame_id == "map"
    pts = path_msg_to_array(plan)
    assert whole_path(plan, 5)
    assert np.allclose(pts[0, :2], START) and np.allclose(pts[-1, :2], GOAL)
    assert all(p.header.frame_id == "map" for p in plan.poses)
    terms = [float(vals[k]) for k in ("F1_length", "F2_threat", "F3_altitude", "F4_smoothness")]
    assert math.isclose(float(vals["total"]), float(np.dot(terms, (5, 1, 10, 1))), rel_tol=1e-9)
    assert vals["feasible"] == "true" and int(vals["nfev"]) == 3000 and vals["optimizer"] == "EA4eig"
    inst = uavcore.load_instance(uavcore.DEFAULT_INSTANCE)
    chk = check_path(pts, instance_cylinders(inst), drone_size=inst.drone_size)  # independent of the kernels
    assert chk.collision_free, chk
    assert vals["instance"] == "uav56-v1/00" and float(vals["planning_time"]) > 0
    # the goal altitude is default_altitude (150 m) above the terrain; progress paths were published
    assert pts[-1, 2] > 150.0
    assert planner.client.progress and planner.client.progress[-1].header.frame_id == "map"


def test_service_returns_same_kind_of_path(planner: RunningNode) -> None:
    goal = make_pose(*GOAL)
    plan = planner.client.call_get_plan(goal)
    assert plan is not None and plan.header.frame_id == "map" and whole_path(plan, 5)
    pts = path_msg_to_array(plan)
    assert np.allclose(pts[0, :2], START) and np.allclose(pts[-1, :2], GOAL)
    # explicit start in the request; same seed and inputs give the same path as goal_pose
    plan2 = planner.client.call_get_plan(goal, start=make_pose(*START))
    assert np.allclose(path_msg_to_array(plan2), pts)
    topic_plan, _ = planner.client.send_goal(*GOAL)
    assert np.allclose(path_msg_to_array(topic_plan), pts)


def test_service_failure_is_an_empty_plan(planner: RunningNode) -> None:
    plan = planner.client.call_get_plan(make_pose(5000.0, 10.0))
    assert plan is not None and len(plan.poses) == 0
    vals = planner.client.last_status()
    assert vals["status"] == "GOAL_OUTSIDE_MAP" and vals["source"] == "get_plan"


def test_goal_outside_map(planner: RunningNode) -> None:
    _expect_error(planner, "GOAL_OUTSIDE_MAP", "outside the map", x=-50.0, y=100.0)


def test_goal_below_terrain_and_other_frame(planner: RunningNode) -> None:
    _expect_error(planner, "GOAL_OUTSIDE_MAP", "below the terrain", z=-10.0)
    _plan, vals = planner.client.send_goal(*GOAL, frame_id="odom")
    assert vals["status"] == "TF_ERROR" and "odom" in vals["error_msg"]


def test_goal_inside_threat(planner: RunningNode) -> None:
    _expect_error(planner, "GOAL_OCCUPIED", "inside threat threats/1", x=THREAT_CENTRE[0], y=THREAT_CENTRE[1])


def test_start_inside_threat_and_outside_map(planner: RunningNode) -> None:
    try:
        publish_start(planner, *THREAT_CENTRE)
        _expect_error(planner, "START_OCCUPIED", "start lies inside threat threats/1")
        publish_start(planner, 2000.0, 5.0)
        _expect_error(planner, "START_OUTSIDE_MAP", "outside the map")
    finally:
        publish_start(planner, *START)
    _plan, vals = planner.client.send_goal(*GOAL)
    assert vals["status"] == "OK"


def test_unknown_optimizer_and_zero_budget_rejected_on_set(planner: RunningNode) -> None:
    r = planner.set_params(optimizer="NOPE")
    assert not r[0].successful and "unknown optimizer 'NOPE'" in r[0].reason and "LSHADE" in r[0].reason
    r = planner.set_params(budget_base=0)
    assert not r[0].successful and "budget_base" in r[0].reason
    r = planner.set_params(budget_evaluations=-5)
    assert not r[0].successful
    r = planner.set_params(altitude_min=250.0)  # above altitude_max = 200
    assert not r[0].successful and "altitude_min < altitude_max" in r[0].reason
    r = planner.set_params(instance="uav56-v1/03")
    assert not r[0].successful and "read-only" in r[0].reason
    _plan, vals = planner.client.send_goal(*GOAL)  # still serving with the old values
    assert vals["status"] == "OK" and vals["optimizer"] == "EA4eig"


def test_parameter_change_applies_to_next_request(planner: RunningNode) -> None:
    try:
        assert all(r.successful for r in planner.set_params(waypoints=3, budget_evaluations=900))
        plan, vals = planner.client.send_goal(*GOAL)
        assert vals["status"] == "OK" and whole_path(plan, 3) and int(vals["nfev"]) == 900
    finally:
        planner.set_params(waypoints=5, budget_evaluations=3000)


def test_warm_start_reuses_the_previous_path_for_the_same_goal(planner: RunningNode) -> None:
    try:
        assert all(r.successful for r in planner.set_params(warm_start=True))
        _, first = planner.client.send_goal(*GOAL)
        assert first["status"] == "OK"
        _, second = planner.client.send_goal(*GOAL)
        assert second["status"] == "OK" and second["warm_start"] == "true"
        assert float(second["total"]) <= float(first["total"])  # the previous path was in the population
        _, other = planner.client.send_goal(GOAL[0] - 40.0, GOAL[1])
        assert other["status"] == "OK" and other["warm_start"] == "false"  # another goal: from scratch
    finally:
        planner.set_params(warm_start=False)
    _, off = planner.client.send_goal(*GOAL)
    assert off["warm_start"] == "false"


def _bad_image(**fields: object) -> Image:
    img = heightmap_to_image(np.full((20, 20), 10.0))
    for k, v in fields.items():
        setattr(img, k, v)
    return img


@pytest.mark.parametrize(("image", "words"), [
    (heightmap_to_image(np.array([[1.0, np.nan], [2.0, 3.0]] * 5)), "non-finite"),
    (heightmap_to_image(np.array([[1.0, np.inf], [2.0, 3.0]] * 5)), "non-finite"),
    (_bad_image(height=21), "expected step x height"),
    (_bad_image(encoding="mono8"), "encoding 'mono8' is not supported"),
    (heightmap_to_image(np.zeros((1100, 1000))), "exceeds the limit max_map_cells"),
], ids=["nan", "inf", "wrong-size", "encoding", "oversized"])
def test_bad_heightmaps_rejected_and_node_keeps_serving(planner: RunningNode, image: Image, words: str) -> None:
    if image.height == 1100:
        assert planner.set_params(max_map_cells=1_000_000)[0].successful
    n = len(planner.client.costs)
    planner.client.heightmap_pub.publish(image)
    vals = planner.client.wait_for(lambda: next((cost_values(m) for m in planner.client.costs[n:]
                                                 if cost_values(m).get("input") == "heightmap"), None), 15.0)
    assert vals is not None and vals["status"] == "INVALID_MAP" and words in vals["error_msg"], vals
    planner.set_params(max_map_cells=4_000_000)
    _plan, vals = planner.client.send_goal(*GOAL)
    assert vals["status"] == "OK" and vals["instance"] == "uav56-v1/00"


def _cyl(mid: int, x: float, y: float, diameter: float, height: float = 300.0, **kw: object) -> Marker:
    m = Marker()
    m.header.frame_id = "map"
    m.ns, m.id, m.type, m.action = "threats", mid, Marker.CYLINDER, Marker.ADD
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, height / 2
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = diameter
    m.scale.z = height
    for k, v in kw.items():
        setattr(m, k, v)
    return m


@pytest.mark.parametrize(("marker", "words"), [
    (_cyl(0, 300.0, 300.0, 0.0), "degenerate: diameter scale.x = 0.0"),
    (_cyl(0, 300.0, 300.0, -20.0), "degenerate"),
    (_cyl(0, 300.0, 300.0, 40.0, height=0.0), "degenerate: height"),
    (_cyl(0, 300.0, 300.0, 40.0, type=Marker.CUBE), "only CYLINDER"),
    (_cyl(0, math.nan, 300.0, 40.0), "non-finite"),
], ids=["zero-radius", "negative-radius", "zero-height", "cube", "nan"])
def test_bad_threats_rejected(planner: RunningNode, marker: Marker, words: str) -> None:
    n = len(planner.client.costs)
    planner.client.threats_pub.publish(MarkerArray(markers=[marker]))
    vals = planner.client.wait_for(lambda: next((cost_values(m) for m in planner.client.costs[n:]
                                                 if cost_values(m).get("input") == "threats"), None), 15.0)
    assert vals is not None and vals["status"] == "INVALID_THREATS" and words in vals["error_msg"], vals
    _plan, vals = planner.client.send_goal(*GOAL)  # the instance's threats are untouched
    assert vals["status"] == "OK"
    _plan, vals = planner.client.send_goal(*THREAT_CENTRE)
    assert vals["status"] == "GOAL_OCCUPIED"


def test_preemption_by_a_new_goal(planner: RunningNode) -> None:
    try:
        assert all(r.successful for r in planner.set_params(budget_evaluations=50_000_000, time_limit=1.5))
        n_prog = len(planner.client.progress)
        n = len(planner.client.costs)
        planner.client.goal_pub.publish(make_pose(*GOAL))
        assert planner.client.wait_for(lambda: len(planner.client.progress) > n_prog, 10.0), "no progress"
        plan, vals = planner.client.send_goal(869.5, 813.5)
        assert vals is not None and vals["status"] == "OK" and vals["stop_reason"] == "time_limit", vals
        statuses = [cost_values(m) for m in planner.client.costs[n:]]
        pre = [v for v in statuses if v.get("status") == "PREEMPTED"]
        assert len(pre) == 1 and "preempted" in pre[0]["error_msg"]
        assert int(pre[0]["request_id"]) < int(vals["request_id"])
        assert np.allclose(path_msg_to_array(plan)[-1, :2], (869.5, 813.5))
    finally:
        planner.set_params(budget_evaluations=3000, time_limit=0.0)


def test_parameters_answered_while_planning(planner: RunningNode) -> None:
    client = planner.client

    def answers(n: int) -> list[dict[str, str]]:
        return [v for v in map(cost_values, client.costs[n:]) if "request_id" in v]

    try:
        planner.set_params(budget_evaluations=50_000_000, time_limit=2.0)
        n_prog, n = len(client.progress), len(client.costs)
        client.goal_pub.publish(make_pose(*GOAL))
        assert client.wait_for(lambda: len(client.progress) > n_prog, 10.0)
        r = planner.set_params(seed=7)  # answered by the executor while the worker plans
        assert r[0].successful
        assert answers(n) == []  # the plan was still running when the parameter call returned
        done = client.wait_for(lambda: answers(n), 15.0)
        assert done and done[0]["status"] == "OK" and done[0]["stop_reason"] == "time_limit"
        # ~/progress is rate-limited: progress_rate = 20 Hz over a 2 s plan (+ the final call)
        sent = len(client.progress) - n_prog
        assert 1 <= sent <= 2.0 * 20 + 5, sent
    finally:
        planner.set_params(budget_evaluations=3000, time_limit=0.0, seed=1)


# ------------------------------------------------------------------ a node with its own scene
def test_heightmap_and_threats_replace_environment(tmp_path) -> None:  # noqa: ANN001
    bag = tmp_path / "bag"
    node = start_node(tmp_path, *FAST, "-p", "heightmap_resolution:=10.0", "-p", "waypoints:=4",
                      "-p", "record:=true", "-p", f"record_dir:={bag}")
    try:
        H = 20.0 + np.add.outer(np.arange(40.0), np.arange(40.0))  # 40 x 40 cells, 400 m x 400 m
        node.client.heightmap_pub.publish(heightmap_to_image(H))
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = "map"
        node.client.threats_pub.publish(MarkerArray(markers=[clear]))
        assert node.client.wait_for(lambda: False, 0.5) is None
        publish_start(node, 30.0, 30.0)
        plan1, v1 = node.client.send_goal(370.0, 370.0)
        assert v1["status"] == "OK", v1
        p1 = path_msg_to_array(plan1)
        assert np.allclose(p1[0, :2], (30.0, 30.0)) and np.allclose(p1[-1, :2], (370.0, 370.0))
        assert v1["instance"] == "heightmap topic"
        # cell coordinate 370 / 10 + 0.5 = 37.5 rounds to cell 38 (row/col index 37):
        # terrain 20 + 37 + 37 = 94 m, plus the default altitude 150 m
        assert math.isclose(p1[-1, 2], 20.0 + 37 + 37 + 150.0)
        node.client.threats_pub.publish(MarkerArray(markers=[_cyl(0, 200.0, 200.0, 100.0)]))
        assert node.client.wait_for(lambda: False, 0.5) is None
        plan2, v2 = node.client.send_goal(370.0, 370.0)
        assert v2["status"] in ("OK", "NO_VALID_PATH"), v2
        assert float(v2["F2_threat"]) != float(v1["F2_threat"]) or not np.allclose(path_msg_to_array(plan2), p1)
        _, v3 = node.client.send_goal(210.0, 190.0)
        assert v3["status"] == "GOAL_OCCUPIED"
        # DELETE removes it again: the plan is the first one
        node.client.threats_pub.publish(MarkerArray(markers=[_cyl(0, 0.0, 0.0, 1.0, action=Marker.DELETE)]))
        assert node.client.wait_for(lambda: False, 0.5) is None
        plan4, v4 = node.client.send_goal(370.0, 370.0)
        assert np.allclose(path_msg_to_array(plan4), p1)
        assert v4["recording"].startswith(str(bag))
    finally:
        assert close_node(node) == 0
    # every request was recorded (uavcore.records run records), failures included
    from uavcore.records import read_runs

    runs = read_runs(bag)
    assert [r.config["status"] for r in runs] == ["OK", v2["status"], "GOAL_OCCUPIED", "OK"]
    assert runs[0].source == "node" and runs[0].nfev == 3000 and runs[2].status == "failed"
    assert np.allclose(runs[0].map_path(), p1)


def test_bad_startup_parameters_reported_and_sigint_exits_zero(tmp_path) -> None:  # noqa: ANN001
    bad = tmp_path / "params.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    waypoints: [1, 2\n   budget: : :\n")
    node = start_node(tmp_path, *FAST, "-p", "budget_base:=0", "--params-file", str(bad),
                      "-p", f"instance:={tmp_path / 'missing.npz'}")
    try:
        vals = wait_status(node, lambda v: v.get("status") == "INVALID_CONFIG")
        assert vals is not None
        assert f"params file {bad} could not be parsed" in vals["error_msg"]
        assert "budget_base" in vals["error_msg"]
        assert "missing.npz does not exist" in vals["error_msg"]
        plan, v = node.client.send_goal(*GOAL)  # no scene yet, but the node serves
        assert v["status"] == "NOT_READY" and len(plan.poses) == 0
        publish_start(node, 5.0, 5.0)  # remembered until a scene exists
        node.client.heightmap_pub.publish(heightmap_to_image(np.zeros((30, 30))))
        assert node.client.wait_for(lambda: False, 0.5) is None
        plan, v = node.client.send_goal(25.0, 25.0)  # serves with the defaults for what was rejected
        assert v["status"] == "OK" and np.allclose(path_msg_to_array(plan)[0, :2], (5.0, 5.0))
    finally:
        assert close_node(node) == 0


def test_unknown_optimizer_at_startup_fails_requests(tmp_path) -> None:  # noqa: ANN001
    node = start_node(tmp_path, "-p", "optimizer:=NOPE", "-p", "waypoints:=5", "-p", "budget_evaluations:=1000")
    try:
        assert wait_status(node, lambda v: "unknown optimizer 'NOPE'" in v.get("error_msg", "")) is not None
        plan, v = node.client.send_goal(*GOAL)
        assert v["status"] == "INVALID_PLANNER" and "valid names" in v["error_msg"] and len(plan.poses) == 0
        assert node.set_params(optimizer="RS")[0].successful
        plan, v = node.client.send_goal(*GOAL)
        assert v["status"] == "OK"
        # SIGINT while a long plan runs: cancelled cooperatively, clean exit
        assert node.set_params(budget_evaluations=500_000_000)[0].successful
        n_prog = len(node.client.progress)
        node.client.goal_pub.publish(make_pose(*GOAL))
        assert node.client.wait_for(lambda: len(node.client.progress) > n_prog, 10.0)
        assert close_node(node) == 0  # close_node SIGKILLs (and returns -9) after 20 s
    finally:
        close_node(node)


def test_namespace_and_params_file_with_wildcard_key(tmp_path) -> None:  # noqa: ANN001
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    waypoints: 4\n    budget_evaluations: 1200\n")
    node = start_node(tmp_path, "-r", "__ns:=/uav1", "--params-file", str(params), namespace="/uav1")
    try:
        plan, v = node.client.send_goal(*GOAL)
        assert v is not None and v["status"] == "OK" and int(v["nfev"]) == 1200, v
        assert whole_path(plan, 4)
    finally:
        assert close_node(node) == 0


def test_example_publisher_and_demo_scripts(planner: RunningNode, tmp_path) -> None:  # noqa: ANN001
    import os
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    env = dict(os.environ, ROS_DOMAIN_ID=str(planner.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, str(repo / "msg_examples" / "publish_examples.py"), "--service",
                          "--namespace", planner.namespace],
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert re.search(r"path: [2-7] poses in frame map", out.stdout) and "F1_length" in out.stdout
    # make run: its own node (default optimizer EA4eig, recording on), goal, summary, SIGINT -> 0
    env["ROS_DOMAIN_ID"] = str(next_domain_id())
    bag = tmp_path / "demo_bag"
    out = subprocess.run([sys.executable, "-m", "uav_planner.tools.demo", "--record-dir", str(bag),
                          "--namespace", f"/demo{os.getpid()}"], env=env,
                         capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "status                   OK" in out.stdout and "node stopped with SIGINT, exit code 0" in out.stdout
    assert list(bag.glob("*.mcap"))
