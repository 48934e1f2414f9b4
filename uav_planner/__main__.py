"""``python -m uav_planner [--ros-args ...]`` (also ``uav-planner``, ``uav_planner_node``): run the
planner node until SIGINT or SIGTERM (exit 0).

On either signal rclpy shuts the context down; the node then cancels the running plan,
records it as ``CANCELLED`` and closes its bag (nothing is published on the dead context).

Standard ROS arguments apply (``-p name:=value``, ``--params-file FILE``, ``-r __ns:=/uav1``,
remappings). A params file that rcl cannot parse does not stop the node: it is left out,
the error is logged and published on ``~/cost``, and the node starts on the other
arguments. The managed variant: :mod:`uav_planner.ros.lifecycle_node` (its console script
``uav_planner_lifecycle_node`` runs :func:`lifecycle_main`).

Started with a Python that cannot import ``rclpy`` (a ``pip install --prefix`` run with another
Python, say), each program says what is missing and how to install it, and exits 1
(:func:`uav_planner.rclpy_check.require_rclpy`), instead of a traceback.
"""

from __future__ import annotations

import os
import sys

from uav_planner.rclpy_check import require_rclpy

__all__ = ["lifecycle_main", "main"]


def _program(default: str) -> str:
    name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    return "python -m uav_planner" if name in ("", "__main__.py", "-c", "-m") else name or default


def main(args: list[str] | None = None) -> int:
    """Run the (plain) planner node.

    Args:
        args: command line (default ``sys.argv``), including ``--ros-args``.

    Returns:
        0 after SIGINT / external shutdown.
    """
    require_rclpy(_program("uav_planner_node"))
    from uav_planner.ros.spin import init_ros, spin

    startup_errors = init_ros(args)

    from uav_planner.ros.node import PlannerNode  # after init: imports uavcore and Numba

    return spin(lambda: PlannerNode(startup_errors=startup_errors))


def lifecycle_main(args: list[str] | None = None) -> int:
    """Run the managed planner node (:func:`uav_planner.ros.lifecycle_node.main`): the console script
    ``uav_planner_lifecycle_node``.

    Args:
        args: command line (default ``sys.argv``), including ``--ros-args``.

    Returns:
        0.
    """
    require_rclpy(_program("uav_planner_lifecycle_node"))
    from uav_planner.ros.lifecycle_node import main as managed

    return managed(args)


if __name__ == "__main__":
    sys.exit(main())
