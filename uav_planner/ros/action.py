"""The ``compute_path_to_pose`` action server: Nav2's ``nav2_msgs/action/ComputePathToPose`` on the node.

A Nav2 client (``nav2_simple_commander``'s ``BasicNavigator.getPath()``, the behaviour tree's
``ComputePathToPose`` node, any ``rclpy.action.ActionClient``) calls the node as it calls Nav2's
``planner_server``. Each goal becomes a :class:`~uav_planner.core.scheduler.Job` of source
:data:`~uav_planner.core.scheduler.ACTION`, which the scheduler treats as a goal: the newest goal
(action or ``goal_pose``) supersedes every older one, ``get_plan`` calls are queued beside them.

* ``goal`` (``PoseStamped``, frame ``map``): the goal, with the node's ``z`` rule (``z = 0``:
  ``default_altitude`` above the terrain);
* ``use_start`` false: plan from the node's current start (``initialpose``, else the
  instance's), as a ``goal_pose`` does; true: from ``start`` (same checks as a goal);
* ``planner_id``: an optimizer of the registry (``uavcore.OPTIMIZERS``, case-insensitive) for this
  goal only; empty: the node's ``optimizer`` parameter. An unknown one is ``INVALID_PLANNER``
  and ``error_msg`` lists the valid names;
* result: ``path`` (the planned path, also published on ``plan``), ``planning_time``,
  ``error_code`` (:data:`~uav_planner.core.errors.NAV2_CODES`: Nav2's code for the node's
  status) and ``error_msg`` (``"<STATUS> (<code>): <reason>"``, empty on success). The goal
  succeeds on ``OK``; it is canceled when its client's cancel request stopped it, and aborted
  otherwise (an error, a newer goal, the node's shutdown);
* feedback: Nav2's feedback message has no fields; the node sends one (empty) feedback message
  each time it publishes a best-so-far path on ``~/progress`` (at most ``progress_rate`` Hz),
  where the path itself is;
* cancel: accepted at once; it stops the planning like every other stop (``should_stop``, within
  milliseconds at every stage).

The type comes from the real ``nav2_msgs`` where it is installed, else from the node's own
interface package of that name (``uav_planner/interfaces/nav2_msgs``, built by ``make setup`` or
``python -m uav_planner.tools.interfaces``): the same definition, so the same types on the wire.
Without either, the node serves everything else and says once how to get the action
(:func:`action_type`).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from typing import Any

from builtin_interfaces.msg import Duration
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node

from uav_planner.core.errors import PlannerError, PlanStatus, nav2_error
from uav_planner.core.planner import PlanOutcome, PlanRequest
from uav_planner.core.scheduler import ACTION, Job, Scheduler
from uav_planner.core.settings import canonical_optimizer
from uav_planner.ros.msgs import pose_position
from uav_planner.ros.parameters import NodeParameters
from uavcore.errors import UnknownOptimizerError

__all__ = ["ACTION_NAME", "CANCEL_POLL_S", "MISSING_ACTION", "PathToPoseServer", "action_type", "result_of"]

ACTION_NAME = "compute_path_to_pose"
"""The action's name, relative to the node's namespace (Nav2's ``planner_server`` uses the same)."""

CANCEL_POLL_S = 0.05
"""How often a waiting goal looks whether the node is shutting down."""

MISSING_ACTION = ("the compute_path_to_pose action is off: nav2_msgs is not installed (Nav2's, or the node's own "
                  "interface package: run `python -m uav_planner.tools.interfaces` with this Python, which "
                  "`make setup` does; docs/install.md); goal_pose and get_plan work as always")
"""What the node logs when it has no ``ComputePathToPose`` type."""


def action_type() -> Any | None:
    """``nav2_msgs.action.ComputePathToPose``, or ``None`` when no ``nav2_msgs`` provides it."""
    try:
        from nav2_msgs.action import ComputePathToPose
    except ImportError:
        return None
    return ComputePathToPose


def _duration(seconds: float) -> Duration:
    s = max(0.0, float(seconds))
    sec = int(s)
    return Duration(sec=sec, nanosec=min(999_999_999, int(round((s - sec) * 1e9))))


def result_of(result_type: type, outcome: PlanOutcome, path: Any) -> Any:
    """The ``ComputePathToPose.Result`` of a settled outcome: ``path`` (the path message, or an empty
    one), ``planning_time``, and ``error_code`` / ``error_msg`` (:func:`~uav_planner.core.errors.nav2_error`)."""
    res = result_type()
    res.path = path
    res.planning_time = _duration(outcome.planning_time)
    res.error_code, res.error_msg = nav2_error(outcome.status, outcome.message)
    return res


class _Goal:
    """One action goal in flight: its job and whether its client asked to cancel it."""

    def __init__(self, job: Job) -> None:
        self.job = job
        self.cancel_asked = threading.Event()


class PathToPoseServer:
    """The ``compute_path_to_pose`` action server on ``node`` (see the module docstring).

    Args:
        node: the node to serve on (plain or lifecycle).
        action: the ``ComputePathToPose`` type (:func:`action_type`).
        scheduler: the shell's scheduler (request numbers, submit, cancel).
        parameters: the node's parameters (the snapshot of a goal answered at once).
        refuse: ``refuse(rid, source)``: the reason when the node refuses requests now (it has then said
            so on ``~/cost``), else ``None``; a refused goal is aborted with ``NOT_READY`` and that reason.
        empty_path: a new empty ``nav_msgs/Path`` in ``map``.
        group: the callback group of the node's inputs.
        log: the node's logger (a callable returning it).
    """

    def __init__(self, node: Node, action: Any, scheduler: Scheduler, parameters: NodeParameters, *,
                 refuse: Callable[[int, str], str | None], empty_path: Callable[[], Any],
                 group: CallbackGroup, log: Callable[[], Any]) -> None:
        self._action = action
        self._scheduler = scheduler
        self._parameters = parameters
        self._refuse = refuse
        self._empty_path = empty_path
        self._log = log
        self._lock = threading.Lock()
        self._goals: dict[bytes, _Goal] = {}
        self._feedback: dict[int, Any] = {}  # request number -> its goal handle (for feedback)
        self._server = ActionServer(node, action, ACTION_NAME, self._execute, callback_group=group,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=self._on_cancel)

    def destroy(self) -> None:
        """Destroy the action server (the managed node's cleanup)."""
        self._server.destroy()

    # ------------------------------------------------------------------ feedback
    def feedback(self, rid: int) -> None:
        """Send one (empty) feedback message to request ``rid``'s goal, if it is an action goal in flight."""
        with self._lock:
            handle = self._feedback.get(rid)
        if handle is None:
            return
        try:
            handle.publish_feedback(self._action.Feedback())
        except Exception:  # noqa: BLE001 - the goal ended or the context went down meanwhile
            pass

    # ------------------------------------------------------------------ goals
    def _job(self, rid: int, goal: Any) -> Job:
        """The job of an action goal; an invalid goal gets its error outcome (it still supersedes)."""
        params = self._parameters.current
        job = Job(PlanRequest(goal=(0.0, 0.0, 0.0), source=ACTION, request_id=rid), params)
        try:
            if goal.planner_id.strip():
                try:
                    job.overrides = {"optimizer": canonical_optimizer(goal.planner_id.strip())}
                except UnknownOptimizerError as exc:  # said with the valid names
                    job.outcome = PlanOutcome(PlanStatus.INVALID_PLANNER,
                                              f"planner_id {goal.planner_id!r} names no optimizer: {exc}")
                    return job
                job.params = dataclasses.replace(params, **job.overrides)
            xyz = pose_position(goal.goal, "goal")
            start = pose_position(goal.start, "start") if goal.use_start else None
        except PlannerError as exc:
            job.outcome = PlanOutcome(exc.status, str(exc))
        else:
            job.request = PlanRequest(goal=xyz, start=start, source=ACTION, request_id=rid)
        return job

    def _execute(self, handle: Any) -> Any:
        """Plan one goal (an executor thread waits here until it is answered) and end it."""
        rid = self._scheduler.arrive()
        refused = self._refuse(rid, ACTION)
        if refused is not None:
            out = PlanOutcome(PlanStatus.NOT_READY, refused)
            handle.abort()
            return result_of(self._action.Result, out, self._empty_path())
        job = self._job(rid, handle.request)
        if job.outcome is None:
            g = handle.request.goal.pose.position
            self._log().info(f"goal {rid} ({ACTION}): ({g.x:.2f}, {g.y:.2f}, {g.z:.2f})"
                             + (f", planner_id {job.overrides['optimizer']}" if job.overrides else "")
                             + (", use_start" if handle.request.use_start else ""))
        entry = _Goal(job)
        key = bytes(handle.goal_id.uuid)
        with self._lock:
            self._goals[key] = entry
            self._feedback[rid] = handle
        try:
            self._scheduler.submit(job)
            while not job.wait(CANCEL_POLL_S):
                if handle.is_cancel_requested and not entry.cancel_asked.is_set():  # asked before it was known
                    entry.cancel_asked.set()
                    self._scheduler.cancel(rid, "its action client's cancel request")
                if self._scheduler.stopping:
                    self._scheduler.wait(job)  # the shutdown answers it
                    break
        finally:
            with self._lock:
                self._goals.pop(key, None)
                self._feedback.pop(rid, None)
        return self._end(handle, entry)

    def _end(self, handle: Any, entry: _Goal) -> Any:
        """Put the goal in its terminal state and give its result."""
        job = entry.job
        out = job.outcome if job.outcome is not None else PlanOutcome(
            PlanStatus.UNKNOWN, f"request {job.rid} ended without an answer")
        path = job.path if (out.ok and job.path is not None) else self._empty_path()
        result = result_of(self._action.Result, out, path)
        try:
            if out.ok:
                handle.succeed()
            elif out.status == PlanStatus.CANCELLED and entry.cancel_asked.is_set():
                # rclpy moves the goal to CANCELING right after the cancel callback returns
                self._wait_canceling(handle)
                if handle.is_cancel_requested:
                    handle.canceled()
                else:
                    handle.abort()
            else:
                handle.abort()
        except Exception as exc:  # noqa: BLE001 - the context went down (shutdown): nothing more to say
            self._log().warning(f"request {job.rid} ({ACTION}): its goal could not be ended: {exc!r}")
        return result

    @staticmethod
    def _wait_canceling(handle: Any, timeout: float = 1.0) -> None:
        end = time.monotonic() + timeout
        while not handle.is_cancel_requested and time.monotonic() < end:
            time.sleep(0.005)

    def _on_cancel(self, handle: Any) -> CancelResponse:
        """Accept every cancel request and stop the goal's planning at once."""
        with self._lock:
            entry = self._goals.get(bytes(handle.goal_id.uuid))
        if entry is not None:
            entry.cancel_asked.set()
            self._scheduler.cancel(entry.job.rid, "its action client's cancel request")
        return CancelResponse.ACCEPT
