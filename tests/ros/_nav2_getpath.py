"""A ``compute_path_to_pose`` client written the way ``nav2_simple_commander``'s
``BasicNavigator.getPath()`` calls Nav2's planner (its own process, the global rclpy context, an
``ActionClient`` on a plain node, ``spin_until_future_complete`` for each step):

wait for the server; ``send_goal_async`` a ``ComputePathToPose.Goal`` (start, goal, planner_id,
use_start); spin until the goal response; refuse a rejected goal; ``get_result_async``; spin
until the result; anything but ``STATUS_SUCCEEDED`` is a failure; else the result's ``path``.

``python _nav2_getpath.py <namespace> <gx> <gy> [planner_id] [use_start sx sy]`` prints one JSON
line: ``status``, ``error_code``, ``error_msg``, ``planning_time`` and the path's poses. Run by
``tests/ros/test_nav2_action.py`` (``ROS_DOMAIN_ID`` and loopback discovery come from the environment).
"""

from __future__ import annotations

import json
import sys

import rclpy
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PoseStamped
from nav2_msgs.action import ComputePathToPose
from rclpy.action import ActionClient
from rclpy.node import Node


def _pose(node: Node, x: float, y: float) -> PoseStamped:
    p = PoseStamped()
    p.header.frame_id = "map"
    p.header.stamp = node.get_clock().now().to_msg()
    p.pose.position.x, p.pose.position.y = x, y
    p.pose.orientation.w = 1.0
    return p


def get_path(node: Node, client: ActionClient, start: PoseStamped, goal: PoseStamped, planner_id: str = "",
             use_start: bool = False) -> tuple[int, ComputePathToPose.Result | None]:
    """``(goal status, result)`` as ``BasicNavigator._getPathImpl`` obtains them."""
    while not client.wait_for_server(timeout_sec=1.0):
        node.get_logger().info("'ComputePathToPose' action server not available, waiting...")
    goal_msg = ComputePathToPose.Goal()
    goal_msg.start = start
    goal_msg.goal = goal
    goal_msg.planner_id = planner_id
    goal_msg.use_start = use_start
    send_goal_future = client.send_goal_async(goal_msg)
    rclpy.spin_until_future_complete(node, send_goal_future)
    goal_handle = send_goal_future.result()
    if not goal_handle.accepted:
        return GoalStatus.STATUS_UNKNOWN, None
    result_future = goal_handle.get_result_async()
    rclpy.spin_until_future_complete(node, result_future)
    res = result_future.result()
    return res.status, res.result


def main(argv: list[str]) -> int:
    ns, gx, gy = argv[0], float(argv[1]), float(argv[2])
    planner_id = argv[3] if len(argv) > 3 else ""
    use_start = len(argv) > 4 and argv[4] == "use_start"
    rclpy.init()
    node = Node("basic_navigator")
    client = ActionClient(node, ComputePathToPose, f"{ns}/compute_path_to_pose")
    start = _pose(node, float(argv[5]), float(argv[6])) if use_start else PoseStamped()
    status, result = get_path(node, client, start, _pose(node, gx, gy), planner_id, use_start)
    out = {"status": int(status)}
    if result is not None:
        out.update(error_code=int(result.error_code), error_msg=result.error_msg,
                   planning_time=result.planning_time.sec + 1e-9 * result.planning_time.nanosec,
                   poses=[[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in result.path.poses],
                   frame=result.path.header.frame_id)
    print(json.dumps(out), flush=True)
    client.destroy()
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
