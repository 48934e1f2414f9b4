"""The ``uav_planner`` ROS 2 node: a thin rclpy adapter over :mod:`uavcore`.

Interface (names relative to the node, frame ``map``, SI, ENU):

* subscribes ``goal_pose`` (PoseStamped), ``initialpose`` (PoseWithCovarianceStamped),
  ``heightmap`` (Image 32FC1) and ``threats`` (MarkerArray of CYLINDERs);
* service ``get_plan`` (nav_msgs/srv/GetPlan);
* publishes ``plan`` (Path, transient-local), ``~/cost`` (DiagnosticArray, transient-local,
  depth 10), ``~/progress`` (Path, best so far), ``~/threat_markers`` and ``~/terrain``
  (MarkerArray, transient-local).

Threading, order and ownership (``docs/node.md`` says the same for users):

* Callbacks run on a ``MultiThreadedExecutor`` with :data:`EXECUTOR_THREADS` threads, all in
  one reentrant callback group, so they run concurrently. A ``get_plan`` callback blocks its
  executor thread until its request is answered; :data:`GET_PLAN_QUEUE_MAX` waiting calls
  leave four threads for goals, inputs and parameter services.
* **Order.** Every request gets a sequence number (``request_id``) at arrival, the first thing
  its callback does, under ``_cv``. All later decisions compare these numbers, never the
  order in which concurrent callbacks happen to reach a lock.
* **Ownership.** ``_cv`` guards the scheduling state: ``_goal_pending`` (the one waiting
  ``goal_pose`` request), ``_service_queue`` (waiting ``get_plan`` calls, FIFO, bounded),
  ``_current`` (the running job), ``_latest_goal`` (the newest goal's number) and
  ``_stopping``. One worker thread owns planning: it takes the waiting job with the lowest
  number, plans it, records it, publishes it. ``_plan_lock`` serialises publications on
  ``plan`` with ``_published_goal`` (the number of the goal whose result is on ``plan``).
* **The newest goal wins.** A goal with a higher number than every earlier goal supersedes
  them: the waiting one is answered ``PREEMPTED`` at once, the running one (if it is a goal) is
  cancelled through ``should_stop``. A goal whose number is lower than ``_latest_goal`` when it
  reaches the scheduler (a concurrent callback overtook it) is superseded on arrival. Nothing
  with a number below ``_latest_goal`` is ever published on ``plan``, so an older plan never
  overwrites a newer one.
* **get_plan calls are queued, not superseded.** They are served in arrival order, after any
  job with a lower number; a goal never cancels them. When :data:`GET_PLAN_QUEUE_MAX` calls
  are waiting, a new call is answered at once with an empty path and ``QUEUE_FULL`` on
  ``~/cost`` and in the log.
* **Parameters.** ``_params`` is replaced as a whole under ``_params_lock``; a request uses the
  snapshot taken when it starts (and reports that one).
* **Shutdown** (SIGINT/SIGTERM, :meth:`PlannerNode.shutdown`): the running request is
  cancelled, recorded as ``CANCELLED`` and the bag is closed; nothing is published on a
  context that is already shut down.
"""

from __future__ import annotations

import collections
import threading
from dataclasses import dataclass, field
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from uav_planner.core.errors import PlannerError, PlanStatus
from uav_planner.core.geometry import MAP_FRAME, MapGeometry
from uav_planner.core.planner import (
    INSTANCE_CONSTANTS,
    Environment,
    PlanOutcome,
    PlanRequest,
    load_environment,
    plan,
    warm_up,
)
from uav_planner.ros.diagnostics import diagnostics, result_values
from uav_planner.ros.markers import terrain_to_markers, threats_to_markers
from uav_planner.ros.msgs import apply_threat_markers, image_to_heightmap, path_to_msg, pose_position
from uav_planner.ros.parameters import PlannerParams, apply_changes, declare_parameters, validate_changes
from uav_planner.ros.recording import Recorder, RecordingUnavailableError, check_record_dir

__all__ = ["EXECUTOR_THREADS", "GET_PLAN_QUEUE_MAX", "LATCHED", "PlannerNode"]

LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of ``plan``, ``~/threat_markers`` and ``~/terrain`` (late joiners get the last message)."""

COST_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of ``~/cost``: the last 10 statuses stay available to late joiners."""

_IN_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

GET_PLAN_QUEUE_MAX = 16
"""Most ``get_plan`` calls waiting at once (the running one not counted); more get ``QUEUE_FULL``."""

EXECUTOR_THREADS = GET_PLAN_QUEUE_MAX + 4
"""Executor threads the node needs: one per waiting ``get_plan`` call plus four for the rest."""

@dataclass
class _Job:
    request: PlanRequest
    params: PlannerParams  # the snapshot at arrival; the worker replaces it with the one at start
    cancel: threading.Event = field(default_factory=threading.Event)
    done: threading.Event = field(default_factory=threading.Event)
    outcome: PlanOutcome | None = None
    path: Path | None = None
    superseded_by: int | None = None  # set (under _cv) when a newer goal cancels this one

    @property
    def rid(self) -> int:
        return self.request.request_id


class _StderrLogger:
    """Logger used after shutdown: same line shape as rcutils' console output, no ``/rosout``."""

    def __init__(self, name: str) -> None:
        self._name = name

    def _emit(self, level: str, msg: str) -> None:
        import sys
        import time

        print(f"[{level}] [{time.time():.9f}] [{self._name}]: {msg}", file=sys.stderr, flush=True)

    def info(self, msg: str) -> None:
        self._emit("INFO", msg)

    def warning(self, msg: str) -> None:
        self._emit("WARN", msg)

    def error(self, msg: str) -> None:
        self._emit("ERROR", msg)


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
        self._group = ReentrantCallbackGroup()
        self._params_lock = threading.Lock()
        self._params, problems = declare_parameters(self)
        # request order: sequence numbers are handed out under _cv for the node's whole life
        # (the managed node's refusals before configure take one too)
        self._cv = threading.Condition()
        self._seq = 0
        self._start(list(startup_errors or []) + problems)

    def _start(self, problems: list[str]) -> None:
        """Create the interface, load the start-up instance and start the worker (it warms up).

        ``__init__`` calls it; the managed node (:mod:`uav_planner.ros.lifecycle_node`) defers
        it to its ``configure`` transition. ``problems``: start-up problems to report.
        """
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._plan_pub = self.create_publisher(Path, "plan", LATCHED)
        self._cost_pub = self.create_publisher(DiagnosticArray, "~/cost", COST_QOS)
        self._progress_pub = self.create_publisher(Path, "~/progress", 1)
        self._threat_pub = self.create_publisher(MarkerArray, "~/threat_markers", LATCHED)
        self._terrain_pub = self.create_publisher(MarkerArray, "~/terrain", LATCHED)

        self._env_lock = threading.Lock()
        self._env: Environment | None = None
        self._start_hint: tuple[float, float, float] | None = None
        try:
            self._env = load_environment(self._params.instance)
        except Exception as exc:  # noqa: BLE001 - reported, the node keeps serving
            problems.append(f"instance {self._params.instance!r} could not be loaded: {exc}")

        # the record folder is fixed at start-up (record_dir is read-only) and checked once
        self._record_dir = None
        self._recorder: Recorder | None = None
        self._recorder_error: str | None = None
        try:
            self._record_dir = check_record_dir(self._params.record_dir)
        except RecordingUnavailableError as exc:
            self._recorder_error = str(exc)
            if self._params.record:
                problems.append(str(exc))

        # scheduling state, all guarded by _cv (see the module docstring)
        self._latest_goal = 0
        self._goal_pending: _Job | None = None
        self._service_queue: collections.deque[_Job] = collections.deque()
        self._current: _Job | None = None
        self._stopping = False
        self._plan_lock = threading.Lock()
        self._published_goal = 0
        self._last_outcome: PlanOutcome | None = None  # owned by the worker (warm_start)
        self.ready = threading.Event()

        for p in problems:
            self._log().error(p)
        if problems:
            self._publish_status(DiagnosticStatus.ERROR, "start-up configuration problems: " + " | ".join(problems),
                                 {"status": "INVALID_CONFIG", "error_code": int(PlanStatus.INVALID_CONFIG),
                                  "error_msg": " | ".join(problems)})
        self._publish_scene()

        self.create_subscription(PoseStamped, "goal_pose", self._on_goal, _IN_QOS, callback_group=self._group)
        self.create_subscription(PoseWithCovarianceStamped, "initialpose", self._on_initialpose, _IN_QOS,
                                 callback_group=self._group)
        self.create_subscription(Image, "heightmap", self._on_heightmap, QoSProfile(depth=2),
                                 callback_group=self._group)
        self.create_subscription(MarkerArray, "threats", self._on_threats, _IN_QOS, callback_group=self._group)
        self.create_service(GetPlan, "get_plan", self._on_get_plan, callback_group=self._group)

        self._worker = threading.Thread(target=self._work, name="uav_planner.worker", daemon=True)
        self._worker.start()

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, changes: list[Any]) -> SetParametersResult:
        # one change set is validated and applied as a whole, under the lock: concurrent
        # parameter calls (reentrant group) cannot interleave
        with self._params_lock:
            reason = validate_changes(changes, self._params)
            if reason is not None:
                self._log().warning(f"parameter change rejected: {reason}")
                return SetParametersResult(successful=False, reason=reason)
            self._params = apply_changes(changes, self._params)
        if any(c.name == "record" for c in changes):
            self._recorder_error = None if self._record_dir is not None else self._recorder_error
        return SetParametersResult(successful=True)

    @property
    def params(self) -> PlannerParams:
        """The current parameter snapshot."""
        with self._params_lock:
            return self._params

    # ------------------------------------------------------------------ publishing helpers
    def _stamp(self) -> Any:
        return self.get_clock().now().to_msg()

    def _publish_status(self, level: int, message: str, values: dict[str, Any]) -> None:
        hw = self._env.source if getattr(self, "_env", None) is not None else ""
        self._cost_pub.publish(diagnostics(level, message, values, hardware_id=hw, stamp=self._stamp()))

    def _publish_scene(self) -> None:
        env = self._env
        if env is None:
            return
        stamp = self._stamp()
        self._threat_pub.publish(threats_to_markers(env.threats, env.display_top, stamp))
        self._terrain_pub.publish(terrain_to_markers(env.H, env.geom, stamp))

    def _reject_input(self, what: str, exc: Exception) -> None:
        status = exc.status if isinstance(exc, PlannerError) else PlanStatus.UNKNOWN
        self._log().error(f"{what} rejected: {exc}")
        self._publish_status(DiagnosticStatus.ERROR, f"{what} rejected: {exc}",
                             {"status": status.name, "error_code": int(status), "error_msg": str(exc),
                              "input": what})

    # ------------------------------------------------------------------ environment inputs
    def _on_initialpose(self, msg: PoseWithCovarianceStamped) -> None:
        try:
            xyz = pose_position(msg, "start")
        except PlannerError as exc:
            self._reject_input("initialpose", exc)
            return
        with self._env_lock:
            self._start_hint = xyz
            if self._env is not None:
                self._env = self._env.with_start(xyz)
        self._log().info(f"start set to ({xyz[0]:.2f}, {xyz[1]:.2f}, {xyz[2]:.2f})")

    def _on_heightmap(self, msg: Image) -> None:
        p = self.params
        try:
            H = image_to_heightmap(msg, p.max_map_cells)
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
            self._log().warning(f"{len(dropped)} threat(s) cannot reach the new map (danger zone wholly off it) "
                                "and were dropped: " + ", ".join(f"{ns}/{i}" for ns, i in dropped))
        self._log().info(f"heightmap {H.shape[0]}x{H.shape[1]} at {geom.resolution} m/cell received")
        self._publish_scene()

    def _on_threats(self, msg: MarkerArray) -> None:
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
        self._publish_scene()

    # ------------------------------------------------------------------ publishing guards
    def _log(self) -> Any:
        """The node's logger, or a stderr logger once the context is shut down (rcl would fail to
        publish the line on ``/rosout`` then)."""
        return self.get_logger() if self._live() else _StderrLogger(self.get_name())

    def _live(self) -> bool:
        """False once the ROS context is shut down (SIGINT/SIGTERM): publishing would raise."""
        try:
            return bool(self.context.ok())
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

    # ------------------------------------------------------------------ requests
    def _arrive(self) -> tuple[int, PlannerParams]:
        """The request's sequence number (its order) and the parameters at arrival."""
        with self._cv:
            self._seq += 1
            rid = self._seq
        return rid, self.params

    def _submit_goal(self, job: _Job) -> None:
        """Schedule a goal (or answer it at once when it already has an outcome, e.g. a bad pose)."""
        finished: list[_Job] = []
        with self._cv:
            if self._stopping:
                job.outcome = PlanOutcome(PlanStatus.CANCELLED, f"request {job.rid} arrived while the node shuts down")
                finished.append(job)
            elif job.rid < self._latest_goal:  # a concurrent callback with a newer goal got here first
                job.outcome = PlanOutcome(PlanStatus.PREEMPTED, f"request {job.rid} superseded by request "
                                                                f"{self._latest_goal}, a newer goal, before it started")
                finished.append(job)
            else:
                self._latest_goal = job.rid
                old = self._goal_pending
                if old is not None:
                    self._goal_pending = None
                    old.superseded_by = job.rid
                    old.cancel.set()
                    old.outcome = PlanOutcome(PlanStatus.PREEMPTED, f"request {old.rid} superseded by request "
                                                                    f"{job.rid}, a newer goal, before it started")
                    finished.append(old)
                cur = self._current
                if cur is not None and cur.request.source == "goal_pose":
                    cur.superseded_by = job.rid
                    cur.cancel.set()
                if job.outcome is None:
                    self._goal_pending = job
                    self._cv.notify_all()
                else:
                    finished.append(job)
        for j in sorted(finished, key=lambda j: j.rid):
            self._publish_outcome(j)
            j.done.set()

    def _on_goal(self, msg: PoseStamped) -> None:
        rid, params = self._arrive()
        req = PlanRequest(goal=(0.0, 0.0, 0.0), source="goal_pose", request_id=rid)
        try:
            goal = pose_position(msg, "goal")
        except PlannerError as exc:
            job = _Job(req, params)
            job.outcome = PlanOutcome(exc.status, str(exc))
            self._submit_goal(job)  # a bad newer goal still supersedes the older ones
            return
        self._log().info(f"goal {rid}: ({goal[0]:.2f}, {goal[1]:.2f}, {goal[2]:.2f})")
        self._submit_goal(_Job(PlanRequest(goal=goal, source="goal_pose", request_id=rid), params))

    def _on_get_plan(self, request: GetPlan.Request, response: GetPlan.Response) -> GetPlan.Response:
        rid, params = self._arrive()
        response.plan = Path()
        response.plan.header.frame_id = MAP_FRAME
        response.plan.header.stamp = self._stamp()
        try:
            goal = pose_position(request.goal, "goal")
            s = request.start
            unset = s.header.frame_id == "" and s.pose.position.x == 0 and s.pose.position.y == 0 \
                and s.pose.position.z == 0
            start = None if unset else pose_position(s, "start")
        except PlannerError as exc:
            job = _Job(PlanRequest(goal=(0.0, 0.0, 0.0), source="get_plan", request_id=rid), params)
            job.outcome = PlanOutcome(exc.status, str(exc))
            self._publish_outcome(job)
            return response
        job = _Job(PlanRequest(goal=goal, start=start, source="get_plan", request_id=rid), params)
        with self._cv:
            if self._stopping:
                job.outcome = PlanOutcome(PlanStatus.CANCELLED, f"request {rid} arrived while the node shuts down")
            elif len(self._service_queue) >= GET_PLAN_QUEUE_MAX:
                job.outcome = PlanOutcome(PlanStatus.QUEUE_FULL,
                                          f"get_plan request {rid} refused: {GET_PLAN_QUEUE_MAX} calls are already "
                                          "waiting (GET_PLAN_QUEUE_MAX); retry later")
            else:
                self._service_queue.append(job)
                self._cv.notify_all()
        if job.outcome is not None:
            self._publish_outcome(job)
            return response
        while not job.done.wait(0.1):
            if self._stopping and not self._worker.is_alive():
                return response
        if job.outcome is not None and job.outcome.ok and job.path is not None:
            response.plan = job.path
        return response

    # ------------------------------------------------------------------ worker
    def _next_job(self) -> _Job | None:
        """The waiting job with the lowest sequence number (call with ``_cv`` held)."""
        cands = [j for j in (self._goal_pending, self._service_queue[0] if self._service_queue else None)
                 if j is not None]
        if not cands:
            return None
        job = min(cands, key=lambda j: j.rid)
        if job is self._goal_pending:
            self._goal_pending = None
        else:
            self._service_queue.popleft()
        return job

    def _work(self) -> None:
        if self.params.warmup:
            dt = warm_up(self._env, self.params)
            self._log().info(f"warm-up done in {dt:.2f} s")
        self.ready.set()
        env = self._env
        self._safe(self._publish_status, DiagnosticStatus.OK, "ready",
                   {"status": "READY", "instance": env.source if env else "", "optimizer": self.params.optimizer})
        if self.params.record:
            self._open_recorder()
        while True:
            with self._cv:
                while not self._stopping and self._goal_pending is None and not self._service_queue:
                    self._cv.wait()
                if self._stopping:
                    break
                job = self._next_job()
                assert job is not None
                job.params = self.params  # the snapshot this request runs with (and reports)
                self._current = job
            try:
                self._run(job)
            except Exception as exc:  # noqa: BLE001 - the worker must survive any request
                self._log().error(f"request {job.rid} crashed the planning step: {exc!r}")
            finally:
                with self._cv:
                    self._current = None
                job.done.set()
        # shutting down: answer what still waits (nothing is published on a dead context)
        with self._cv:
            left = [j for j in (self._goal_pending, *self._service_queue) if j is not None]
            self._goal_pending = None
            self._service_queue.clear()
        for j in left:
            j.outcome = PlanOutcome(PlanStatus.CANCELLED, f"request {j.rid} cancelled: the node shut down "
                                                          "before it started")
            self._publish_outcome(j)
            j.done.set()

    def _open_recorder(self) -> None:
        if self._record_dir is None:
            return
        try:
            self._recorder = Recorder(self._record_dir, metadata={"instance": self.params.instance})
            self._recorder_error = None
            for old, new, n in self._recorder.repaired:
                self._log().warning(f"repaired the truncated recording {old.name}: {n} complete run(s) "
                                          f"copied to {new.name if new else '(none)'}")
            self._log().info(f"recording to {self._recorder.path}")
        except PlannerError as exc:
            self._recorder = None
            self._recorder_error = str(exc)
            self._log().error(str(exc))

    def _run(self, job: _Job) -> None:
        with self._env_lock:
            env = self._env
        params = job.params
        rate = params.progress_rate
        geom = env.geom if env is not None else None

        def progress(points: Any) -> None:
            if geom is not None and not job.cancel.is_set():
                self._safe(self._progress_pub.publish, path_to_msg(points, geom, self._stamp()))

        outcome = plan(env, params, job.request, should_stop=lambda: job.cancel.is_set() or self._stopping,
                       progress=progress if rate > 0 else None, progress_interval=1.0 / rate if rate > 0 else 1.0,
                       previous=self._last_outcome)
        if outcome.status == PlanStatus.PREEMPTED:
            with self._cv:
                by, stopping = job.superseded_by, self._stopping
            if by is None and stopping:
                outcome.status = PlanStatus.CANCELLED
                outcome.message = f"request {job.rid} cancelled by the node's shutdown ({outcome.message})"
            elif by is not None:
                outcome.message = f"request {job.rid} superseded by request {by}, a newer goal ({outcome.message})"
        elif job.request.source == "goal_pose":
            with self._cv:
                newest = self._latest_goal
            if job.rid < newest:  # it finished, but a newer goal arrived meanwhile: never published
                outcome.status = PlanStatus.PREEMPTED
                outcome.message = (f"request {job.rid} finished but was superseded by request {newest}, a newer "
                                   f"goal, before its plan was published ({outcome.message})")
        job.outcome = outcome
        if outcome.result is not None:
            self._last_outcome = outcome
        if outcome.ok and outcome.points is not None and geom is not None:
            job.path = path_to_msg(outcome.points, geom, self._stamp())
        # record first: a shutdown that already invalidated the context must not lose the run
        self._record(job, params, geom)
        self._publish_outcome(job, env)

    def _record(self, job: _Job, params: PlannerParams, geom: MapGeometry | None) -> None:
        if self._recorder is not None and not params.record:
            self._recorder.close()  # recording switched off: finish the current file
            self._recorder = None
        if params.record and self._recorder is None and self._recorder_error is None:
            self._open_recorder()
        if not params.record or self._recorder is None or job.outcome is None:
            return
        config = dict(job.outcome.config)
        if geom is not None:
            config["map_origin"] = [geom.origin_x - 0.5 * geom.resolution, geom.origin_y - 0.5 * geom.resolution]
        try:
            self._recorder.record(job.request, config, job.outcome, job.path)
        except Exception as exc:  # noqa: BLE001 - a recording failure never fails the plan
            self._log().error(f"recording failed: {exc}")

    def _publish_outcome(self, job: _Job, env: Environment | None = None) -> None:
        out = job.outcome
        assert out is not None
        req = job.request
        p = job.params
        if req.source == "goal_pose" and out.status not in (PlanStatus.PREEMPTED, PlanStatus.CANCELLED):
            # the plan topic: only the newest goal's result, and never an older one after a newer one
            with self._plan_lock:
                with self._cv:
                    newest = self._latest_goal
                if req.request_id < newest or req.request_id <= self._published_goal:
                    by = newest
                    out.status = PlanStatus.PREEMPTED
                    out.message = (f"request {req.request_id} finished but was superseded by request {by}, "
                                   "a newer goal, before its plan was published")
                    job.path = None
                else:
                    path = job.path if job.path is not None else Path()
                    if job.path is None:
                        path.header.frame_id = MAP_FRAME
                        path.header.stamp = self._stamp()
                    # published first, so a client that sees the status also sees the path
                    if self._safe(self._plan_pub.publish, path):
                        self._published_goal = req.request_id
        values: dict[str, Any] = {"status": out.status.name, "error_code": int(out.status),
                                  "error_msg": "" if out.ok else out.message, "request_id": req.request_id,
                                  "source": req.source}
        res = out.result
        if res is not None:
            values.update(result_values(res, out.problem.options.weights if out.problem is not None else None))
        values.update({"planning_time": out.planning_time, "optimizer": p.optimizer, "seed": out.seed,
                       "waypoints": p.waypoints,
                       "warm_start": bool(out.config.get("warm_start", False)),
                       "instance": env.source if env is not None else (self._env.source if self._env else ""),
                       "poses": len(job.path.poses) if job.path is not None else 0})
        if out.problem is not None:
            values["threats"] = out.n_threats
        if out.dropped_threats:
            values["dropped_threats"] = ",".join(f"{ns}/{i}" for ns, i in out.dropped_threats)
            values["dropped_threat_count"] = len(out.dropped_threats)
            self._log().warning(
                f"request {req.request_id}: {len(out.dropped_threats)} threat(s) cannot reach the map (danger zone "
                "wholly off it) and were left out: " + values["dropped_threats"])
        if p.record:
            values["recording"] = (str(self._recorder.path) if self._recorder is not None
                                   else (self._recorder_error or "not started"))
        quiet = (PlanStatus.PREEMPTED, PlanStatus.CANCELLED)
        level = DiagnosticStatus.OK if out.ok else (DiagnosticStatus.WARN if out.status in quiet
                                                    else DiagnosticStatus.ERROR)
        if out.ok:
            self._log().info(f"request {req.request_id} ({req.source}): {out.message}, "
                                   f"{out.planning_time:.3f} s")
        elif out.status in quiet:
            self._log().warning(f"request {req.request_id} ({req.source}): {out.status.name}: {out.message}")
        else:
            self._log().error(f"request {req.request_id} ({req.source}) failed: {out.status.name}: "
                                    f"{out.message}")
        self._safe(self._publish_status, level, out.message, values)

    # ------------------------------------------------------------------ shutdown
    def shutdown(self, timeout: float = 10.0) -> None:
        """Cancel the running plan (recorded as ``CANCELLED``), stop the worker, close the recording.

        Safe to call after the ROS context is shut down (nothing is published then) and twice.
        """
        with self._cv:
            self._stopping = True
            if self._current is not None:
                self._current.cancel.set()
            self._cv.notify_all()
        if self._worker.is_alive() and threading.current_thread() is not self._worker:
            self._worker.join(timeout)
        rec, self._recorder = self._recorder, None
        if rec is not None:
            try:
                rec.close()
            except Exception as exc:  # noqa: BLE001
                self._log().error(f"closing the recording failed: {exc}")

    def destroy_node(self) -> None:
        """Stop the worker, then destroy the ROS entities."""
        self.shutdown()
        super().destroy_node()

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Block until warm-up is done (for embedding and tests)."""
        return self.ready.wait(timeout)
