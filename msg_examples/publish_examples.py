"""Drive a running planner node with the example messages of this folder (no RViz needed).

Start the node (``python -m uav_planner``), then, with the same ``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``::

    python msg_examples/publish_examples.py                 # goal.yaml on goal_pose
    python msg_examples/publish_examples.py --start --threats   # + start.yaml, threats.yaml first
    python msg_examples/publish_examples.py --service       # the same goal through get_plan
    python msg_examples/publish_examples.py --heightmap     # the 16x16 heightmap (sets the resolution)

It prints the path summary and the cost breakdown published on ``~/cost``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent


def _load(name: str) -> dict:
    return yaml.safe_load((HERE / name).read_text())


def main(argv: list[str] | None = None) -> int:
    """Publish the examples and print what the node answered; 0 on a successful plan."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--start", action="store_true", help="publish start.yaml on initialpose first")
    ap.add_argument("--threats", action="store_true", help="publish threats.yaml on threats first")
    ap.add_argument("--heightmap", action="store_true",
                    help="publish heightmap.yaml (sets heightmap_resolution) and plan across it")
    ap.add_argument("--service", action="store_true", help="call get_plan instead of publishing goal_pose")
    ap.add_argument("--namespace", default="", help="the node's namespace, e.g. /uav1 (default: none)")
    ap.add_argument("--node", default=None, help="planner node name (default: <namespace>/uav_planner)")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for the node")
    a = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    import numpy as np
    import rclpy
    from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from visualization_msgs.msg import MarkerArray

    from uav_planner.ros.client import PlannerClient, make_pose, summary
    from uav_planner.ros.msgs import fill_message, heightmap_to_image

    node_name = a.node or f"{a.namespace.rstrip('/')}/uav_planner"
    rclpy.init()
    client = PlannerClient(node_name=node_name, namespace=a.namespace)
    try:
        if not client.wait_ready(a.timeout):
            print(f"no planner node {node_name} answered within {a.timeout} s", file=sys.stderr)
            return 2
        goal = fill_message(PoseStamped(), _load("goal.yaml"))
        if a.heightmap:
            hm = _load("heightmap.yaml")
            setp = client.node.create_client(SetParameters, f"{node_name}/set_parameters")
            setp.wait_for_service(timeout_sec=a.timeout)
            req = SetParameters.Request(parameters=[Parameter("heightmap_resolution",
                                                              value=float(hm["resolution"])).to_parameter_msg()])
            fut = setp.call_async(req)
            client.wait_for(fut.done, a.timeout)
            print("set heightmap_resolution:", fut.result().results[0].successful)
            client.heightmap_pub.publish(heightmap_to_image(np.array(hm["heights"], dtype=np.float64)))
            s = PoseWithCovarianceStamped()
            s.header.frame_id = "map"
            s.pose.pose.position.x, s.pose.pose.position.y = hm["start"]["x"], hm["start"]["y"]
            client.start_pub.publish(s)
            goal = make_pose(hm["goal"]["x"], hm["goal"]["y"], hm["goal"]["z"])
        if a.start:
            client.start_pub.publish(fill_message(PoseWithCovarianceStamped(), _load("start.yaml")))
        if a.threats:
            client.threats_pub.publish(fill_message(MarkerArray(), _load("threats.yaml")))
        client.wait_for(lambda: False, 0.5)  # let the environment messages arrive first
        p = goal.pose.position
        if a.service:
            plan = client.call_get_plan(goal, timeout=a.timeout)
            vals = client.wait_for(lambda: client.last_status("request_id"), 5.0)
        else:
            plan, vals = client.send_goal(p.x, p.y, p.z, timeout=a.timeout)
        print(summary(plan, vals))
        return 0 if vals is not None and vals.get("status") == "OK" else 1
    finally:
        client.close()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
