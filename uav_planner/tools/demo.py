"""``make run``: start the node on the default instance, send the example goal, print the
path summary and the cost breakdown, then stop the node with SIGINT (it must exit 0).

``--managed`` starts the managed (lifecycle) node instead and drives it through
``~/change_state`` (configure, activate) before sending the goal.

Runs the node as a subprocess on loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) in
its own ``ROS_DOMAIN_ID`` (default 42, or the environment's), with recording on.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from uav_planner.rclpy_check import require_rclpy

REPO = Path(__file__).resolve().parents[2]


def main(argv: list[str] | None = None) -> int:
    """Run the demo; 0 when the plan succeeded and the node exited cleanly."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--optimizer", default=None, help="registry name (default: the node's own default)")
    ap.add_argument("--record-dir", default="out/node_bag", help="bag folder (default: %(default)s)")
    ap.add_argument("--no-record", action="store_true", help="do not record")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for each step")
    ap.add_argument("--namespace", default="", help="run the node in this namespace (default: none)")
    ap.add_argument("--managed", action="store_true",
                    help="start the managed (lifecycle) node, uav_planner.ros.lifecycle_node, and configure and "
                         "activate it through ~/change_state (default: the plain node)")
    a = ap.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", "42")
    require_rclpy("python -m uav_planner.tools.demo")

    import rclpy
    import yaml

    from uav_planner.ros.client import PlannerClient, summary

    module = "uav_planner.ros.lifecycle_node" if a.managed else "uav_planner"
    cmd = [sys.executable, "-m", module, "--ros-args",
           "-p", f"record:={'false' if a.no_record else 'true'}", "-p", f"record_dir:={a.record_dir}"]
    if a.optimizer:
        cmd += ["-p", f"optimizer:={a.optimizer}"]
    ns = a.namespace.rstrip("/")
    if ns:
        cmd += ["-r", f"__ns:={ns}"]
    print("starting:", " ".join(cmd[1:]), f"(ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']})", flush=True)
    node = subprocess.Popen(cmd)
    rc = 1
    rclpy.init()
    client = PlannerClient(node_name=f"{ns}/uav_planner", namespace=ns)
    try:
        t0 = time.monotonic()
        if a.managed and not _configure_and_activate(client, f"{ns}/uav_planner", a.timeout):
            return 1
        if not client.wait_ready(a.timeout):
            print("the node did not become ready", file=sys.stderr)
            return 1
        print(f"node ready after {time.monotonic() - t0:.1f} s (warm-up included)", flush=True)
        goal = yaml.safe_load((REPO / "msg_examples" / "goal.yaml").read_text())["pose"]["position"]
        print(f"goal_pose -> ({goal['x']}, {goal['y']}, {goal['z']}) in map", flush=True)
        t1 = time.monotonic()
        plan, vals = client.send_goal(goal["x"], goal["y"], goal["z"], timeout=a.timeout)
        print(f"answer after {time.monotonic() - t1:.3f} s")
        print(summary(plan, vals), flush=True)
        rc = 0 if vals is not None and vals.get("status") == "OK" else 1
    finally:
        client.close()
        rclpy.try_shutdown()
        node.send_signal(signal.SIGINT)
        try:
            code = node.wait(timeout=20)
        except subprocess.TimeoutExpired:
            node.kill()
            code = node.wait()
        print(f"node stopped with SIGINT, exit code {code}")
        if code != 0:
            rc = rc or 1
    return rc


def _configure_and_activate(client: Any, node_name: str, timeout: float) -> bool:
    """Drive the managed node from unconfigured to active through its ``change_state`` service."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    cli = client.node.create_client(ChangeState, f"{node_name}/change_state")
    if not cli.wait_for_service(timeout_sec=timeout):
        print(f"{node_name}/change_state did not appear", file=sys.stderr)
        return False
    for label, tid in (("configure", Transition.TRANSITION_CONFIGURE), ("activate", Transition.TRANSITION_ACTIVATE)):
        fut = cli.call_async(ChangeState.Request(transition=Transition(id=tid)))
        if not client.wait_for(fut.done, timeout) or not fut.result().success:
            print(f"lifecycle transition {label} failed", file=sys.stderr)
            return False
        print(f"lifecycle transition {label}: done", flush=True)
    return True


if __name__ == "__main__":
    sys.exit(main())
