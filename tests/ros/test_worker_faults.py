"""The planning worker is supervised (real DDS, the node in a subprocess with faults injected
into chosen requests by ``_faulty_node.py``): a request whose snapshot, planning step, answer
or recording raises fails with a status (or, for recording, is answered and recording turns
off), and the next one succeeds; a worker that ends says so on ``~/cost`` and ``get_plan`` is
answered at once instead of timing out."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest
from _rosnode import RunningNode, close_node, next_domain_id, unique_namespace, wait_status, whole_path

from uav_planner.ros.client import PlannerClient, init_context, make_pose

pytestmark = pytest.mark.ros

QUICK = ("-p", "waypoints:=4", "-p", "budget_evaluations:=1200", "-p", "progress_rate:=0.0")
GOAL = (800.0, 800.0)
HERE = Path(__file__).resolve().parent


def _start(tmp: Path, faults: str, *ros_args: str) -> RunningNode:
    """``_faulty_node.py`` with ``UAV_TEST_FAULTS=faults``, as ``_rosnode.start_node`` starts the node."""
    import subprocess

    dom = next_domain_id()
    ns = unique_namespace(dom, "f")
    env = dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1",
               UAV_TEST_FAULTS=faults)
    log = tmp / f"node_{dom}.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([sys.executable, str(HERE / "_faulty_node.py"), "--ros-args", "-r", f"__ns:={ns}",
                                 *QUICK, *ros_args], env=env, stdout=fh, stderr=subprocess.STDOUT)
    client = PlannerClient(context=init_context(dom), node_name=f"{ns}/uav_planner", namespace=ns)
    node = RunningNode(proc, client, dom, log, ns)
    if not client.wait_ready(90.0):
        close_node(node)
        pytest.fail(f"node did not become ready; log:\n{log.read_text()}")
    return node


def _goal_fails(node: RunningNode, words: str) -> dict[str, str]:
    plan, v = node.client.send_goal(*GOAL)
    assert v is not None and v["status"] == "UNKNOWN" and words in v["error_msg"], v
    assert plan is not None and len(plan.poses) == 0  # the failed goal's empty plan replaces the old one
    return v


def test_a_fault_in_any_stage_fails_that_request_and_the_next_one_succeeds(tmp_path: Path) -> None:
    from uavcore.records import read_runs

    bag = tmp_path / "bag"
    node = _start(tmp_path, "snapshot:1,plan:2,answer:3,record:5", "-p", "record:=true", "-p", f"record_dir:={bag}")
    try:
        _goal_fails(node, "injected fault in the parameter snapshot of request 1")
        assert node.client.call_get_plan(make_pose(*GOAL)).poses == []  # request 2: its planning step raises
        v = node.client.last_status()
        assert v["request_id"] == "2" and v["status"] == "UNKNOWN" and "planning step of request 2" in v["error_msg"]
        _goal_fails(node, "answering it raised RuntimeError('injected fault while answering request 3')")
        plan, v = node.client.send_goal(*GOAL)  # request 4: nothing broken
        assert v["status"] == "OK" and whole_path(plan, 4), v
        plan, v = node.client.send_goal(*GOAL)  # request 5: the disk is full when its run is written
        assert v["status"] == "OK" and whole_path(plan, 4) and "No space left" in v["recording"], v
        off = wait_status(node, lambda v: v.get("status") == "RECORDING_OFF")
        assert off is not None and "No space left" in off["error_msg"]
        assert whole_path(node.client.call_get_plan(make_pose(*GOAL)), 4)  # request 6
    finally:
        assert close_node(node) == 0
    runs = read_runs(bag)  # the failed requests were recorded; recording went off at request 5
    assert [r.config["status"] for r in runs] == ["UNKNOWN", "UNKNOWN", "UNKNOWN", "OK"]
    assert node.log.read_text().count("recording off") == 1


def test_a_worker_that_ends_says_so_and_get_plan_is_answered_at_once(tmp_path: Path) -> None:
    node = _start(tmp_path, "exit:2")
    try:
        _, v = node.client.send_goal(*GOAL)
        assert v["status"] == "OK"
        _goal_fails(node, "the planning worker stopped: SystemExit(7)")  # request 2: the worker ends
        dead = wait_status(node, lambda v: v.get("status") == "WORKER_STOPPED")
        assert dead is not None and "SystemExit(7)" in dead["error_msg"]
        assert any(m.status[0].level == b"\x02" for m in node.client.costs
                   if m.status and m.status[0].values and m.status[0].values[0].value == "WORKER_STOPPED")
        t0 = time.monotonic()
        plan = node.client.call_get_plan(make_pose(*GOAL))  # answered at once, nobody waits for a dead worker
        assert plan is not None and plan.poses == [] and time.monotonic() - t0 < 5.0
        v = node.client.last_status()
        assert v["status"] == "UNKNOWN" and "worker stopped" in v["error_msg"] and v["request_id"] == "3"
        _goal_fails(node, "the planning worker stopped")
    finally:
        assert close_node(node) == 0
