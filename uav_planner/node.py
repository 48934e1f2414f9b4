"""The ``uav_planner`` ROS 2 node: a thin rclpy adapter over :mod:`uavcore`.

Interface (names relative to the node, frame ``map``, SI, ENU):

* subscribes ``goal_pose`` (PoseStamped), ``initialpose`` (PoseWithCovarianceStamped),
  ``heightmap`` (Image 32FC1) and ``threats`` (MarkerArray of CYLINDERs);
* service ``get_plan`` (nav_msgs/srv/GetPlan);
* publishes ``plan`` (Path, transient-local), ``~/cost`` (DiagnosticArray, transient-local,
  depth 10), ``~/progress`` (Path, best so far), ``~/threat_markers`` and ``~/terrain``
  (MarkerArray, transient-local).

Threading: subscriptions and the service run on a ``MultiThreadedExecutor`` in a
reentrant callback group; planning runs on one worker thread that owns a single pending
slot. A new request (goal or service call) cancels the running one through ``should_stop``
and replaces any request still waiting: the newest request wins.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path as PathLib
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

import uavcore
from uav_planner import conversions as conv
from uav_planner.errors import PlannerError, PlanStatus
from uav_planner.parameters import PlannerParams, apply_changes, declare_parameters, validate_changes
from uav_planner.planner import Environment, PlanOutcome, PlanRequest, load_environment, plan, warm_up
from uav_planner.recording import Recorder

__all__ = ["PlannerNode", "LATCHED"]

LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of ``plan``, ``~/threat_markers`` and ``~/terrain`` (late joiners get the last message)."""

COST_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of ``~/cost``: the last 10 statuses stay available to late joiners."""

_IN_QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

@dataclass
class _Job:
    request: PlanRequest
    cancel: threading.Event = field(default_factory=threading.Event)
    done: threading.Event = field(default_factory=threading.Event)
    outcome: PlanOutcome | None = None
    path: Path | None = None


class PlannerNode(Node):
    """The planner node.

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
        self._params, problems = declare_parameters(self)
        self._start(list(startup_errors or []) + problems)

    def _start(self, problems: list[str]) -> None:
        """Create the interface, load the start-up instance and start the worker (it warms up).

        ``__init__`` calls it; the managed node (:mod:`uav_planner.lifecycle_node`) defers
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

        self._recorder: Recorder | None = None
        self._recorder_error: str | None = None
        self._next_id = 0
        self._id_lock = threading.Lock()
        self._cv = threading.Condition()
        self._pending: _Job | None = None
        self._current: _Job | None = None
        self._last_outcome: PlanOutcome | None = None  # the worker's previous result (warm_start)
        self._stopping = False
        self.ready = threading.Event()

        for p in problems:
            self.get_logger().error(p)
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
        reason = validate_changes(changes, self._params)
        if reason is not None:
            self.get_logger().warning(f"parameter change rejected: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        self._params = apply_changes(changes, self._params)
        if any(c.name in ("record", "record_dir") for c in changes):
            self._recorder_error = None  # retry opening the recording on the next request
        return SetParametersResult(successful=True)

    @property
    def params(self) -> PlannerParams:
        """The current parameter snapshot."""
        return self._params

    # ------------------------------------------------------------------ publishing helpers
    def _stamp(self) -> Any:
        return self.get_clock().now().to_msg()

    def _publish_status(self, level: int, message: str, values: dict[str, Any]) -> None:
        hw = self._env.source if getattr(self, "_env", None) is not None else ""
        self._cost_pub.publish(conv.diagnostics(level, message, values, hardware_id=hw, stamp=self._stamp()))

    def _publish_scene(self) -> None:
        env = self._env
        if env is None:
            return
        stamp = self._stamp()
        self._threat_pub.publish(conv.threats_to_markers(env.threats, env.display_top, stamp))
        self._terrain_pub.publish(conv.terrain_to_markers(env.H, env.geom, stamp))

    def _reject_input(self, what: str, exc: Exception) -> None:
        status = exc.status if isinstance(exc, PlannerError) else PlanStatus.UNKNOWN
        self.get_logger().error(f"{what} rejected: {exc}")
        self._publish_status(DiagnosticStatus.ERROR, f"{what} rejected: {exc}",
                             {"status": status.name, "error_code": int(status), "error_msg": str(exc),
                              "input": what})

    # ------------------------------------------------------------------ environment inputs
    def _on_initialpose(self, msg: PoseWithCovarianceStamped) -> None:
        try:
            xyz = conv.pose_position(msg, "start")
        except PlannerError as exc:
            self._reject_input("initialpose", exc)
            return
        with self._env_lock:
            self._start_hint = xyz
            if self._env is not None:
                self._env = self._env.with_start(xyz)
        self.get_logger().info(f"start set to ({xyz[0]:.2f}, {xyz[1]:.2f}, {xyz[2]:.2f})")

    def _on_heightmap(self, msg: Image) -> None:
        p = self._params
        try:
            H = conv.image_to_heightmap(msg, p.max_map_cells)
            geom = conv.MapGeometry(H.shape[0], H.shape[1], p.heightmap_resolution, p.heightmap_origin_x,
                                    p.heightmap_origin_y)
        except PlannerError as exc:
            self._reject_input("heightmap", exc)
            return
        with self._env_lock:
            base = self._env
            if base is None:  # the start-up instance failed to load: the heightmap makes the scene
                base = Environment(H=H, geom=geom, start=self._start_hint, source="heightmap topic",
                                   constants={"drone_size": 1.0, "danger_dist": 10.0, "j_pen": 1e4})
            self._env, dropped = base.with_heightmap(H, geom)
        if dropped:
            self.get_logger().warning(f"{len(dropped)} threat(s) lie off the new map and were dropped: "
                                      + ", ".join(f"{ns}/{i}" for ns, i in dropped))
        self.get_logger().info(f"heightmap {H.shape[0]}x{H.shape[1]} at {geom.resolution} m/cell received")
        self._publish_scene()

    def _on_threats(self, msg: MarkerArray) -> None:
        with self._env_lock:
            env = self._env
            if env is None:
                self._reject_input("threats", PlannerError("no environment loaded yet"))
                return
            try:
                threats = conv.apply_threat_markers(env.threats, msg)
            except PlannerError as exc:
                self._reject_input("threats", exc)
                return
            self._env = env.with_threats(threats)
        self.get_logger().info(f"threats updated: {len(threats)} cylinder(s)")
        self._publish_scene()

    # ------------------------------------------------------------------ requests
    def _new_id(self) -> int:
        with self._id_lock:
            self._next_id += 1
            return self._next_id

    def _submit(self, req: PlanRequest) -> _Job:
        job = _Job(req)
        with self._cv:
            if self._pending is not None:
                self._pending.cancel.set()
                self._finish_unstarted(self._pending, f"request {self._pending.request.request_id} superseded by "
                                                      f"request {req.request_id} before it started")
            if self._current is not None:
                self._current.cancel.set()
            self._pending = job
            self._cv.notify_all()
        return job

    def _finish_unstarted(self, job: _Job, message: str) -> None:
        job.outcome = PlanOutcome(PlanStatus.PREEMPTED, message)
        self._publish_outcome(job)
        job.done.set()

    def _on_goal(self, msg: PoseStamped) -> None:
        rid = self._new_id()
        try:
            goal = conv.pose_position(msg, "goal")
        except PlannerError as exc:
            job = _Job(PlanRequest(goal=(0.0, 0.0, 0.0), source="goal_pose", request_id=rid))
            job.outcome = PlanOutcome(exc.status, str(exc))
            self._publish_outcome(job)
            return
        self.get_logger().info(f"goal {rid}: ({goal[0]:.2f}, {goal[1]:.2f}, {goal[2]:.2f})")
        self._submit(PlanRequest(goal=goal, source="goal_pose", request_id=rid))

    def _on_get_plan(self, request: GetPlan.Request, response: GetPlan.Response) -> GetPlan.Response:
        rid = self._new_id()
        response.plan = Path()
        response.plan.header.frame_id = conv.MAP_FRAME
        response.plan.header.stamp = self._stamp()
        try:
            goal = conv.pose_position(request.goal, "goal")
            s = request.start
            unset = s.header.frame_id == "" and s.pose.position.x == 0 and s.pose.position.y == 0 \
                and s.pose.position.z == 0
            start = None if unset else conv.pose_position(s, "start")
        except PlannerError as exc:
            job = _Job(PlanRequest(goal=(0.0, 0.0, 0.0), source="get_plan", request_id=rid))
            job.outcome = PlanOutcome(exc.status, str(exc))
            self._publish_outcome(job)
            return response
        job = self._submit(PlanRequest(goal=goal, start=start, source="get_plan", request_id=rid))
        while not job.done.wait(0.1):
            if self._stopping:
                return response
        if job.outcome is not None and job.outcome.ok and job.path is not None:
            response.plan = job.path
        return response

    # ------------------------------------------------------------------ worker
    def _work(self) -> None:
        if self._params.warmup:
            dt = warm_up(self._env, self._params)
            self.get_logger().info(f"warm-up done in {dt:.2f} s")
        self.ready.set()
        env = self._env
        self._publish_status(DiagnosticStatus.OK, "ready",
                             {"status": "READY", "instance": env.source if env else "",
                              "optimizer": self._params.optimizer})
        if self._params.record:
            self._open_recorder()
        while True:
            with self._cv:
                while self._pending is None and not self._stopping:
                    self._cv.wait()
                if self._stopping:
                    return
                job, self._pending = self._pending, None
                self._current = job
            try:
                self._run(job)
            except Exception as exc:  # noqa: BLE001 - the worker must survive any request
                self.get_logger().error(f"request {job.request.request_id} crashed the planning step: {exc!r}")
            finally:
                with self._cv:
                    self._current = None
                job.done.set()

    def _open_recorder(self) -> None:
        p = self._params
        try:
            self._recorder = Recorder(p.record_dir, metadata={"instance": p.instance})
            self._recorder_error = None
            self.get_logger().info(f"recording to {self._recorder.path}")
        except PlannerError as exc:
            self._recorder_error = str(exc)
            self.get_logger().error(str(exc))

    def _run(self, job: _Job) -> None:
        with self._env_lock:
            env = self._env
        params = self._params
        rate = params.progress_rate
        geom = env.geom if env is not None else None

        def progress(points: Any) -> None:
            if geom is not None and not job.cancel.is_set():
                self._progress_pub.publish(conv.path_to_msg(points, geom, self._stamp()))

        outcome = plan(env, params, job.request, should_stop=lambda: job.cancel.is_set() or self._stopping,
                       progress=progress if rate > 0 else None, progress_interval=1.0 / rate if rate > 0 else 1.0,
                       previous=self._last_outcome)
        job.outcome = outcome
        if outcome.result is not None:
            self._last_outcome = outcome
        if outcome.ok and outcome.points is not None and geom is not None:
            job.path = conv.path_to_msg(outcome.points, geom, self._stamp())
        self._publish_outcome(job, env)
        if self._recorder is not None and (not params.record or self._recorder.directory != PathLib(params.record_dir)):
            self._recorder.close()  # recording switched off or moved: finish the current file
            self._recorder = None
            self._recorder_error = None
        if params.record and self._recorder is None and self._recorder_error is None:
            self._open_recorder()
        if params.record and self._recorder is not None:
            config = dict(outcome.config)
            if geom is not None:
                config["map_origin"] = [geom.origin_x - 0.5 * geom.resolution, geom.origin_y - 0.5 * geom.resolution]
            try:
                self._recorder.record(job.request, config, outcome, job.path)
            except Exception as exc:  # noqa: BLE001 - a recording failure never fails the plan
                self.get_logger().error(f"recording failed: {exc}")

    def _publish_outcome(self, job: _Job, env: Environment | None = None) -> None:
        out = job.outcome
        assert out is not None
        req = job.request
        p = self._params
        values: dict[str, Any] = {"status": out.status.name, "error_code": int(out.status),
                                  "error_msg": "" if out.ok else out.message, "request_id": req.request_id,
                                  "source": req.source}
        res = out.result
        if res is not None:
            weights = out.problem.options.weights if out.problem is not None else (5.0, 1.0, 10.0, 1.0)
            values["total"] = res.f
            if res.breakdown is not None:
                for name, term, w in zip(uavcore.TERM_NAMES, res.breakdown, weights):
                    values[name] = float(term)
                    values[f"{name}_weighted"] = float(term * w)
            values.update({"feasible": res.feasible, "nfev": res.nfev, "budget": res.budget,
                           "evals_at_best": res.evals_at_best, "stop_reason": res.stop_reason.value,
                           "optimizer_time": res.wall_time})
        values.update({"planning_time": out.planning_time, "optimizer": p.optimizer, "seed": out.seed,
                       "waypoints": p.waypoints, "warm_start": bool(out.config.get("warm_start", False)),
                       "instance": env.source if env is not None else (self._env.source if self._env else ""),
                       "poses": len(job.path.poses) if job.path is not None else 0})
        if out.dropped_threats:
            values["dropped_threats"] = ",".join(f"{ns}/{i}" for ns, i in out.dropped_threats)
        if p.record:
            values["recording"] = (str(self._recorder.path) if self._recorder is not None
                                   else (self._recorder_error or "not started"))
        level = DiagnosticStatus.OK if out.ok else (DiagnosticStatus.WARN if out.status == PlanStatus.PREEMPTED
                                                    else DiagnosticStatus.ERROR)
        if out.ok:
            self.get_logger().info(f"request {req.request_id} ({req.source}): {out.message}, "
                                   f"{out.planning_time:.3f} s")
        elif out.status == PlanStatus.PREEMPTED:
            self.get_logger().warning(f"request {req.request_id} ({req.source}): {out.message}")
        else:
            self.get_logger().error(f"request {req.request_id} ({req.source}) failed: {out.status.name}: "
                                    f"{out.message}")
        # Publish the plan first, so a client that sees the status also sees the path.
        if req.source == "goal_pose" and out.status != PlanStatus.PREEMPTED:
            path = job.path if job.path is not None else Path()
            if job.path is None:
                path.header.frame_id = conv.MAP_FRAME
                path.header.stamp = self._stamp()
            self._plan_pub.publish(path)
        self._publish_status(level, out.message, values)

    # ------------------------------------------------------------------ shutdown
    def shutdown(self, timeout: float = 5.0) -> None:
        """Cancel any running plan, stop the worker and close the recording."""
        with self._cv:
            self._stopping = True
            if self._current is not None:
                self._current.cancel.set()
            self._cv.notify_all()
        self._worker.join(timeout)
        if self._recorder is not None:
            try:
                self._recorder.close()
            except Exception as exc:  # noqa: BLE001
                self.get_logger().error(f"closing the recording failed: {exc}")
            self._recorder = None

    def destroy_node(self) -> None:
        """Stop the worker, then destroy the ROS entities."""
        self.shutdown()
        super().destroy_node()

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Block until warm-up is done (for embedding and tests)."""
        return self.ready.wait(timeout)

