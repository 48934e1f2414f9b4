"""Programs that drive a running node through :mod:`uav_planner.ros.client`:
:mod:`~uav_planner.tools.demo` (``make run``) and :mod:`~uav_planner.tools.bench_latency`."""
