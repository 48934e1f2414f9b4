"""What the node's programs say when the Python running them cannot import ``rclpy``.

``python -m uav_planner``, ``uav-planner``, ``uav_planner_node``, ``uav_planner_lifecycle_node`` and
``uav-bench replay`` need ROS 2 Jazzy's ``rclpy``. A ``pip install --prefix`` (or a copied
launcher) run with a Python whose environment lacks it used to end in a traceback ending in
``No module named 'rclpy'``; :func:`require_rclpy` says instead what is missing, which Python
looked for it, and how to install it, and ends the program with exit code 1.

This module imports nothing of ROS itself (it only tries to).
"""

from __future__ import annotations

import sys

__all__ = ["ROS_REQUIREMENTS", "missing_rclpy", "require_rclpy"]

ROS_REQUIREMENTS = ("ros-jazzy-rclpy[fastrtps]==7.1.6", "ros-jazzy-common-interfaces==5.3.6")
"""The ROS wheels the node needs, pinned as in ``pyproject.toml`` (a test keeps the two equal)."""


def missing_rclpy() -> str | None:
    """Why ``rclpy`` (and the message packages) cannot be imported here, or ``None`` when they can."""
    try:
        import rclpy  # noqa: F401, I001 - rclpy first: the one most likely missing is named
        import nav_msgs.msg  # noqa: F401 - the message packages come with common-interfaces
    except ImportError as exc:  # ModuleNotFoundError, or a C extension whose library is not found
        return f"{type(exc).__name__}: {exc}"
    return None


def require_rclpy(program: str) -> None:
    """Return when ``rclpy`` imports; otherwise print what is missing and how to install it to stderr
    and exit with code 1 (no traceback).

    Args:
        program: what was started (for the message), e.g. ``uav_planner_node``.
    """
    why = missing_rclpy()
    if why is None:
        return
    py = sys.executable or "python3"
    reqs = " ".join(f"'{r}'" for r in ROS_REQUIREMENTS)
    print(f"{program}: error: ROS 2 Jazzy's rclpy (and its message packages) cannot be imported by {py} "
          f"({why}).\n"
          f"The node runs only with a Python that has them. Either:\n"
          f"  - install them into that Python's environment: {py} -m pip install {reqs}\n"
          f"  - or start the node with the Python of the environment the package was installed with "
          f"(a `pip install --prefix` install takes its dependencies from the Python that ran pip; "
          f"<prefix>/lib/uav_planner/uav_planner_node starts that one)\n"
          f"  - or, on a ROS 2 Jazzy system, `source /opt/ros/jazzy/setup.bash` first.\n"
          f"See docs/install.md.", file=sys.stderr, flush=True)
    sys.exit(1)
