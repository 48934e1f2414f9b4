"""The planner's ROS shell on any rclpy node: ROS messages in, :class:`~uav_planner.core.scheduler.Job` s
to the scheduler, outcomes out as ROS messages.

:class:`PlannerShell` is what the plain node (:mod:`uav_planner.ros.node`) and the managed
node (:mod:`uav_planner.ros.lifecycle_node`) both compose. It is given its handles: the
node to create its subscriptions and service on, the publishers (:class:`Publishers`,
created by the owner: plain or lifecycle ones), the parameters (:class:`NodeParameters`),
the request counter and an optional gate that refuses requests (the managed node's
lifecycle state). It also creates the ``compute_path_to_pose`` action server
(:class:`~uav_planner.ros.action.PathToPoseServer`) where a ``nav2_msgs`` provides the type.
It holds the scene (the environment the inputs edit), the recording
session and the scheduler; request order, supersession, the ``get_plan`` queue and the
worker are the scheduler's (:mod:`uav_planner.core.scheduler`).

Threading: callbacks run concurrently on a ``MultiThreadedExecutor`` in one reentrant
callback group; a ``get_plan`` callback blocks its executor thread until its request is
answered (:data:`~uav_planner.ros.interface.EXECUTOR_THREADS`). ``_env_lock`` guards the
scene; the worker takes the scene when a request starts, so a running plan finishes on the
scene it started with. After the ROS context is shut down (SIGINT/SIGTERM) nothing is
published and log lines go to stderr.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from uav_planner.core.errors import InvalidThreatsError, PlannerError, PlanStatus
from uav_planner.core.geometry import MAP_FRAME, MapGeometry
from uav_planner.core.planner import (
    INSTANCE_CONSTANTS,
    Environment,
    PlanOutcome,
    PlanRequest,
    checked_endpoint,
    load_environment,
    plan,
    warm_up,
)
from uav_planner.core.scheduler import CALL, GOAL, SHUTDOWN_WAIT_S, Job, RequestCounter, Scheduler
from uav_planner.ros.action import MISSING_ACTION, PathToPoseServer, action_type
from uav_planner.ros.diagnostics import diagnostics, outcome_values
from uav_planner.ros.interface import IN_QOS, SERVICE_QOS, Publishers
from uav_planner.ros.markers import terrain_to_markers, threats_to_markers
from uav_planner.ros.msgs import (
    apply_threat_markers,
    image_to_heightmap,
    markers_from_wire,
    path_to_msg,
    pose_position,
    wire_frame,
)
from uav_planner.ros.parameters import NodeParameters
from uav_planner.ros.recording import RecordingSession

__all__ = ["CALLER_POLL_S", "Gate", "PlannerShell"]

CALLER_POLL_S = 0.05
"""How often a waiting ``get_plan`` callback looks whether its caller is still there."""

Gate = Callable[[str], "tuple[str, dict[str, Any]] | None"]
"""``gate(source)``: ``None`` to serve a request, or ``(reason, extra ~/cost values)`` to refuse it."""


class _StderrLogger:
    """Logger used after shutdown: same line shape as rcutils' console output, no ``/rosout``."""

    def __init__(self, name: str) -> None:
        self._name = name

    def _emit(self, level: str, msg: str) -> None:
        print(f"[{level}] [{time.time():.9f}] [{self._name}]: {msg}", file=sys.stderr, flush=True)

    def info(self, msg: str) -> None:
        self._emit("INFO", msg)

    def warning(self, msg: str) -> None:
        self._emit("WARN", msg)

    def error(self, msg: str) -> None:
        self._emit("ERROR", msg)


class PlannerShell:
    """The planner's topics, service, scene, recording and scheduler on ``node``.

    Constructing it loads the start-up instance, creates the subscriptions and the service on
    ``node`` and starts the worker (it warms up, then publishes ``READY``).

    Args:
        node: the rclpy node (plain or lifecycle) to create the inputs on.
        publishers: the publishers to answer on.
        parameters: the node's parameters.
        problems: start-up problems to report (with ``INVALID_CONFIG`` on ``~/cost``).
        counter: the node's request numbers (default: a new counter).
        gate: refuses requests while it says so (default: serve everything).
    """

    def __init__(self, node: Node, publishers: Publishers, parameters: NodeParameters, *,
                 problems: list[str] | None = None, counter: RequestCounter | None = None,
                 gate: Gate | None = None) -> None:
        self._node = node
        self._pub = publishers
        self._parameters = parameters
        self._gate = gate
        problems = list(problems or [])
        params = parameters.current

        self._env_lock = threading.Lock()
        self._env: Environment | None = None
        self._start_hint: tuple[float, float, float] | None = None
        try:
            self._env = load_environment(params.instance)
        except Exception as exc:  # noqa: BLE001 - reported, the node keeps serving
            problems.append(f"instance {params.instance!r} could not be loaded: {exc}")

        # the record folder is fixed at start-up (record_dir is read-only) and checked once
        self._recording = RecordingSession(params.record_dir, self._log, report=self._recording_off)
        if self._recording.error is not None and params.record:
            problems.append(f"{self._recording.error} (recording is off, planning goes on)")
        self._unsubscribe = parameters.subscribe(
            lambda names: self._recording.retry() if "record" in names else None)
        self._last_outcome: PlanOutcome | None = None  # owned by the worker (warm_start)

        for p in problems:
            self._log().error(p)
        if problems:
            self.status(DiagnosticStatus.ERROR, "start-up configuration problems: " + " | ".join(problems),
                        {"status": "INVALID_CONFIG", "error_code": int(PlanStatus.INVALID_CONFIG),
                         "error_msg": " | ".join(problems)})
        self._scene_lock = threading.Lock()  # one scene publication at a time, of the scene of then

        # created before the inputs (a callback may run as soon as they exist), started after them
        self.scheduler = Scheduler(self._plan, self._answer, snapshot=lambda: parameters.current,
                                   prologue=self._prologue, counter=counter,
                                   log_error=lambda line: self._log().error(line), on_stop=self._worker_stopped)
        group = ReentrantCallbackGroup()
        self._subscriptions = [
            # the stamped inputs are read from the wire, so a frame with a NUL in it is seen as sent
            node.create_subscription(PoseStamped, "goal_pose", self._from_wire(PoseStamped, self._on_goal, "goal_pose"),
                                     IN_QOS, callback_group=group, raw=True),
            node.create_subscription(PoseWithCovarianceStamped, "initialpose",
                                     self._from_wire(PoseWithCovarianceStamped, self._on_initialpose, "initialpose"),
                                     IN_QOS, callback_group=group, raw=True),
            node.create_subscription(Image, "heightmap", self._from_wire(Image, self._on_heightmap, "heightmap"),
                                     QoSProfile(depth=2), callback_group=group, raw=True),
            # read from the wire by rosbags' CDR reader: every marker's frame and namespace as sent
            node.create_subscription(MarkerArray, "threats", self._threats_from_wire, IN_QOS, callback_group=group,
                                     raw=True),
        ]
        self._service = node.create_service(GetPlan, "get_plan", self._on_get_plan, qos_profile=SERVICE_QOS,
                                            callback_group=group)
        # Nav2's ComputePathToPose, where a nav2_msgs provides it (Nav2's, or the node's own package)
        atype = action_type()
        self.action: PathToPoseServer | None = None
        if atype is None:
            self._log().warning(MISSING_ACTION)
        else:
            self.action = PathToPoseServer(node, atype, self.scheduler, parameters, refuse=self._refused,
                                           empty_path=self._empty_path, group=group, log=self._log)
        self.scheduler.start()
        # the start-up scene's markers (0.3-0.7 s of building and serialising) go out beside the
        # warm-up, not before it: the node is ready that much sooner
        threading.Thread(target=self.publish_scene, name="uav_planner.scene", daemon=True).start()

    # ------------------------------------------------------------------ state
    @property
    def environment(self) -> Environment | None:
        """The current scene (``None``: the start-up instance failed and no heightmap arrived)."""
        with self._env_lock:
            return self._env

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Block until warm-up is done."""
        return self.scheduler.ready.wait(timeout)

    def close(self, timeout: float = SHUTDOWN_WAIT_S) -> None:
        """Cancel the running plan (answered ``CANCELLED``), stop the worker, close the recording.
        Safe after the ROS context is shut down (nothing is published then) and twice."""
        self._unsubscribe()
        self.scheduler.shutdown(timeout)
        self._recording.close()

    def destroy(self) -> None:
        """:meth:`close`, then destroy the subscriptions and the service this shell created."""
        self.close()
        for sub in self._subscriptions:
            self._node.destroy_subscription(sub)
        self._node.destroy_service(self._service)
        if self.action is not None:
            self.action.destroy()
            self.action = None
        self._subscriptions = []

    # ------------------------------------------------------------------ publishing guards
    def _log(self) -> Any:
        """The node's logger, or a stderr logger once the context is shut down (rcl would fail to
        publish the line on ``/rosout`` then)."""
        return self._node.get_logger() if self._live() else _StderrLogger(self._node.get_name())

    def _live(self) -> bool:
        """False once the ROS context is shut down (SIGINT/SIGTERM): publishing would raise."""
        try:
            return bool(self._node.context.ok())
        except Exception:  # noqa: BLE001
            return False

    def _safe(self, fn: Any, *args: Any) -> bool:
        if not self._live():
            return False
        try:
            fn(*args)
            return True
        except Exception:  # noqa: BLE001 - the context went down between the check and the call
            return False

    def _stamp(self) -> Any:
        return self._node.get_clock().now().to_msg()

    def status(self, level: int | bytes, message: str, values: dict[str, Any]) -> None:
        """Publish one status on ``~/cost`` (nothing once the context is shut down); the owner
        publishes its own (a lifecycle transition) through it too."""
        env = self._env
        self._safe(lambda: self._pub.cost.publish(diagnostics(level, message, values,
                                                              hardware_id=env.source if env else "",
                                                              stamp=self._stamp())))

    def publish_scene(self) -> None:
        """Publish the threat and terrain markers of the current scene. The scene is read under
        the publication's lock, so the last publication is always of the newest scene."""
        with self._scene_lock:
            env = self.environment
            if env is None:
                return
            stamp = self._stamp()
            self._safe(self._pub.threats.publish, threats_to_markers(env.threats, env.display_top, stamp))
            self._safe(self._pub.terrain.publish, terrain_to_markers(env.H, env.geom, stamp))

    def _worker_stopped(self, reason: str) -> None:
        """The scheduler's worker ended: an ERROR status on ``~/cost`` (every request from now on
        is answered ``UNKNOWN`` at once, with this reason)."""
        self.status(DiagnosticStatus.ERROR, f"{reason}: the node plans nothing until it is restarted",
                    {"status": "WORKER_STOPPED", "error_code": int(PlanStatus.UNKNOWN), "error_msg": reason})

    def _recording_off(self, reason: str) -> None:
        """Say once on ``~/cost`` that recording turned off, and why (planning goes on)."""
        self.status(DiagnosticStatus.WARN, f"recording off: {reason}",
                    {"status": "RECORDING_OFF", "error_msg": reason, "recording": f"off: {reason}"})

    def _reject_input(self, what: str, exc: Exception) -> None:
        status = exc.status if isinstance(exc, PlannerError) else PlanStatus.UNKNOWN
        self._log().error(f"{what} rejected: {exc}")
        self.status(DiagnosticStatus.ERROR, f"{what} rejected: {exc}",
                    {"status": status.name, "error_code": int(status), "error_msg": str(exc), "input": what})

    def _empty_path(self) -> Path:
        path = Path()
        path.header.frame_id = MAP_FRAME
        path.header.stamp = self._stamp()
        return path

    # ------------------------------------------------------------------ scene inputs
    def _from_wire(self, msg_type: type, handler: Callable[[Any, str | None], None], what: str
                   ) -> Callable[[bytes], None]:
        """A raw subscription's callback: the message and its frame as sent (:func:`wire_frame`)."""

        def cb(raw: bytes) -> None:
            try:
                msg = deserialize_message(raw, msg_type)
            except Exception as exc:  # noqa: BLE001 - a message that does not decode is rejected, not fatal
                self._reject_input(what, PlannerError(f"the message could not be decoded: {exc}"))
                return
            handler(msg, wire_frame(raw))

        return cb

    def _on_initialpose(self, msg: PoseWithCovarianceStamped, frame: str | None = None) -> None:
        try:
            xyz = pose_position(msg, "start", frame)
        except PlannerError as exc:
            self._reject_input("initialpose", exc)
            return
        with self._env_lock:
            self._start_hint = xyz
            env = self._env
            if env is not None:
                self._env = env.with_start(xyz)
        # checked like a goal (map, terrain, altitude band) on arrival; the start is still the one
        # asked for, so every request from it is refused with the same reason until a valid one arrives
        if env is not None:
            try:
                checked_endpoint(env, self._parameters.current, xyz, "start")
            except PlannerError as exc:
                self._reject_input("initialpose", exc)
                return
        self._log().info(f"start set to ({xyz[0]:.6g}, {xyz[1]:.6g}, {xyz[2]:.6g})")

    def _on_heightmap(self, msg: Image, frame: str | None = None) -> None:
        p = self._parameters.current
        try:
            H = image_to_heightmap(msg, p.max_map_cells, frame)
            geom = MapGeometry(H.shape[0], H.shape[1], p.heightmap_resolution, p.heightmap_origin_x,
                               p.heightmap_origin_y)
        except PlannerError as exc:
            self._reject_input("heightmap", exc)
            return
        with self._env_lock:
            base = self._env
            if base is None:  # the start-up instance failed to load: the heightmap makes the scene
                base = Environment(H=H, geom=geom, start=self._start_hint, source="heightmap topic",
                                   constants=dict(INSTANCE_CONSTANTS))
            self._env, dropped = base.with_heightmap(H, geom)
        if dropped:
            self._log().warning(f"{len(dropped)} threat(s) cannot reach the new map (danger zone wholly off it); "
                                "they are kept and count again on a map they reach: "
                                + ", ".join(f"{ns}/{i}" for ns, i in dropped))
        self._log().info(f"heightmap {H.shape[0]}x{H.shape[1]} at {geom.resolution} m/cell received")
        self.publish_scene()

    def _threats_from_wire(self, raw: bytes) -> None:
        """The raw ``threats`` subscription: the MarkerArray with its strings as sent."""
        try:
            msg = markers_from_wire(raw)
        except Exception as exc:  # noqa: BLE001 - a message that does not decode is rejected, not fatal
            self._reject_input("threats", InvalidThreatsError(f"the message could not be decoded: {exc}"))
            return
        self._on_threats(msg)

    def _on_threats(self, msg: Any) -> None:
        with self._env_lock:
            env = self._env
            if env is None:
                self._reject_input("threats", PlannerError("no environment loaded yet"))
                return
            try:
                threats = apply_threat_markers(env.threats, msg)
            except PlannerError as exc:
                self._reject_input("threats", exc)
                return
            self._env = env.with_threats(threats)
        self._log().info(f"threats updated: {len(threats)} cylinder(s)")
        self.publish_scene()

    # ------------------------------------------------------------------ requests
    def _refused(self, rid: int, source: str) -> str | None:
        """Ask the gate; a refused request is answered ``NOT_READY`` here (it never reaches the scheduler).
        The reason it was refused, or ``None`` (served)."""
        verdict = self._gate(source) if self._gate is not None else None
        if verdict is None:
            return None
        reason, extra = verdict
        self._log().warning(reason)
        self.status(DiagnosticStatus.ERROR, reason,
                    {"status": PlanStatus.NOT_READY.name, "error_code": int(PlanStatus.NOT_READY),
                     "error_msg": reason, "request_id": rid, "source": source, **extra})
        return reason

    def _on_goal(self, msg: PoseStamped, frame: str | None = None) -> None:
        rid = self.scheduler.arrive()
        if self._refused(rid, GOAL):
            return
        job = Job(PlanRequest(goal=(0.0, 0.0, 0.0), source=GOAL, request_id=rid), self._parameters.current)
        try:
            goal = pose_position(msg, "goal", frame)
        except PlannerError as exc:
            job.outcome = PlanOutcome(exc.status, str(exc))  # a bad newer goal still supersedes the older ones
        else:
            self._log().info(f"goal {rid}: ({goal[0]:.2f}, {goal[1]:.2f}, {goal[2]:.2f})")
            job.request = PlanRequest(goal=goal, source=GOAL, request_id=rid)
        self.scheduler.submit(job)

    def _on_get_plan(self, request: GetPlan.Request, response: GetPlan.Response) -> GetPlan.Response:
        rid = self.scheduler.arrive()
        response.plan = self._empty_path()
        if self._refused(rid, CALL):
            return response
        job = Job(PlanRequest(goal=(0.0, 0.0, 0.0), source=CALL, request_id=rid), self._parameters.current)
        try:
            goal = pose_position(request.goal, "goal")
            s = request.start
            unset = s.header.frame_id == "" and s.pose.position.x == 0 and s.pose.position.y == 0 \
                and s.pose.position.z == 0
            start = None if unset else pose_position(s, "start")
        except PlannerError as exc:
            job.outcome = PlanOutcome(exc.status, str(exc))
        else:
            job.request = PlanRequest(goal=goal, start=start, source=CALL, request_id=rid)
        self._await_call(self.scheduler.submit(job))
        if job.outcome is not None and job.outcome.ok and job.path is not None:
            response.plan = job.path
        return response

    def _await_call(self, job: Job) -> None:
        """Wait for a ``get_plan`` job's answer; cancel it once its caller is gone.

        DDS tells how many clients the service has, not which caller left: when every client that
        was seen on the graph during the wait has left (count 0 after more than 0), nobody is
        waiting for the answer and the job is cancelled (``CANCELLED`` on ``~/cost``). A caller
        whose process was killed leaves the graph only when DDS notices (its lease, seconds).
        """
        seen = asked = False
        while not job.wait(CALLER_POLL_S):
            if self.scheduler.stopping:
                self.scheduler.wait(job)  # the shutdown answers it
                return
            if asked:
                continue
            try:
                n = self._node.count_clients(self._service.service_name)
            except Exception:  # noqa: BLE001 - the context is going down
                continue
            if n > 0:
                seen = True
            elif seen:
                asked = True
                self.scheduler.cancel(job.rid, "its caller leaving (no get_plan client is left)")

    # ------------------------------------------------------------------ the scheduler's two hooks
    def _prologue(self) -> None:
        """The worker's first step: warm up, say READY, open the recording."""
        params = self._parameters.current
        if params.warmup:
            self._log().info(f"warm-up done in {warm_up(self._env, params)}")
        env = self.environment
        self.status(DiagnosticStatus.OK, "ready",
                    {"status": "READY", "instance": env.source if env else "", "optimizer": params.optimizer})
        if params.record:
            self._recording.open(params.instance)

    def _plan(self, job: Job) -> PlanOutcome:
        """Plan one job on the scene of now (worker thread)."""
        with self._env_lock:
            env = self._env
        job.scene = env
        params = job.params
        rate, every = params.progress_rate, params.progress_log_interval
        geom = env.geom if env is not None else None
        t0 = time.monotonic()
        logged = [t0]

        def progress(points: Any, f: float, nfev: int) -> None:
            if job.should_stop():
                return
            if rate > 0 and geom is not None:
                self._safe(self._pub.progress.publish, path_to_msg(points, geom, self._stamp()))
                if self.action is not None:
                    self.action.feedback(job.rid)
            now = time.monotonic()
            if every > 0 and now - logged[0] >= every:
                logged[0] = now
                self._log().info(f"request {job.rid} ({job.request.source}): planning, optimizer {params.optimizer} "
                                 f"at {nfev}/{params.budget} evaluations, best cost {f:.6g}, "
                                 f"{now - t0:.1f} s in")

        intervals = [x for x in (1.0 / rate if rate > 0 else 0.0, every) if x > 0]
        outcome = plan(env, params, job.request, should_stop=job.should_stop,
                       progress=progress if intervals else None, progress_interval=min(intervals, default=1.0),
                       previous=self._last_outcome)
        if outcome.result is not None:
            self._last_outcome = outcome
        return outcome

    def _answer(self, job: Job) -> None:
        """Answer one job whose outcome the scheduler settled: record it (if it ran), publish it."""
        out = job.outcome
        assert out is not None
        job.path = None  # a second call (the first one raised) answers with its error outcome, no path
        env: Environment | None = job.scene if job.scene is not None else self._env
        geom = env.geom if env is not None else None
        if out.ok and out.points is not None and geom is not None:
            job.path = path_to_msg(out.points, geom, self._stamp())
        p = job.params
        if job.ran:  # record first: a shutdown that already invalidated the context must not lose the run
            origin = None if geom is None else (geom.origin_x - 0.5 * geom.resolution,
                                                geom.origin_y - 0.5 * geom.resolution)
            self._recording.record(job.request, out, record=p.record, instance=p.instance, map_origin=origin,
                                   path_msg=job.path)
        if job.publishes:  # published first, so a client that sees the status also sees the path
            self._safe(self._pub.plan.publish, job.path if job.path is not None else self._empty_path())
        req = job.request
        values = outcome_values(req, out, p, instance=env.source if env is not None else "",
                                poses=len(job.path.poses) if job.path is not None else 0,
                                recording=self._recording.status if p.record else None)
        if out.dropped_threats:
            self._log().warning(
                f"request {req.request_id}: {len(out.dropped_threats)} threat(s) cannot reach the map (danger zone "
                "wholly off it) and were left out: " + values["dropped_threats"])
        quiet = (PlanStatus.PREEMPTED, PlanStatus.CANCELLED)
        if out.ok:
            level = DiagnosticStatus.OK
            self._log().info(f"request {req.request_id} ({req.source}): {out.message}, {out.planning_time:.3f} s")
        elif out.status in quiet:
            level = DiagnosticStatus.WARN
            self._log().warning(f"request {req.request_id} ({req.source}): {out.status.name}: {out.message}")
        else:
            level = DiagnosticStatus.ERROR
            self._log().error(f"request {req.request_id} ({req.source}) failed: {out.status.name}: {out.message}")
        self.status(level, out.message, values)
