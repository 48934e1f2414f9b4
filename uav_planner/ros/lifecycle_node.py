"""The managed (lifecycle) variant of the planner node, as Nav2's ``planner_server`` is.

Run it with ``ros2 run uav_planner uav_planner_lifecycle_node`` (or the console script of
that name, or ``python -m uav_planner.ros.lifecycle_node``); it takes the same ``--ros-args``
as the plain node (``python -m uav_planner``, ``uav_planner_node``), which stays the
default. Drive it through the standard lifecycle services ``~/change_state`` and
``~/get_state`` (``lifecycle_msgs``):

* **unconfigured** (at start): only the parameters and the lifecycle services exist;
  parameter changes are validated as on the plain node.
* **configure**: creates the node's topics and the ``get_plan`` service, loads the start-up
  instance and runs the Numba warm-up; it returns when the node could plan. It fails (back
  to unconfigured, everything released) when the instance cannot be loaded.
* **inactive**: goals on ``goal_pose`` and ``get_plan`` calls are refused: each gets a
  ``NOT_READY`` status on ``~/cost`` whose ``error_msg`` names the lifecycle state (and
  ``lifecycle_state`` the state itself), a logged warning, and ``get_plan`` answers with an
  empty plan. Heightmaps, threats and starts are still taken in.
* **activate**: goals and ``get_plan`` are served exactly as by the plain node.
* **deactivate**: stops accepting new requests; a request already accepted is finished and
  answered.
* **cleanup** / **shutdown**: cancel a running plan, stop the planning thread, close the
  recording, drop the environment and destroy every topic and service that configure
  created. After shutdown (state finalized) the process exits with code 0.

Everything between configure and cleanup is the plain node's own machinery
(:class:`uav_planner.ros.node.PlannerNode`): this class only defers its start to configure,
gates the two request entry points and releases what configure created.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from uav_planner.core.errors import PlanStatus
from uav_planner.core.geometry import MAP_FRAME
from uav_planner.ros.node import PlannerNode
from uav_planner.ros.parameters import apply_changes, validate_changes

__all__ = ["FINALIZE_GRACE_S", "LifecyclePlannerNode", "main"]

FINALIZE_GRACE_S = 1.0
"""Seconds between the shutdown transition and the end of the process (its answer goes out first)."""


class LifecyclePlannerNode(PlannerNode, LifecycleNode):
    """The planner as a managed node (see the module docstring for the states).

    Args:
        node_name: ROS node name (default ``uav_planner``, the plain node's).
        startup_errors: problems found before the node existed; reported at configure.
        **kwargs: passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``,
            ``parameter_overrides``...).
    """

    def __init__(self, node_name: str = "uav_planner", *, startup_errors: list[str] | None = None,
                 **kwargs: Any) -> None:
        self._lc_lock = threading.Lock()
        self._active = threading.Event()
        self._finalized = threading.Event()
        self._configured = False
        self._lc_state = "unconfigured"
        self._deferred_problems: list[str] = []
        self._created: dict[str, list[Any]] = {}
        # PlannerNode.__init__ declares the parameters and calls self._start, deferred below.
        super().__init__(node_name, startup_errors=startup_errors, **kwargs)
        self.add_on_set_parameters_callback(self._on_set_parameters_unconfigured)
        self.get_logger().info("managed planner node created (unconfigured): configure, then activate, "
                               "through ~/change_state")

    # ------------------------------------------------------------------ state
    @property
    def lifecycle_state(self) -> str:
        """``unconfigured``, ``inactive``, ``active`` or ``finalized``."""
        return self._lc_state

    @property
    def finalized(self) -> bool:
        """True once the shutdown transition is done (the process then exits)."""
        return self._finalized.is_set()

    def _start(self, problems: list[str]) -> None:
        # Called by PlannerNode.__init__: keep the problems for configure instead of starting.
        self._deferred_problems = list(problems)

    def _on_set_parameters_unconfigured(self, changes: list[Any]) -> SetParametersResult:
        """The on-set check while the planner's own callback is not installed (unconfigured)."""
        reason = validate_changes(changes, self._params)
        if reason is not None:
            self.get_logger().warning(f"parameter change rejected: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        self._params = apply_changes(changes, self._params)
        return SetParametersResult(successful=True)

    def _entities(self) -> dict[str, set[Any]]:
        return {"publisher": set(self.publishers), "subscription": set(self.subscriptions),
                "service": set(self.services), "client": set(self.clients), "timer": set(self.timers)}

    # ------------------------------------------------------------------ transitions
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Create the interface, load the instance and warm up; SUCCESS once the node could plan."""
        t0 = time.monotonic()
        with self._lc_lock:
            before = self._entities()
            self.remove_on_set_parameters_callback(self._on_set_parameters_unconfigured)
            self._configured = True
            problems, self._deferred_problems = self._deferred_problems, []
            try:
                super()._start(problems)
            except Exception as exc:  # noqa: BLE001 - reported as a failed transition
                self.get_logger().error(f"configure failed: {exc!r}")
                self._record_created(before)
                self._release()
                return TransitionCallbackReturn.FAILURE
            self._record_created(before)
            if self._env is None:
                self.get_logger().error(f"configure failed: the start-up instance {self._params.instance!r} could not "
                                        "be loaded (see the error above); the node stays unconfigured")
                self._release()
                return TransitionCallbackReturn.FAILURE
        while not self.wait_ready(0.2):
            if not self._worker.is_alive():
                self.get_logger().error("configure failed: the planning thread stopped during warm-up")
                with self._lc_lock:
                    self._release()
                return TransitionCallbackReturn.FAILURE
        self._lc_state = "inactive"
        self.get_logger().info(f"configured in {time.monotonic() - t0:.2f} s: instance {self._env.source}, "
                               f"optimizer {self._params.optimizer}, warm-up done; inactive until activated")
        return TransitionCallbackReturn.SUCCESS

    def _record_created(self, before: dict[str, set[Any]]) -> None:
        after = self._entities()
        self._created = {kind: [e for e in after[kind] if e not in before[kind]] for kind in after}

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start serving goals and ``get_plan``."""
        self._active.set()
        self._lc_state = "active"
        self.get_logger().info("active: serving goal_pose and get_plan")
        self._publish_status(DiagnosticStatus.OK, "active: serving goal_pose and get_plan",
                             {"status": "ACTIVE", "lifecycle_state": "active"})
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop accepting requests (one already accepted is finished and answered)."""
        self._active.clear()
        self._lc_state = "inactive"
        msg = "inactive: goal_pose and get_plan are refused until the node is activated"
        self.get_logger().info(msg)
        self._publish_status(DiagnosticStatus.OK, msg, {"status": "INACTIVE", "lifecycle_state": "inactive"})
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release everything configure created; back to unconfigured."""
        with self._lc_lock:
            self._release()
        self.get_logger().info("cleaned up: unconfigured")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release everything (from any primary state); the node is then finalized."""
        with self._lc_lock:
            self._release()
        self._lc_state = "finalized"
        self.get_logger().info(f"shut down from {state.label}: finalized")
        # rclpy publishes the transition and answers ~/change_state only after this returns; the
        # process ends (context shut down) once `finalized` is set, so set it a moment later
        # (FINALIZE_GRACE_S) for that answer to go out even on a loaded machine
        threading.Timer(FINALIZE_GRACE_S, self._finalized.set).start()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: release everything and go back to unconfigured."""
        with self._lc_lock:
            self._release()
        self.get_logger().error(f"error while in transition from {state.label}: released, unconfigured")
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        """Stop the worker, close the recording, drop the scene, destroy the created entities."""
        self._active.clear()
        if self._configured:
            if hasattr(self, "_worker"):
                self.shutdown()
            try:
                self.remove_on_set_parameters_callback(self._on_set_parameters)
            except ValueError:  # configure failed before installing it
                pass
            destroy = {"publisher": self.destroy_publisher, "subscription": self.destroy_subscription,
                       "service": self.destroy_service, "client": self.destroy_client,
                       "timer": self.destroy_timer}
            for kind, entities in self._created.items():
                for e in entities:
                    destroy[kind](e)
            self._created = {}
            self._env = None
            self._last_outcome = None
            self._configured = False
            self.add_on_set_parameters_callback(self._on_set_parameters_unconfigured)
        self._lc_state = "unconfigured"

    # ------------------------------------------------------------------ the gate
    def _refuse(self, source: str) -> None:
        state = self._lc_state
        reason = (f"{source} request refused: the node is {state}; a managed planner serves requests only "
                  "when active (lifecycle transition 'activate' on ~/change_state)")
        self.get_logger().warning(reason)
        try:
            self._publish_status(DiagnosticStatus.ERROR, reason,
                                 {"status": PlanStatus.NOT_READY.name, "error_code": int(PlanStatus.NOT_READY),
                                  "error_msg": reason, "request_id": self._arrive()[0], "source": source,
                                  "lifecycle_state": state})
        except Exception as exc:  # noqa: BLE001 - ~/cost destroyed by a cleanup racing this call
            self.get_logger().warning(f"refusal status not published: {exc}")

    def _on_goal(self, msg: Any) -> None:
        if not self._active.is_set():
            self._refuse("goal_pose")
            return
        super()._on_goal(msg)

    def _on_get_plan(self, request: GetPlan.Request, response: GetPlan.Response) -> GetPlan.Response:
        if not self._active.is_set():
            self._refuse("get_plan")
            response.plan = Path()
            response.plan.header.frame_id = MAP_FRAME
            response.plan.header.stamp = self._stamp()
            return response
        return super()._on_get_plan(request, response)

    def destroy_node(self) -> None:
        """Release what configure created (if anything), then destroy the node."""
        with self._lc_lock:
            self._release()
        super(PlannerNode, self).destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the managed planner node until SIGINT, external shutdown or the shutdown transition.

    Args:
        args: command line (default ``sys.argv``), including ``--ros-args``.

    Returns:
        0.
    """
    from uav_planner.__main__ import init_ros, spin

    startup_errors = init_ros(args)
    return spin(lambda: LifecyclePlannerNode(startup_errors=startup_errors),
                finished=lambda node: node.finalized)  # type: ignore[attr-defined]


if __name__ == "__main__":
    sys.exit(main())
