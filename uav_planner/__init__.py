"""uav_planner: the ROS 2 (Jazzy) planning node over :mod:`uavcore`.

The split shows in the folders (``docs/architecture.md``, section ``uav_planner``):
:mod:`uav_planner.core` is the ROS-free engine (geometry, the parameter table, the planning
step, status codes and the request scheduler), :mod:`uav_planner.ros` the rclpy shell
(message conversions, markers, ``~/cost``, parameters, recording, the node, the managed node,
the client and ``uav-bench replay``) and :mod:`uav_planner.tools` the programs that drive a
running node (the demo of ``make run``, the latency benchmark). Run the node with
``python -m uav_planner`` or ``uav-planner``; see ``docs/node.md``.

Importing this package does not import ``rclpy``; the modules under :mod:`uav_planner.ros` do.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
