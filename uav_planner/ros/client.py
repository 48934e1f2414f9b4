"""The one client of the planner node's interface (used by ``uav-bench replay``, the demo, the
latency benchmark, the example publisher and the tests): publish goals/starts/heightmaps/
threats, call ``get_plan``, send ``compute_path_to_pose`` goals, get and set the node's
parameters, and wait for ``plan`` and ``~/cost``.

The client spins its own single-threaded executor in a background thread.
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from uav_planner.ros.interface import COST_QOS, LATCHED, SERVICE_QOS

_CLIENT_IDS = itertools.count()

__all__ = ["PlannerClient", "cost_values", "init_context", "make_pose", "summary"]


def cost_values(msg: DiagnosticArray) -> dict[str, str]:
    """The KeyValues of the first status of a ``~/cost`` message as a dict."""
    return {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}


def make_pose(x: float, y: float, z: float = 0.0, frame_id: str = "map") -> PoseStamped:
    """A ``PoseStamped`` at ``(x, y, z)`` in ``frame_id`` with identity orientation.

    Raises:
        ValueError: for a ``frame_id`` with a NUL in it (rclpy would send it cut at the NUL,
            so ``"map\x00x"`` would reach the node as ``map``).
    """
    if "\x00" in frame_id:
        msg = f"frame_id {frame_id!r} holds a NUL character: it would be sent cut at the NUL"
        raise ValueError(msg)
    p = PoseStamped()
    p.header.frame_id = frame_id
    p.pose.position.x, p.pose.position.y, p.pose.position.z = float(x), float(y), float(z)
    p.pose.orientation.w = 1.0
    return p


class PlannerClient:
    """Talks to a planner node called ``node_name`` (default ``/uav_planner``).

    Args:
        context: an initialised rclpy context (default: the global one).
        node_name: the planner's fully qualified name (for ``~/cost``).
        namespace: namespace of the planner's relative topics (``goal_pose``, ``plan``...).
    """

    def __init__(self, context: Context | None = None, node_name: str = "/uav_planner", namespace: str = "") -> None:
        self.context = context
        self.node = Node(f"uav_planner_client_{next(_CLIENT_IDS)}_{os.getpid()}", context=context)
        ns = namespace.rstrip("/")
        self.node_name = node_name.rstrip("/")
        self._params_cli: Any = None
        self._get_params_cli: Any = None
        self._atomic_cli: Any = None
        self._path_action: Any = None
        self._ns = ns
        self._cond = threading.Condition()
        self.costs: list[DiagnosticArray] = []
        self.plans: list[Path] = []
        self.progress: list[Path] = []
        self.node.create_subscription(DiagnosticArray, f"{node_name}/cost", self._on(self.costs), COST_QOS)
        self.node.create_subscription(Path, f"{ns}/plan", self._on(self.plans), LATCHED)
        self.node.create_subscription(Path, f"{node_name}/progress", self._on(self.progress), 10)
        self.goal_pub = self.node.create_publisher(PoseStamped, f"{ns}/goal_pose", 10)
        self.start_pub = self.node.create_publisher(PoseWithCovarianceStamped, f"{ns}/initialpose", 10)
        self.heightmap_pub = self.node.create_publisher(Image, f"{ns}/heightmap", 2)
        self.threats_pub = self.node.create_publisher(MarkerArray, f"{ns}/threats", 10)
        self.get_plan = self.node.create_client(GetPlan, f"{ns}/get_plan", qos_profile=SERVICE_QOS)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self._executor.spin()
        except Exception:  # noqa: BLE001 - context shut down
            pass

    def _on(self, store: list[Any]) -> Callable[[Any], None]:
        def cb(msg: Any) -> None:
            with self._cond:
                store.append(msg)
                self._cond.notify_all()
        return cb

    def wait_for(self, pred: Callable[[], Any], timeout: float = 10.0) -> Any:
        """Wait until ``pred()`` is truthy (evaluated under the client's lock); return it or ``None``."""
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                v = pred()
                if v:
                    return v
                left = end - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(min(left, 0.1))

    def wait_ready(self, timeout: float = 60.0) -> bool:
        """Wait until the planner has warmed up and subscribes to ``goal_pose``.

        Warm-up is over when ``~/cost`` (transient-local, last 10 kept) shows the READY status
        or the answer to a request (requests are answered only after warm-up).
        """
        def warm() -> bool:
            return any(v.get("status") == "READY"
                       or v.get("source") in ("goal_pose", "get_plan", "compute_path_to_pose")
                       for v in map(cost_values, self.costs))

        ok = self.wait_for(warm, timeout)
        ok2 = self.wait_for(lambda: self.goal_pub.get_subscription_count() > 0, timeout)
        return bool(ok and ok2)

    def last_status(self, key: str = "request_id") -> dict[str, str] | None:
        """Values of the newest ``~/cost`` status that has ``key``."""
        with self._cond:
            for m in reversed(self.costs):
                v = cost_values(m)
                if key in v:
                    return v
        return None

    def send_goal(self, x: float, y: float, z: float = 0.0, timeout: float = 30.0,
                  frame_id: str = "map") -> tuple[Path | None, dict[str, str] | None]:
        """Publish a goal and wait for the ``~/cost`` status of a request made after it and the plan.

        Returns:
            ``(plan or None, cost values or None)``; the plan is the one published with the status.
        """
        with self._cond:
            n_cost, n_plan = len(self.costs), len(self.plans)
        self.goal_pub.publish(make_pose(x, y, z, frame_id))

        def done() -> Any:
            for m in self.costs[n_cost:]:
                v = cost_values(m)
                if "request_id" in v and v.get("status") != "PREEMPTED":
                    return v
            return None

        vals = self.wait_for(done, timeout)
        if vals is not None and vals.get("source") == "goal_pose":
            self.wait_for(lambda: len(self.plans) > n_plan, 2.0)
        with self._cond:
            plan = self.plans[-1] if len(self.plans) > n_plan else None
        return plan, vals

    def call_get_plan(self, goal: PoseStamped, start: PoseStamped | None = None,
                      timeout: float = 30.0) -> Path | None:
        """Call ``get_plan``; the plan (possibly empty) or ``None`` on timeout."""
        if not self.get_plan.wait_for_service(timeout_sec=timeout):
            return None
        req = GetPlan.Request()
        req.goal = goal
        if start is not None:
            req.start = start
        fut = self.get_plan.call_async(req)
        end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < end:
            time.sleep(0.01)
        return fut.result().plan if fut.done() else None

    def set_parameters(self, values: dict[str, Any], timeout: float = 10.0, *,
                       atomically: bool = False) -> list[str] | None:
        """Set parameters of the node through ``<node_name>/set_parameters`` (one at a time, in order),
        or all or none through ``<node_name>/set_parameters_atomically`` (``atomically``).

        Returns:
            ``None`` when the service did not answer within ``timeout``, else the reasons of the
            rejected parameters (``"name: reason"``; empty when all were set).
        """
        from rcl_interfaces.srv import SetParameters, SetParametersAtomically
        from rclpy.parameter import Parameter

        msgs = [Parameter(k, value=v if isinstance(v, (bool, int, float, str)) else str(v)).to_parameter_msg()
                for k, v in values.items()]
        if atomically:
            if self._atomic_cli is None:
                self._atomic_cli = self.node.create_client(SetParametersAtomically,
                                                           f"{self.node_name}/set_parameters_atomically")
            cli, req = self._atomic_cli, SetParametersAtomically.Request(parameters=msgs)
        else:
            if self._params_cli is None:
                self._params_cli = self.node.create_client(SetParameters, f"{self.node_name}/set_parameters")
            cli, req = self._params_cli, SetParameters.Request(parameters=msgs)
        if not cli.wait_for_service(timeout_sec=timeout):
            return None
        fut = cli.call_async(req)
        if not self.wait_for(fut.done, timeout):
            return None
        if atomically:
            r = fut.result().result
            return [] if r.successful else [f"{', '.join(values)}: {r.reason}"]
        return [f"{k}: {r.reason}" for k, r in zip(values, fut.result().results) if not r.successful]

    def get_parameters(self, names: list[str], timeout: float = 10.0) -> dict[str, Any] | None:
        """The node's current values of ``names`` (``<node_name>/get_parameters``); ``None`` when the
        service did not answer within ``timeout``. A name the node does not have is left out."""
        from rcl_interfaces.msg import ParameterType
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        if self._get_params_cli is None:
            self._get_params_cli = self.node.create_client(GetParameters, f"{self.node_name}/get_parameters")
        if not self._get_params_cli.wait_for_service(timeout_sec=timeout):
            return None
        fut = self._get_params_cli.call_async(GetParameters.Request(names=list(names)))
        if not self.wait_for(fut.done, timeout):
            return None
        return {n: parameter_value_to_python(v) for n, v in zip(names, fut.result().values)
                if v.type != ParameterType.PARAMETER_NOT_SET}

    def path_action(self) -> Any:
        """An ``rclpy.action.ActionClient`` of the node's ``compute_path_to_pose`` (Nav2's
        ``ComputePathToPose``), created once on this client's node (spun in the background).

        Raises:
            ImportError: no ``nav2_msgs`` is installed (``python -m uav_planner.tools.interfaces``).
        """
        if self._path_action is None:
            from nav2_msgs.action import ComputePathToPose
            from rclpy.action import ActionClient

            self._path_action = ActionClient(self.node, ComputePathToPose, f"{self._ns}/compute_path_to_pose")
        return self._path_action

    def close(self) -> None:
        """Stop spinning, wait for the spin thread, and destroy the client node."""
        self._executor.shutdown(timeout_sec=5.0)
        self._thread.join(timeout=5.0)
        self.node.destroy_node()


def init_context(domain_id: int | None = None) -> Context:
    """A fresh initialised rclpy context (optionally on ``domain_id``)."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    return ctx


_ORDER = ("status", "error_msg", "optimizer", "seed", "instance", "waypoints", "total", "F1_length",
          "F1_length_weighted", "F2_threat", "F2_threat_weighted", "F3_altitude", "F3_altitude_weighted",
          "F4_smoothness", "F4_smoothness_weighted", "feasible", "collisions", "nfev", "budget", "evals_at_best",
          "stop_reason",
          "planning_time", "recording")


def summary(plan: Path | None, vals: dict[str, str] | None) -> str:
    """A human-readable summary of a plan and its ``~/cost`` values."""
    import numpy as np

    from uav_planner.ros.msgs import path_msg_to_array

    lines = []
    pts = path_msg_to_array(plan) if plan is not None else np.empty((0, 3))
    lines.append(f"path: {len(pts)} poses in frame {plan.header.frame_id if plan is not None else '?'}")
    if len(pts):
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        lines.append(f"  from ({pts[0, 0]:.1f}, {pts[0, 1]:.1f}, {pts[0, 2]:.1f}) to ({pts[-1, 0]:.1f}, "
                     f"{pts[-1, 1]:.1f}, {pts[-1, 2]:.1f}) m, 3-D length {length:.1f} m")
    lines.append("cost breakdown (~/cost):")
    vals = vals or {}
    for k in [*(k for k in _ORDER if k in vals), *(k for k in vals if k not in _ORDER)]:
        if vals[k] != "":
            lines.append(f"  {k:<24} {vals[k]}")
    return "\n".join(lines)
