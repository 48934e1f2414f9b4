"""uav_planner: the ROS 2 (Jazzy) planning node over :mod:`uavcore`.

A thin rclpy adapter. ROS-free: :mod:`uav_planner.geometry` (map placement, poses,
heightmap checks, threat edits), :mod:`uav_planner.settings` (the parameter table),
:mod:`uav_planner.planner` (the planning step) and :mod:`uav_planner.errors` (status codes).
With ROS: :mod:`uav_planner.msgs` (messages <-> plain data), :mod:`uav_planner.markers`
(RViz/Foxglove markers), :mod:`uav_planner.diagnostics` (the ``~/cost`` status),
:mod:`uav_planner.parameters` (declared, validated parameters), :mod:`uav_planner.recording`
(MCAP run records) and :mod:`uav_planner.node` (the node). Run it with
``python -m uav_planner`` or ``uav-planner``; see ``docs/node.md``.

Importing this package does not import ``rclpy``; the node modules do.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
