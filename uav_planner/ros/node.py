"""The ``uav_planner`` ROS 2 node: a thin rclpy adapter over :mod:`uav_planner.core` and :mod:`uavcore`.

Interface (names relative to the node, frame ``map``, SI, ENU; :mod:`uav_planner.ros.interface`):

* subscribes ``goal_pose`` (PoseStamped), ``initialpose`` (PoseWithCovarianceStamped),
  ``heightmap`` (Image 32FC1) and ``threats`` (MarkerArray of CYLINDERs);
* service ``get_plan`` (nav_msgs/srv/GetPlan);
* action ``compute_path_to_pose`` (Nav2's nav2_msgs/action/ComputePathToPose, where a ``nav2_msgs``
  provides the type: :mod:`uav_planner.ros.action`);
* publishes ``plan`` (Path, transient-local), ``~/cost`` (DiagnosticArray, transient-local,
  depth 10), ``~/progress`` (Path, best so far), ``~/threat_markers`` and ``~/terrain``
  (MarkerArray, transient-local).

The node is three parts put together (``docs/node.md`` says the same for users):
:class:`~uav_planner.ros.parameters.NodeParameters` (declared, validated, one snapshot),
:class:`~uav_planner.ros.interface.Publishers` (plain publishers here) and
:class:`~uav_planner.ros.shell.PlannerShell` (inputs, service, scene, recording, and the
ROS-free :class:`~uav_planner.core.scheduler.Scheduler`: request order, the newest goal
wins, the bounded ``get_plan`` queue, the worker, cancel and shutdown). The managed node
(:mod:`uav_planner.ros.lifecycle_node`) puts the same parts together in its transitions.

**Shutdown** (SIGINT/SIGTERM, :meth:`PlannerNode.shutdown`): the running request is
cancelled, recorded as ``CANCELLED`` and the bag is closed; nothing is published on a
context that is already shut down.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from uav_planner.core.scheduler import SHUTDOWN_WAIT_S
from uav_planner.core.settings import PlannerParams
from uav_planner.ros.interface import COST_QOS, EXECUTOR_THREADS, GET_PLAN_QUEUE_MAX, LATCHED, Publishers
from uav_planner.ros.parameters import NodeParameters
from uav_planner.ros.shell import PlannerShell

__all__ = ["COST_QOS", "EXECUTOR_THREADS", "GET_PLAN_QUEUE_MAX", "LATCHED", "PlannerNode"]


class PlannerNode(Node):
    """The planner node.

    Spin it on a ``MultiThreadedExecutor(num_threads=EXECUTOR_THREADS)`` (``python -m
    uav_planner`` does): ``get_plan`` callbacks wait on their executor thread.

    Args:
        node_name: ROS node name.
        startup_errors: problems found before the node existed (e.g. a params file that
            could not be parsed); published on ``~/cost`` with the parameter problems.
        **kwargs: passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``...).
    """

    def __init__(self, node_name: str = "uav_planner", *, startup_errors: list[str] | None = None,
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.parameters = NodeParameters(self)
        self.shell = PlannerShell(self, Publishers.create(self), self.parameters,
                                  problems=[*(startup_errors or []), *self.parameters.problems])

    @property
    def params(self) -> PlannerParams:
        """The current parameter snapshot."""
        return self.parameters.current

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Block until warm-up is done (for embedding and tests)."""
        return self.shell.wait_ready(timeout)

    def shutdown(self, timeout: float = SHUTDOWN_WAIT_S) -> None:
        """Cancel the running plan (recorded as ``CANCELLED``), stop the worker, close the recording.

        Safe to call after the ROS context is shut down (nothing is published then) and twice.
        """
        self.shell.close(timeout)

    def destroy_node(self) -> None:
        """Stop the worker and close the recording, destroy the shell's subscriptions, service and
        action server (as the managed node does), then the node."""
        self.shell.destroy()
        super().destroy_node()
