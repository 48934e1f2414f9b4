"""The node's ROS interface in one place: topic names, QoS profiles, the executor it needs, and
the publishers as explicit handles (:class:`Publishers`) that the node and the managed node
create in their own way and hand to :class:`uav_planner.ros.shell.PlannerShell`.

Names are relative to the node (``~/x`` is ``/<ns>/<node>/x``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from uav_planner.core.scheduler import GET_PLAN_QUEUE_MAX

__all__ = ["COST_QOS", "EXECUTOR_THREADS", "GET_PLAN_QUEUE_MAX", "IN_QOS", "LATCHED", "SERVICE_QOS", "Publishers"]

LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of ``plan``, ``~/threat_markers`` and ``~/terrain`` (late joiners get the last message)."""

COST_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of ``~/cost``: the last 10 statuses stay available to late joiners."""

IN_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
"""QoS of the inputs ``goal_pose``, ``initialpose`` and ``threats``."""

SERVICE_QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
"""QoS of ``get_plan`` on both sides (the node's server, :class:`~uav_planner.ros.client.PlannerClient`):
reliable, and a history deep enough for every request of a burst to wait until the executor
takes it (rclpy's default keeps 10: the 11th request of a burst of concurrent callers, or the 11th
answer to one client, was overwritten in the DDS history and never answered)."""

EXECUTOR_THREADS = GET_PLAN_QUEUE_MAX + 6
"""Executor threads the node needs: one per waiting ``get_plan`` call, two for ``compute_path_to_pose``
goals (each waits on its thread until answered; a newer goal answers the older one at once) and four
for the rest."""


@dataclass(frozen=True)
class Publishers:
    """The node's publishers (each anything with ``publish(msg)``).

    Attributes:
        plan: ``plan`` (``nav_msgs/Path``, :data:`LATCHED`): the newest goal's path.
        cost: ``~/cost`` (``DiagnosticArray``, :data:`COST_QOS`): one status per request.
        progress: ``~/progress`` (``nav_msgs/Path``): the best path so far.
        threats: ``~/threat_markers`` (``MarkerArray``, :data:`LATCHED`).
        terrain: ``~/terrain`` (``MarkerArray``, :data:`LATCHED`).
    """

    plan: Any
    cost: Any
    progress: Any
    threats: Any
    terrain: Any

    @classmethod
    def create(cls, node: Node, *, lifecycle: bool = False) -> Publishers:
        """Create them on ``node``. ``lifecycle``: ``plan``, ``~/progress`` and the markers are
        lifecycle publishers (they publish only while the managed node is active); ``~/cost``
        stays a plain publisher, so refusals and ``READY`` are seen in every state."""
        make = node.create_lifecycle_publisher if lifecycle else node.create_publisher  # type: ignore[attr-defined]
        return cls(plan=make(Path, "plan", LATCHED),
                   cost=node.create_publisher(DiagnosticArray, "~/cost", COST_QOS),
                   progress=make(Path, "~/progress", 1),
                   threats=make(MarkerArray, "~/threat_markers", LATCHED),
                   terrain=make(MarkerArray, "~/terrain", LATCHED))

    def all(self) -> tuple[Any, ...]:
        """Every handle (for destroying them)."""
        return (self.plan, self.cost, self.progress, self.threats, self.terrain)
