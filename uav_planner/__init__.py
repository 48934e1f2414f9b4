"""uav_planner: the ROS 2 (Jazzy) planning node over :mod:`uavcore`.

A thin rclpy adapter. ROS-free: :mod:`uav_planner.core.geometry` (map placement, poses,
heightmap checks, threat edits), :mod:`uav_planner.core.settings` (the parameter table),
:mod:`uav_planner.core.planner` (the planning step) and :mod:`uav_planner.core.errors` (status codes).
With ROS: :mod:`uav_planner.ros.msgs` (messages <-> plain data), :mod:`uav_planner.ros.markers`
(RViz/Foxglove markers), :mod:`uav_planner.ros.diagnostics` (the ``~/cost`` status),
:mod:`uav_planner.ros.parameters` (declared, validated parameters), :mod:`uav_planner.ros.recording`
(MCAP run records) and :mod:`uav_planner.ros.node` (the node). Run it with
``python -m uav_planner`` or ``uav-planner``; see ``docs/node.md``.

Importing this package does not import ``rclpy``; the node modules do.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
