"""The managed (lifecycle) variant of the planner node, as Nav2's ``planner_server`` is.

Run it with ``ros2 run uav_planner uav_planner_lifecycle_node`` (or the console script of
that name, or ``python -m uav_planner.ros.lifecycle_node``); it takes the same ``--ros-args``
as the plain node (``python -m uav_planner``, ``uav_planner_node``), which stays the
default. Drive it through the standard lifecycle services ``~/change_state`` and
``~/get_state`` (``lifecycle_msgs``):

* **unconfigured** (at start): only the parameters and the lifecycle services exist;
  parameter changes are validated as on the plain node.
* **configure**: creates the node's topics, the ``get_plan`` service and the
  ``compute_path_to_pose`` action server, loads the start-up
  instance and runs the Numba warm-up; it returns when the node could plan. It fails (back
  to unconfigured, everything released) when the instance cannot be loaded.
* **inactive**: goals on ``goal_pose``, ``get_plan`` calls and ``compute_path_to_pose`` goals are
  refused: each gets a ``NOT_READY`` status on ``~/cost`` whose ``error_msg`` names the lifecycle
  state (and ``lifecycle_state`` the state itself), a logged warning; ``get_plan`` answers with an
  empty plan, an action goal is aborted with that reason in ``error_msg``. Heightmaps, threats
  and starts are still taken in. ``plan``, ``~/progress``
  and the markers are lifecycle publishers: they publish only while active; ``~/cost`` is
  a plain publisher (the refusals and ``READY`` are seen in every state).
* **activate**: goals and ``get_plan`` are served exactly as by the plain node; the scene's
  markers are published again.
* **deactivate**: stops accepting new requests; a request already accepted is finished and
  answered (on ``~/cost`` and to its ``get_plan`` caller; ``plan`` is off while inactive).
* **cleanup** / **shutdown**: cancel a running plan, stop the planning thread, close the
  recording, drop the environment and destroy every topic and service that configure
  created. After shutdown (state finalized) the process exits with code 0.
* **a transition that is not valid in the current state** (activate or cleanup while
  unconfigured, configure while inactive, activate while active, an unknown id or label):
  answered ``success = false``, a warning names the state and the transitions it has, and
  the node stays where it was. (rclpy's own ``~/change_state`` lets the state machine's
  ``RCLError`` escape the service callback, which ends the executor and the process:
  ros2/rclpy#1209, still in the ``ros-jazzy-rclpy`` 7.1.6 wheel; the node answers such a
  request itself, see :meth:`LifecyclePlannerNode._on_change_state`.)

The node composes the plain node's parts (:mod:`uav_planner.ros.node`): the parameters
(:class:`~uav_planner.ros.parameters.NodeParameters`, declared at construction and validated
in every state), and at configure the publishers (:class:`~uav_planner.ros.interface.Publishers`,
lifecycle ones) and the :class:`~uav_planner.ros.shell.PlannerShell`, given a gate that refuses
requests unless active and the request counter of the node's whole life. Cleanup destroys
exactly those handles.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

if __name__ == "__main__":  # run as `python -m`: a Python without rclpy gets what to install, not a traceback
    from uav_planner.rclpy_check import require_rclpy

    require_rclpy("python -m uav_planner.ros.lifecycle_node")

from diagnostic_msgs.msg import DiagnosticStatus
from lifecycle_msgs.srv import ChangeState
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from uav_planner.core.scheduler import RequestCounter
from uav_planner.core.settings import PlannerParams
from uav_planner.ros.interface import Publishers
from uav_planner.ros.parameters import NodeParameters
from uav_planner.ros.shell import PlannerShell

__all__ = ["FINALIZE_GRACE_S", "LifecyclePlannerNode", "main"]

FINALIZE_GRACE_S = 1.0
"""Seconds between the shutdown transition and the end of the process (its answer goes out first)."""


class LifecyclePlannerNode(LifecycleNode):
    """The planner as a managed node (see the module docstring for the states).

    Args:
        node_name: ROS node name (default ``uav_planner``, the plain node's).
        startup_errors: problems found before the node existed; reported at (the first) configure.
        **kwargs: passed to :class:`rclpy.lifecycle.LifecycleNode` (``context``,
            ``parameter_overrides``...).
    """

    def __init__(self, node_name: str = "uav_planner", *, startup_errors: list[str] | None = None,
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.parameters = NodeParameters(self)
        self._problems = [*(startup_errors or []), *self.parameters.problems]  # reported at configure
        self._counter = RequestCounter()  # request numbers for the node's whole life
        self._lc_lock = threading.Lock()
        self._active = threading.Event()
        self._finalized = threading.Event()
        self._lc_state = "unconfigured"
        self._handles: Publishers | None = None  # created by configure, destroyed by cleanup
        self.shell: PlannerShell | None = None
        # answer invalid transitions ourselves (rclpy's callback raises and kills the process)
        self._rclpy_change_state = self._service_change_state.callback
        self._service_change_state.callback = self._on_change_state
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

    @property
    def params(self) -> PlannerParams:
        """The current parameter snapshot."""
        return self.parameters.current

    def _gate(self, source: str) -> tuple[str, dict[str, Any]] | None:
        """The shell's gate: refuse requests unless active."""
        if self._active.is_set():
            return None
        state = self._lc_state
        return (f"{source} request refused: the node is {state}; a managed planner serves requests only "
                "when active (lifecycle transition 'activate' on ~/change_state)", {"lifecycle_state": state})

    def _status(self, message: str, values: dict[str, Any]) -> None:
        if self.shell is not None:
            self.shell.status(DiagnosticStatus.OK, message, values)

    # ------------------------------------------------------------------ transitions
    def _available(self) -> list[tuple[int, str]]:
        """``(id, label)`` of the transitions valid in the current state (the state machine's list)."""
        return [(int(t[0]), str(t[1])) for t in self._state_machine.available_transitions]

    def _on_change_state(self, req: ChangeState.Request, resp: ChangeState.Response) -> ChangeState.Response:
        """``~/change_state``: a transition valid in the current state goes to rclpy's handler;
        any other is answered ``success = false`` here, and the state stays as it was.

        rclpy's handler calls the state machine's ``trigger_transition_by_id``, which raises
        ``RCLError`` for a transition that the current state does not have; raised from a service
        callback, that error ends the executor (ros2/rclpy#1209). It is checked first, and an error
        that still escapes is answered as a failed transition too.
        """
        tid, label = int(req.transition.id), str(req.transition.label)
        state = self._state_machine.current_state[1]
        valid = self._available()
        if not (any(label == lb for _, lb in valid) if label else any(tid == i for i, _ in valid)):
            names = ", ".join(f"{lb} ({i})" for i, lb in valid) or "none"
            self.get_logger().warning(f"transition {label or tid!r} refused: it is not valid in state {state!r} "
                                      f"(valid there: {names}); the node stays {state}")
            resp.success = False
            return resp
        try:
            return self._rclpy_change_state(req, resp)
        except Exception as exc:  # noqa: BLE001 - answered as a failed transition, the node lives on
            self.get_logger().error(f"transition {label or tid!r} from {state!r} failed: {exc!r}; "
                                    f"the node is {self._state_machine.current_state[1]}")
            resp.success = False
            return resp

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Create the interface, load the instance and warm up; SUCCESS once the node could plan."""
        t0 = time.monotonic()
        with self._lc_lock:
            problems, self._problems = self._problems, []
            try:
                self._handles = Publishers.create(self, lifecycle=True)
                self.shell = PlannerShell(self, self._handles, self.parameters, problems=problems,
                                          counter=self._counter, gate=self._gate)
            except Exception as exc:  # noqa: BLE001 - reported as a failed transition
                self.get_logger().error(f"configure failed: {exc!r}")
                self._release()
                return TransitionCallbackReturn.FAILURE
            shell = self.shell
            if shell.environment is None:
                self.get_logger().error(f"configure failed: the start-up instance {self.params.instance!r} could not "
                                        "be loaded (see the error above); the node stays unconfigured")
                self._release()
                return TransitionCallbackReturn.FAILURE
        while not shell.wait_ready(0.2):
            if not shell.scheduler.alive:
                self.get_logger().error("configure failed: the planning thread stopped during warm-up")
                with self._lc_lock:
                    self._release()
                return TransitionCallbackReturn.FAILURE
        self._lc_state = "inactive"
        self.get_logger().info(f"configured in {time.monotonic() - t0:.2f} s: instance {shell.environment.source}, "
                               f"optimizer {self.params.optimizer}, warm-up done; inactive until activated")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start serving goals and ``get_plan``; the lifecycle publishers go on."""
        ret = super().on_activate(state)
        self._active.set()
        self._lc_state = "active"
        self.get_logger().info("active: serving goal_pose and get_plan")
        if self.shell is not None:
            self.shell.publish_scene()  # the latched markers, now that their publishers are on
        self._status("active: serving goal_pose and get_plan", {"status": "ACTIVE", "lifecycle_state": "active"})
        return ret

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop accepting requests (one already accepted is finished and answered)."""
        self._active.clear()
        self._lc_state = "inactive"
        msg = "inactive: goal_pose and get_plan are refused until the node is activated"
        self.get_logger().info(msg)
        self._status(msg, {"status": "INACTIVE", "lifecycle_state": "inactive"})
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
        """Stop the worker, close the recording, destroy the shell's inputs and the publishers."""
        self._active.clear()
        shell, self.shell = self.shell, None
        if shell is not None:
            shell.destroy()
        pubs, self._handles = self._handles, None
        if pubs is not None:
            self.destroy_publisher(pubs.cost)
            for p in (pubs.plan, pubs.progress, pubs.threats, pubs.terrain):
                self.destroy_lifecycle_publisher(p)
        self._lc_state = "unconfigured"

    def destroy_node(self) -> None:
        """Release what configure created (if anything), then destroy the node."""
        with self._lc_lock:
            self._release()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the managed planner node until SIGINT, external shutdown or the shutdown transition.

    Args:
        args: command line (default ``sys.argv``), including ``--ros-args``.

    Returns:
        0.
    """
    from uav_planner.ros.spin import init_ros, spin

    startup_errors = init_ros(args)
    return spin(lambda: LifecyclePlannerNode(startup_errors=startup_errors),
                finished=lambda node: node.finalized)  # type: ignore[attr-defined]


if __name__ == "__main__":
    sys.exit(main())
