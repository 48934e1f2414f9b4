"""Trustworthy answers over real DDS: node in a subprocess, clients in this process.

* feasibility is the collision count: a long collision-free path whose cost exceeds J_pen is
  planned and feasible; a goal outside the altitude band is refused up front;
* no threat is ignored: a threat centred off the map whose cylinder reaches into it is avoided
  and counted, one that cannot matter is left out, logged and counted;
* the newest goal wins a burst; concurrent ``get_plan`` callers are all served (FIFO queue);
* what is reported is what ran (parameter snapshot, canonical names, atomic sets, empty frame);
* recording survives SIGKILL (repaired on restart, read by ``rosbags`` and ``mcap``) and
  SIGTERM/SIGINT during a plan (recorded as cancelled, clean exit); ``record_dir`` is start-up
  only, normalised, and never replaces a file the node did not create.
"""

from __future__ import annotations

import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from _checker import check_path
from _rosnode import (
    RunningNode,
    close_node,
    publish_start,
    publish_threats,
    read_everything,
    start_node,
    wait_status,
    whole_path,
)
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.parameter import Parameter

import uavcore
from uav_planner.ros.client import PlannerClient, cost_values, make_pose
from uav_planner.ros.msgs import path_msg_to_array
from uavcore.model._reference import dist_p2s

pytestmark = pytest.mark.ros

QUICK = ("-p", "waypoints:=5", "-p", "budget_evaluations:=3000", "-p", "progress_rate:=0.0")


def _flat_instance(tmp: Path, size: int, start: tuple[float, float]) -> Path:
    # map metres = cell - 0.5 at 1 m/cell (origin 0): the start lies at `start` in map
    inst = uavcore.Instance(H=np.zeros((size, size)), threats=None, start=[start[0] + 0.5, start[1] + 0.5, 150.0],
                            goal=[size - 1.0, size - 1.0, 150.0], id=f"flat{size}")
    return inst.save(tmp / f"flat{size}.npz")


def _min_distance(pts: np.ndarray, centre: tuple[float, float]) -> float:
    return min(dist_p2s(centre, pts[i, :2], pts[i + 1, :2]) for i in range(len(pts) - 1))


@pytest.fixture(scope="module")
def flat(tmp_path_factory: pytest.TempPathFactory) -> RunningNode:
    tmp = tmp_path_factory.mktemp("flat")
    node = start_node(tmp, *QUICK, "-p", f"instance:={_flat_instance(tmp, 2000, (100.0, 100.0))}")
    yield node
    close_node(node)


# ------------------------------------------------------------------ 1. feasibility is a fact
def test_long_flat_path_is_planned_and_feasible(flat: RunningNode) -> None:
    plan, v = flat.client.send_goal(1900.0, 1900.0)
    assert v is not None and v["status"] == "OK", v
    assert v["feasible"] == "true" and v["collisions"] == "0" and v["threats"] == "0"
    assert float(v["total"]) > 1e4  # the old threshold f < J_pen called this NO_VALID_PATH
    pts = path_msg_to_array(plan)
    assert np.allclose(pts[0, :2], (100.0, 100.0)) and np.allclose(pts[-1, :2], (1900.0, 1900.0))
    assert check_path(pts, terrain=np.zeros((2000, 2000))).collision_free  # independent dense check


def test_goal_altitude_outside_the_band_is_refused_up_front(flat: RunningNode) -> None:
    plan, v = flat.client.send_goal(1500.0, 1500.0, 500.0)  # 500 m above the flat terrain, band 100..200
    assert v["status"] == "GOAL_ALTITUDE_OUT_OF_BAND" and v["error_code"] == "223", v
    assert "outside the altitude band [100, 200]" in v["error_msg"] and "total" not in v
    assert len(plan.poses) == 0
    _, v = flat.client.send_goal(1500.0, 1500.0, 180.0)  # inside the band: planned
    assert v["status"] == "OK"


# ------------------------------------------------------------------ 2. no threat is ignored
def test_off_map_threat_is_kept_avoided_and_counted(flat: RunningNode) -> None:
    centre, R, D = (-5.0, 450.0), 350.0, 1.0
    try:
        # one threat centred off the map reaching 345 m into it, one that cannot reach the map
        publish_threats(flat, (0, *centre, R), (1, -500.0, 450.0, 100.0))
        publish_start(flat, 145.0, 100.0)
        plan, v = flat.client.send_goal(145.0, 800.0)  # the straight line runs 150 m from the axis
        assert v["status"] == "OK" and v["feasible"] == "true" and v["collisions"] == "0", v
        assert v["threats"] == "1" and v["dropped_threat_count"] == "1" and v["dropped_threats"] == "threats/1"
        chk = check_path(path_msg_to_array(plan), [(*centre, 0.0, R, np.inf), (-500.0, 450.0, 0.0, 100.0, np.inf)])
        assert chk.collision_free, chk  # independent dense check against both threats
        d = _min_distance(path_msg_to_array(plan), centre)
        assert d >= R + D, f"the path comes within {d:.2f} m of the axis (R + D = {R + D})"
        # where the straight path already clears the danger zone, it keeps R + D + S and more
        publish_start(flat, 380.0, 100.0)
        plan, v = flat.client.send_goal(380.0, 800.0)
        assert v["status"] == "OK" and _min_distance(path_msg_to_array(plan), centre) >= R + 10.0
        _, v = flat.client.send_goal(100.0, 450.0)  # inside the off-map threat's cylinder
        assert v["status"] == "GOAL_OCCUPIED" and "threats/0" in v["error_msg"], v
    finally:
        publish_threats(flat)
        publish_start(flat, 100.0, 100.0)


# ------------------------------------------------------------------ 3. the newest goal wins
def test_burst_of_200_goals_publishes_the_last_goals_plan(flat: RunningNode) -> None:
    c = flat.client
    n_cost, n_plan = len(c.costs), len(c.plans)
    goals = [(1000.0 + 3.0 * k, 1200.0 - 2.0 * k) for k in range(200)]
    for g in goals:
        c.goal_pub.publish(make_pose(*g))
    last = goals[-1]

    def settled() -> bool:
        return len(c.plans) > n_plan and np.allclose(path_msg_to_array(c.plans[-1])[-1, :2], last)

    assert c.wait_for(settled, 60.0), "the last goal's plan was never published"
    c.wait_for(lambda: False, 2.0)  # nothing older may come after it
    assert np.allclose(path_msg_to_array(c.plans[-1])[-1, :2], last)
    answered = [v for v in map(cost_values, c.costs[n_cost:]) if v.get("source") == "goal_pose"]
    newest = max(answered, key=lambda v: int(v["request_id"]))
    assert newest["status"] == "OK"
    assert all(v["status"] in ("OK", "PREEMPTED") for v in answered)
    # every superseded request says so with its own code, and none of them reached `plan`
    pre = [v for v in answered if v["status"] == "PREEMPTED"]
    assert pre and all(v["error_code"] == "230" and "superseded by request" in v["error_msg"] for v in pre)
    for p in c.plans[n_plan:]:
        end = tuple(path_msg_to_array(p)[-1, :2])
        assert any(np.allclose(end, g) for g in goals)


# ------------------------------------------------------------------ 4. concurrent get_plan callers
def test_four_clients_times_ten_get_plan_calls_all_return_paths(flat: RunningNode) -> None:
    assert all(r.successful for r in flat.set_params(budget_evaluations=600))
    clients = [PlannerClient(context=flat.client.context, node_name=f"{flat.namespace}/uav_planner",
                             namespace=flat.namespace) for _ in range(4)]
    got: dict[int, list[int]] = {i: [] for i in range(4)}
    whole: dict[int, list[bool]] = {i: [] for i in range(4)}

    def caller(i: int) -> None:
        for k in range(10):
            p = clients[i].call_get_plan(make_pose(900.0 + 10 * i, 900.0 + 7 * k), timeout=120.0)
            got[i].append(-1 if p is None else len(p.poses))
            whole[i].append(whole_path(p, 5))  # 2..7 poses: on the flat scene often start -> goal

    try:
        threads = [threading.Thread(target=caller, args=(i,)) for i in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(300.0)
        assert whole == {i: [True] * 10 for i in range(4)}, got
    finally:
        for cl in clients:
            cl.close()
        flat.set_params(budget_evaluations=3000)


# ------------------------------------------------------------------ 7. what is reported is what ran
def test_reported_parameters_are_the_snapshot_the_request_ran_with(flat: RunningNode) -> None:
    c = flat.client
    try:
        assert all(r.successful for r in flat.set_params(optimizer="de", waypoints=10,
                                                         budget_evaluations=50_000_000, time_limit=2.0))
        n = len(c.costs)
        c.goal_pub.publish(make_pose(1500.0, 1400.0))
        c.wait_for(lambda: False, 0.7)  # the plan is running
        assert all(r.successful for r in flat.set_params(optimizer="RS", waypoints=3, budget_evaluations=900))
        v = c.wait_for(lambda: next((x for x in map(cost_values, c.costs[n:]) if x.get("source") == "goal_pose"),
                                    None), 30.0)
        assert v["status"] == "OK" and v["optimizer"] == "DE" and v["waypoints"] == "10", v
        assert 2 <= int(v["poses"]) <= 12, v  # coincident waypoints are one pose
        assert flat.set_params(time_limit=0.0, optimizer="rs")[0].successful
        _, v = c.send_goal(1500.0, 1400.0)
        assert v["optimizer"] == "RS" and v["waypoints"] == "3" and int(v["nfev"]) == 900  # canonical name
    finally:
        flat.set_params(optimizer="DE", waypoints=5, budget_evaluations=3000, time_limit=0.0)


def test_parameter_sets_are_validated_as_a_whole_and_record_dir_is_read_only(flat: RunningNode) -> None:
    c = flat.client
    cli = c.node.create_client(SetParametersAtomically, f"{flat.namespace}/uav_planner/set_parameters_atomically")
    assert cli.wait_for_service(timeout_sec=10.0)

    def atomically(**values: object) -> object:
        req = SetParametersAtomically.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                          for k, v in values.items()])
        fut = cli.call_async(req)
        assert c.wait_for(fut.done, 10.0)
        return fut.result().result

    try:
        # valid only together: the whole band moves above the old altitude_max
        assert atomically(altitude_min=250.0, altitude_max=300.0).successful
        bad = atomically(altitude_min=50.0, altitude_max=40.0)
        assert not bad.successful and "altitude_min < altitude_max" in bad.reason
        _, v = c.send_goal(1500.0, 1500.0, 275.0)
        assert v["status"] == "START_ALTITUDE_OUT_OF_BAND", v  # the start (150 m) is checked like the goal
        plan = c.call_get_plan(make_pose(1500.0, 1500.0, 275.0), start=make_pose(100.0, 100.0, 275.0))
        assert whole_path(plan, 5)  # the band is 250..300, nothing of the rejected set applied
        r = flat.set_params(record_dir="/tmp/elsewhere")
        assert not r[0].successful and "read-only" in r[0].reason
    finally:
        atomically(altitude_min=100.0, altitude_max=200.0)
        c.node.destroy_client(cli)


def test_empty_frame_id_means_map(flat: RunningNode) -> None:
    plan, v = flat.client.send_goal(1500.0, 1500.0, frame_id="")
    assert v["status"] == "OK" and np.allclose(path_msg_to_array(plan)[-1, :2], (1500.0, 1500.0))
    _, v = flat.client.send_goal(1500.0, 1500.0, frame_id="odom")
    assert v["status"] == "TF_ERROR"


# ------------------------------------------------------------------ 5/6. recording under faults
def test_sigkill_then_restart_repairs_the_bag_and_sigterm_records_the_cancelled_request(tmp_path: Path) -> None:
    from uavcore.records import read_runs

    inst = _flat_instance(tmp_path, 300, (20.0, 20.0))
    bag = tmp_path / "rec" / "bag"
    args = (*QUICK, "-p", f"instance:={inst}", "-p", "record:=true",
            "-p", f"record_dir:={tmp_path / 'rec' / 'sub' / '..' / 'bag'}")  # normalised to .../rec/bag
    node = start_node(tmp_path, *args)
    try:
        for g in ((250.0, 250.0), (250.0, 100.0)):
            _, v = node.client.send_goal(*g)
            assert v["status"] == "OK" and v["recording"].startswith(str(bag) + "/"), v
        assert node.set_params(budget_evaluations=500_000_000)[0].successful
        n = len(node.client.costs)
        node.client.goal_pub.publish(make_pose(100.0, 250.0))
        node.client.wait_for(lambda: False, 1.0)
        assert len(node.client.costs) == n  # still planning
        node.proc.send_signal(signal.SIGKILL)
        node.proc.wait(10)
    finally:
        close_node(node)
    (killed,) = list(bag.glob("*.mcap"))
    time.sleep(2.5)  # the killed file must be older than seal_truncated's live-writer guard (2 s)

    node = start_node(tmp_path, *args)
    try:
        assert wait_status(node, lambda v: v.get("status") == "READY") is not None
        _, v = node.client.send_goal(250.0, 250.0)
        assert v["status"] == "OK"
        assert node.set_params(budget_evaluations=500_000_000)[0].successful
        n = len(node.client.costs)
        node.client.goal_pub.publish(make_pose(100.0, 250.0))
        node.client.wait_for(lambda: False, 1.0)
        assert len(node.client.costs) == n  # still planning when SIGTERM arrives
        node.proc.send_signal(signal.SIGTERM)
        assert node.proc.wait(30) == 0
    finally:
        close_node(node)
    log = node.log.read_text()
    assert "RCLError" not in log and "context is invalid" not in log, log
    assert "repaired the truncated recording" in log
    assert not killed.exists()  # replaced by a complete copy
    runs = read_runs(bag)
    assert [r.config.get("status") for r in runs] == ["OK", "OK", "OK", "CANCELLED"]
    assert runs[-1].status == "failed" and "CANCELLED" in runs[-1].error
    # the standard readers read every complete run of the folder
    assert read_everything(bag) == (4, 4)


def test_record_dir_never_replaces_a_users_file(tmp_path: Path) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    meta = mine / "metadata.yaml"
    meta.write_text("my: own file\n")
    for rd in (mine / "x.mcap", mine):
        node = start_node(tmp_path, *QUICK, "-p", "record:=true", "-p", f"record_dir:={rd}")
        try:
            v = wait_status(node, lambda v: v.get("status") == "INVALID_CONFIG")
            assert v is not None and "record_dir" in v["error_msg"], v
            _, g = node.client.send_goal(800.0, 800.0)
            assert g["status"] == "OK" and ("never overwrites" in g["recording"] or ".mcap" in g["recording"]), g
        finally:
            assert close_node(node) == 0
        assert meta.read_text() == "my: own file\n" and not list(mine.glob("*.mcap"))


def test_sigint_during_a_plan_records_it_as_cancelled_and_closes_the_bag(tmp_path: Path) -> None:
    from uavcore.records import read_runs

    bag = tmp_path / "bag"
    node = start_node(tmp_path, *QUICK, "-p", "record:=true", "-p", f"record_dir:={bag}",
                      "-p", "budget_evaluations:=500000000")
    try:
        n = len(node.client.costs)
        node.client.goal_pub.publish(make_pose(800.0, 800.0))
        node.client.wait_for(lambda: False, 1.0)
        assert len(node.client.costs) == n  # still planning
    finally:
        assert close_node(node) == 0  # SIGINT
    log = node.log.read_text()
    assert "RCLError" not in log and "context is invalid" not in log, log
    (run,) = read_runs(bag)
    assert run.config["status"] == "CANCELLED" and "shutdown" in run.config["message"]
    assert read_everything(bag) == (1, 1)  # the file was closed: both standard readers read it
