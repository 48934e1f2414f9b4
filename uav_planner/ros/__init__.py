"""The node's ROS shell over :mod:`uav_planner.core`: everything here may import ``rclpy``.

:mod:`~uav_planner.ros.msgs` (messages <-> plain data), :mod:`~uav_planner.ros.markers`
(RViz/Foxglove markers), :mod:`~uav_planner.ros.diagnostics` (the ``~/cost`` status),
:mod:`~uav_planner.ros.parameters` (declared, validated parameters),
:mod:`~uav_planner.ros.recording` (MCAP run records), :mod:`~uav_planner.ros.interface`
(topic names, QoS, the publishers as handles), :mod:`~uav_planner.ros.shell` (ROS messages
<-> the core's scheduler, on any node), :mod:`~uav_planner.ros.node` (the node),
:mod:`~uav_planner.ros.lifecycle_node` (the managed node), :mod:`~uav_planner.ros.spin`
(running a node in a process), :mod:`~uav_planner.ros.client` (the one client of the node's
interface) and :mod:`~uav_planner.ros.replay` (``uav-bench replay``, through that client).
"""
