"""``python -m uav_planner [--ros-args ...]`` (also ``uav-planner``, ``uav_planner_node``): run the
planner node until SIGINT or SIGTERM (exit 0).

On either signal rclpy shuts the context down; the node then cancels the running plan,
records it as ``CANCELLED`` and closes its bag (nothing is published on the dead context).

Standard ROS arguments apply (``-p name:=value``, ``--params-file FILE``, ``-r __ns:=/uav1``,
remappings). A params file that rcl cannot parse does not stop the node: it is left out,
the error is logged and published on ``~/cost``, and the node starts on the other
arguments. The managed variant: :mod:`uav_planner.ros.lifecycle_node`.
"""

from __future__ import annotations

import sys

__all__ = ["main"]


def main(args: list[str] | None = None) -> int:
    """Run the (plain) planner node.

    Args:
        args: command line (default ``sys.argv``), including ``--ros-args``.

    Returns:
        0 after SIGINT / external shutdown.
    """
    from uav_planner.ros.spin import init_ros, spin

    startup_errors = init_ros(args)

    from uav_planner.ros.node import PlannerNode  # after init: imports uavcore and Numba

    return spin(lambda: PlannerNode(startup_errors=startup_errors))


if __name__ == "__main__":
    sys.exit(main())
