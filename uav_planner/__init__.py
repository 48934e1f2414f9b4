"""uav_planner: the ROS 2 (Jazzy) planning node over :mod:`uavcore`.

A thin rclpy adapter: :mod:`uav_planner.conversions` (pure message <-> uavcore
conversions), :mod:`uav_planner.parameters` (declared, validated parameters),
:mod:`uav_planner.planner` (the ROS-free planning step), :mod:`uav_planner.errors`
(status codes), :mod:`uav_planner.recording` (MCAP run records) and
:mod:`uav_planner.node` (the node). Run it with ``python -m uav_planner`` or
``uav-planner``; see ``docs/node.md``.

Importing this package does not import ``rclpy``; the node modules do.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
