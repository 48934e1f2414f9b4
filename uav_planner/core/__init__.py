"""The node's engine, ROS-free: nothing under ``uav_planner.core`` imports ``rclpy`` or a ROS
message package (``tests/test_planner_ros_free.py`` checks it).

:mod:`~uav_planner.core.geometry` (map placement, poses, heightmap checks, threat edits),
:mod:`~uav_planner.core.settings` (the parameter table), :mod:`~uav_planner.core.planner`
(the planning step), :mod:`~uav_planner.core.errors` (status codes) and
:mod:`~uav_planner.core.scheduler` (request order, the newest goal wins, the ``get_plan``
queue, the worker thread, cancel and shutdown).
"""
