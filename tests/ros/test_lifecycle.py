"""The managed (lifecycle) planner node over real DDS, driven through the standard
lifecycle services ``~/change_state`` and ``~/get_state`` (``lifecycle_msgs``), as a
lifecycle manager (Nav2's, or ``ros2 lifecycle set``) drives it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from _launch import FAST, GOAL, close_node, launch
from _rosnode import RunningNode, next_domain_id, whole_path
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState

from uav_planner.ros.client import cost_values, make_pose

pytestmark = pytest.mark.ros

CMD = [sys.executable, "-m", "uav_planner.ros.lifecycle_node"]


class Lifecycle:
    """Client of a node's lifecycle services."""

    def __init__(self, node: RunningNode) -> None:
        self.node = node
        base = f"{node.namespace}/uav_planner"
        self.change = node.client.node.create_client(ChangeState, f"{base}/change_state")
        self.get = node.client.node.create_client(GetState, f"{base}/get_state")
        assert self.change.wait_for_service(timeout_sec=60.0), node.log.read_text()
        assert self.get.wait_for_service(timeout_sec=60.0), node.log.read_text()

    def _call(self, cli, req, timeout: float):  # noqa: ANN001, ANN202
        fut = cli.call_async(req)
        assert self.node.client.wait_for(fut.done, timeout), f"{cli.srv_name} did not answer"
        return fut.result()

    def state(self) -> str:
        return self._call(self.get, GetState.Request(), 10.0).current_state.label

    def transition(self, tid: int, timeout: float = 180.0) -> bool:
        return bool(self._call(self.change, ChangeState.Request(transition=Transition(id=tid)), timeout).success)


def _refused(node: RunningNode, state: str) -> None:
    """A goal and a get_plan call are both refused with NOT_READY naming ``state``; no plan is published."""
    n_plans = len(node.client.plans)
    _plan, vals = node.client.send_goal(*GOAL, timeout=20.0)
    assert vals is not None, "no status for a goal sent while not active"
    assert vals["status"] == "NOT_READY" and vals["source"] == "goal_pose", vals
    assert vals["lifecycle_state"] == state and f"the node is {state}" in vals["error_msg"], vals
    assert "activate" in vals["error_msg"]
    assert len(node.client.plans) == n_plans, "an inactive node published on plan"
    got = node.client.call_get_plan(make_pose(*GOAL), timeout=20.0)
    assert got is not None and len(got.poses) == 0 and got.header.frame_id == "map"
    last = node.client.last_status()
    assert last["status"] == "NOT_READY" and last["source"] == "get_plan" and last["lifecycle_state"] == state
    assert "request refused: the node is " + state in node.log.read_text()


def _served(node: RunningNode) -> None:
    plan, vals = node.client.send_goal(*GOAL, timeout=60.0)
    assert vals is not None and vals["status"] == "OK", vals
    assert whole_path(plan, 5)
    got = node.client.call_get_plan(make_pose(*GOAL), timeout=60.0)
    assert whole_path(got, 5)


def test_lifecycle_refuses_until_active_and_after_deactivate(tmp_path: Path) -> None:
    node = launch(CMD, tmp_path, *FAST, name="lifecycle")
    try:
        lc = Lifecycle(node)
        assert lc.state() == "unconfigured"
        # unconfigured: no planning interface at all
        assert not node.client.get_plan.service_is_ready()
        assert node.client.goal_pub.get_subscription_count() == 0

        assert lc.transition(Transition.TRANSITION_CONFIGURE)
        assert lc.state() == "inactive"
        assert node.client.wait_for(lambda: node.client.goal_pub.get_subscription_count() > 0, 30.0)
        # configure loaded the instance and warmed up: READY is on ~/cost already
        assert node.client.wait_for(lambda: any(cost_values(m).get("status") == "READY" for m in node.client.costs),
                                    30.0)
        assert "warm-up done" in node.log.read_text()
        _refused(node, "inactive")

        assert lc.transition(Transition.TRANSITION_ACTIVATE)
        assert lc.state() == "active"
        _served(node)

        assert lc.transition(Transition.TRANSITION_DEACTIVATE)
        assert lc.state() == "inactive"
        _refused(node, "inactive")

        # cleanup releases the interface; configure + activate bring the node back
        assert lc.transition(Transition.TRANSITION_CLEANUP)
        assert lc.state() == "unconfigured"
        assert node.client.wait_for(lambda: node.client.goal_pub.get_subscription_count() == 0, 30.0)
        assert node.client.wait_for(lambda: not node.client.get_plan.service_is_ready(), 30.0)
        assert lc.transition(Transition.TRANSITION_CONFIGURE)
        assert lc.transition(Transition.TRANSITION_ACTIVATE)
        assert node.client.wait_for(lambda: node.client.goal_pub.get_subscription_count() > 0, 30.0)
        _served(node)

        # shutdown from active: finalized, and the process exits 0 by itself
        assert lc.transition(Transition.TRANSITION_ACTIVE_SHUTDOWN)
        assert node.proc.wait(timeout=30) == 0, node.log.read_text()
        assert "finalized" in node.log.read_text()
    finally:
        close_node(node)


def test_configure_fails_cleanly_on_a_bad_instance(tmp_path: Path) -> None:
    node = launch(CMD, tmp_path, "-p", f"instance:={tmp_path / 'missing.npz'}", name="lifecycle_bad")
    try:
        lc = Lifecycle(node)
        assert not lc.transition(Transition.TRANSITION_CONFIGURE)
        assert lc.state() == "unconfigured"
        log = node.log.read_text()
        assert "could not be loaded" in log and "configure failed" in log
        assert lc.transition(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        assert node.proc.wait(timeout=30) == 0, node.log.read_text()
        assert "shut down from unconfigured: finalized" in node.log.read_text()
    finally:
        close_node(node)


def test_parameters_are_validated_while_unconfigured(tmp_path: Path) -> None:
    node = launch(CMD, tmp_path, *FAST, name="lifecycle_params")
    try:
        lc = Lifecycle(node)
        (bad,) = node.set_params(optimizer="NOPE")
        assert not bad.successful and "NOPE" in bad.reason
        (good,) = node.set_params(waypoints=4)
        assert good.successful
        assert lc.transition(Transition.TRANSITION_CONFIGURE) and lc.transition(Transition.TRANSITION_ACTIVATE)
        assert node.client.wait_for(lambda: node.client.goal_pub.get_subscription_count() > 0, 30.0)
        plan, vals = node.client.send_goal(*GOAL, timeout=60.0)
        assert vals is not None and vals["status"] == "OK" and vals["waypoints"] == "4", vals
        assert whole_path(plan, 4)
    finally:
        assert close_node(node) == 0, node.log.read_text()


def test_demo_with_the_managed_node(tmp_path: Path) -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, "-m", "uav_planner.tools.demo", "--managed", "--no-record",
                          "--namespace", f"/demo_lc{os.getpid()}"], env=env, capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "-m uav_planner.ros.lifecycle_node" in out.stdout
    assert "lifecycle transition configure: done" in out.stdout and "lifecycle transition activate: done" in out.stdout
    assert "status                   OK" in out.stdout and "exit code 0" in out.stdout


# every transition id of lifecycle_msgs/Transition that a primary state can be asked for
_ALL = {
    "configure": Transition.TRANSITION_CONFIGURE, "cleanup": Transition.TRANSITION_CLEANUP,
    "activate": Transition.TRANSITION_ACTIVATE, "deactivate": Transition.TRANSITION_DEACTIVATE,
    "unconfigured_shutdown": Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
    "inactive_shutdown": Transition.TRANSITION_INACTIVE_SHUTDOWN,
    "active_shutdown": Transition.TRANSITION_ACTIVE_SHUTDOWN,
}
_VALID = {
    "unconfigured": {"configure", "unconfigured_shutdown"},
    "inactive": {"cleanup", "activate", "inactive_shutdown"},
    "active": {"deactivate", "active_shutdown"},
}


def _refuses_every_invalid_transition(lc: Lifecycle, state: str) -> None:
    node = lc.node
    for name, tid in _ALL.items():
        if name in _VALID[state]:
            continue
        assert not lc.transition(tid, timeout=20.0), f"{name} was accepted in state {state}"
        assert node.proc.poll() is None, f"the node died on {name} from {state}:\n{node.log.read_text()}"
        assert lc.state() == state, f"{name} from {state} changed the state"
    # an id no state has, and labels that are wrong here or anywhere
    for req in (Transition(id=99), Transition(label="activate" if state != "inactive" else "configure"),
                Transition(label="no_such_transition")):
        r = lc._call(lc.change, ChangeState.Request(transition=req), 20.0)
        assert not r.success and node.proc.poll() is None and lc.state() == state, (req, node.log.read_text())
    assert f"not valid in state '{state}'" in node.log.read_text()


def test_every_invalid_transition_is_refused_and_the_node_lives_on(tmp_path: Path) -> None:
    node = launch(CMD, tmp_path, *FAST, name="lifecycle_invalid")
    try:
        lc = Lifecycle(node)
        _refuses_every_invalid_transition(lc, "unconfigured")
        assert lc.transition(Transition.TRANSITION_CONFIGURE)
        _refuses_every_invalid_transition(lc, "inactive")
        assert lc.transition(Transition.TRANSITION_ACTIVATE)
        _refuses_every_invalid_transition(lc, "active")
        assert node.client.wait_for(lambda: node.client.goal_pub.get_subscription_count() > 0, 30.0)
        _served(node)  # the refusals left the node serving
        assert lc.transition(Transition.TRANSITION_DEACTIVATE) and lc.state() == "inactive"
        assert lc.transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
        assert node.proc.wait(timeout=30) == 0, node.log.read_text()
        log = node.log.read_text()
        assert "RCLError" not in log and "Traceback" not in log, log
    finally:
        close_node(node)
