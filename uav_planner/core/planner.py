"""The ROS-free planning step of the node: environment + request + parameters -> outcome.

:class:`Environment` is the scene in the ``map`` frame (heightmap with its geometry,
threats in metres, the current start). :func:`plan` turns one :class:`PlanRequest` into a
:class:`PlanOutcome`: it checks the endpoints against the map and the threats, builds a
:class:`uavcore.Instance` and :class:`uavcore.Problem`, runs :func:`uavcore.minimize` with
the cooperative ``should_stop`` and the progress callback, and never raises: every error
becomes a :class:`~uav_planner.core.errors.PlanStatus` with a message.

**One deadline per request** (:class:`RequestClock`): ``time_limit`` counts from the start of
:func:`plan` and covers every stage: the scene build, the route oracle and the seed search
(given ``deadline=`` and ``should_stop=``, at most :data:`SEED_SHARE` of the limit, so that the
optimizer keeps time), the optimizer (what remains), the decoding and the no-path verdict. A plan
that runs out of time returns the best it has, with ``stop_reason = time_limit``: the optimizer's
best, or the best start point (route seed, warm start) when the optimizer never started, or
``TIMEOUT`` when there is neither. ``should_stop`` is seen by every stage (the oracle's kernels
return every few milliseconds to check it). The seconds each stage used are in
:attr:`PlanOutcome.stages` (and ``config["stages"]``, which the record keeps).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import uavcore
from uav_planner.core.errors import (
    GoalAltitudeError,
    GoalOccupiedError,
    NotReadyError,
    PlanPreemptedError,
    PlanStatus,
    StartAltitudeError,
    StartOccupiedError,
    StartOutsideMapError,
    TimeLimitError,
    status_of,
)
from uav_planner.core.geometry import (
    MapGeometry,
    Threat,
    ThreatSet,
    endpoint_to_cell,
    ground_at,
    threats_from_cells,
    threats_to_cells,
)
from uav_planner.core.settings import PlannerParams, canonical_optimizer
from uavcore.optim.result import STOP_MESSAGES, OptimizeResult, StopReason
from uavcore.route.decision import warm_up as oracle_warm_up
from uavcore.route.seed import no_path_message, route_seed, seed_outcome

__all__ = ["INSTANCE_CONSTANTS", "SEED_SHARE", "STAGES", "WARM_UP_BUDGET", "Environment", "PlanOutcome", "PlanRequest",
           "RequestClock", "WarmUp", "checked_endpoint", "load_environment", "plan", "warm_up"]

SEED_SHARE = 0.5
"""The part of ``time_limit`` the route oracle and the seed search may use (from the start of the
request); the optimizer gets what remains of the whole limit."""

STAGES = ("scene", "oracle", "seed", "optimizer", "conversion", "verdict")
"""The stages of a plan, in order (:attr:`PlanOutcome.stages`): building the instance and the
problem, the route oracle, the rest of the seed search (terrain-aware routes), the optimizer,
decoding the path, and the no-path verdict (the oracle's word on a plan with collisions)."""

INSTANCE_CONSTANTS: dict[str, float] = {f.name: float(f.default) for f in dataclasses.fields(uavcore.Instance)
                                         if f.name in ("drone_size", "danger_dist", "j_pen")}
"""The cost model's instance constants by default (:class:`uavcore.Instance`'s field defaults):
what a scene uses when it has no instance behind it (a heightmap received on the topic)."""

ProgressFn = Callable[[np.ndarray, float, int], None]
"""Receives the best path so far, ``[N, 3]`` (cell x, cell y, absolute z), its cost and the evaluations so far."""


@dataclass(frozen=True)
class Environment:
    """The planning scene in the ``map`` frame.

    Attributes:
        H: heightmap ``H[row, col]`` in metres (read-only array).
        geom: where the grid lies in ``map``.
        threats: threats by marker key, in metres.
        start: current start ``(x, y, z)`` in map metres (``z == 0``: default altitude), or
            ``None`` until one is known.
        source: what the terrain came from (a suite id, a file, ``"heightmap topic"``).
        constants: instance constants (``drone_size``, ``danger_dist``, ``j_pen``).
    """

    H: np.ndarray
    geom: MapGeometry
    threats: ThreatSet = field(default_factory=dict)
    start: tuple[float, float, float] | None = None
    source: str = "custom"
    constants: dict[str, float] = field(default_factory=dict)

    @classmethod
    def from_instance(cls, inst: uavcore.Instance, origin: tuple[float, float] = (0.0, 0.0)) -> Environment:
        """The scene of a suite or file instance, placed with ``origin`` (its start becomes the start)."""
        geom = MapGeometry(inst.rows, inst.cols, inst.resolution, origin[0], origin[1])
        sx, sy = geom.to_map(inst.start[0], inst.start[1])
        start_abs = float(inst.start[2] + inst.terrain_at(inst.start[0], inst.start[1]))
        return cls(H=inst.H, geom=geom, threats=threats_from_cells(inst.threats, inst.threat_heights, geom),
                   start=(float(sx), float(sy), start_abs), source=inst.id,
                   constants={"drone_size": inst.drone_size, "danger_dist": inst.danger_dist, "j_pen": inst.j_pen})

    def with_heightmap(self, H: np.ndarray, geom: MapGeometry) -> tuple[Environment, list[tuple[str, int]]]:
        """The scene with a new terrain. Every threat is kept as received (threats live in map
        metres, not on a map): one that cannot influence any path over the new map (its danger
        zone lies wholly off it, see :func:`~uav_planner.core.geometry.threats_to_cells`) is only
        left out of the requests planned on this map, and counts again on a map it reaches.

        Returns:
            ``(environment, keys of the threats that cannot reach the new map)``.
        """
        H = np.array(H, dtype=np.float64)
        H.setflags(write=False)
        _, _, _, outside = threats_to_cells(self.threats, geom, self.reach_margin_cells)
        return Environment(H=H, geom=geom, threats=dict(self.threats), start=self.start, source="heightmap topic",
                           constants=self.constants), outside

    def with_threats(self, threats: ThreatSet) -> Environment:
        """The scene with another threat set."""
        return Environment(H=self.H, geom=self.geom, threats=dict(threats), start=self.start, source=self.source,
                           constants=self.constants)

    def with_start(self, start: tuple[float, float, float]) -> Environment:
        """The scene with another start position (map metres)."""
        return Environment(H=self.H, geom=self.geom, threats=self.threats, start=start, source=self.source,
                           constants=self.constants)

    @property
    def reach_margin_cells(self) -> float:
        """``D + S`` in cells: how far beyond its radius a threat still costs something."""
        return float(self.constants.get("drone_size", INSTANCE_CONSTANTS["drone_size"])) + float(
            self.constants.get("danger_dist", INSTANCE_CONSTANTS["danger_dist"]))

    @property
    def display_top(self) -> float:
        """An absolute altitude above everything (for drawing unbounded threats)."""
        return float(np.max(self.H)) + 250.0


def load_environment(ref: str) -> Environment:
    """The start-up scene from a suite id/index or an instance ``.npz`` file.

    Raises:
        uavcore.errors.InvalidInstanceError: unknown id, or a file that is not an instance.
    """
    p = Path(ref)
    if p.suffix == ".npz":
        if not p.exists():
            msg = f"instance file {p} does not exist"
            raise uavcore.errors.InvalidInstanceError(msg)
        return Environment.from_instance(uavcore.Instance.load(p))
    return Environment.from_instance(uavcore.load_instance(ref))


@dataclass(frozen=True)
class PlanRequest:
    """One planning request.

    Attributes:
        goal: ``(x, y, z)`` map metres (``z == 0``: default altitude above the terrain).
        start: ``(x, y, z)`` or ``None`` for the environment's current start.
        source: ``"goal_pose"``, ``"compute_path_to_pose"`` (the action) or ``"get_plan"``.
        request_id: increasing id (for logs and records).
    """

    goal: tuple[float, float, float]
    start: tuple[float, float, float] | None = None
    source: str = "goal_pose"
    request_id: int = 0


@dataclass
class PlanOutcome:
    """What one request produced.

    Attributes:
        status: the outcome code; ``message`` says it in words.
        result: the optimizer's result (``None`` when planning did not start).
        points: the decoded path ``[N, 3]`` (cells, absolute z), or ``None``.
        problem: the problem that was optimised (or ``None``).
        planning_time: seconds from the start of :func:`plan` to its end.
        seed: the seed actually used.
        config: the parameters and request, JSON-friendly.
        dropped_threats: threat keys left out because they cannot influence any path over
            the map (their whole danger zone lies off it).
        n_threats: the number of threats the request was planned with.
        stages: seconds per stage that ran (:data:`STAGES`; a stage that did not run is absent).
        stop_reason: why planning ended: the optimizer's stop reason (``budget``, ``time_limit``,
            ...), ``time_limit`` when the time ran out before or without the optimizer,
            ``cancelled`` when ``should_stop`` fired; ``""`` when planning did not start.
        seeding: the route seed search: ``off``, ``complete``, ``stopped (deadline)`` or
            ``stopped (should_stop)``, with the rows found (``""``: it did not run).
    """

    status: PlanStatus
    message: str
    result: uavcore.OptimizeResult | None = None
    points: np.ndarray | None = None
    problem: uavcore.Problem | None = None
    planning_time: float = 0.0
    seed: int | None = None
    config: dict[str, Any] = field(default_factory=dict)
    dropped_threats: list[tuple[str, int]] = field(default_factory=list)
    n_threats: int = 0
    stages: dict[str, float] = field(default_factory=dict)
    stop_reason: str = ""
    seeding: str = ""

    @property
    def ok(self) -> bool:
        """True for a usable path."""
        return self.status == PlanStatus.OK


def _check_clear(p: np.ndarray, z_abs: float, threats: np.ndarray, heights: np.ndarray, keys: list[tuple[str, int]],
                 drone: float, what: str, finite_heights: bool) -> None:
    """Refuse an endpoint inside a threat: within radius + drone size of its axis and - with
    finite-height threats - below its top (an endpoint above a finite cylinder is not inside it)."""
    err = GoalOccupiedError if what == "goal" else StartOccupiedError
    for (tx, ty, zb, r), h, key in zip(threats, heights, keys):
        d = math.hypot(p[0] - tx, p[1] - ty)
        if d < r + drone and not (finite_heights and z_abs >= zb + h):
            below = f", altitude {z_abs:.2f} m below its top {zb + h:.2f} m" if finite_heights else ""
            msg = (f"{what} lies inside threat {key[0]}/{key[1]} (distance {d:.2f} < radius + drone size "
                   f"= {r + drone:.2f} cells{below})")
            raise err(msg)


def checked_endpoint(env: Environment, params: PlannerParams, xyz: tuple[float, float, float],
                     what: str = "goal") -> np.ndarray:
    """A start or goal checked like every endpoint - on the map, above the terrain, inside the
    altitude band - as the cell endpoint of :class:`uavcore.Instance` (before anything is sized by it).

    Raises:
        StartOutsideMapError / GoalOutsideMapError: off the map or below the terrain.
        StartAltitudeError / GoalAltitudeError: outside ``[altitude_min, altitude_max]`` above the terrain.
    """
    p = endpoint_to_cell(xyz, env.geom, env.H, params.default_altitude, what)
    if not (params.altitude_min <= p[2] <= params.altitude_max):
        # the waypoints are clipped to the band: the first or last segment to an endpoint outside
        # it is one no optimizer can shape, and a verdict on such a path would mean nothing
        err = GoalAltitudeError if what == "goal" else StartAltitudeError
        msg = (f"{what} altitude {p[2]:.6g} m above the terrain is outside the altitude band "
               f"[{params.altitude_min:g}, {params.altitude_max:g}] m (altitude_min, altitude_max)")
        raise err(msg)
    return p


def _build(env: Environment, params: PlannerParams, req: PlanRequest
           ) -> tuple[uavcore.Instance, list[tuple[str, int]]]:
    start_xyz = req.start if req.start is not None else env.start
    if start_xyz is None:
        msg = "no start known: publish initialpose or give a start in the get_plan request"
        raise StartOutsideMapError(msg)
    start = checked_endpoint(env, params, start_xyz, "start")
    goal = checked_endpoint(env, params, req.goal, "goal")
    threats, heights, keys, dropped = threats_to_cells(env.threats, env.geom, env.reach_margin_cells)
    drone = env.constants.get("drone_size", INSTANCE_CONSTANTS["drone_size"])
    finite = params.finite_height_threats
    for what, p in (("start", start), ("goal", goal)):
        z_abs = p[2] + ground_at(env.H, p[0], p[1]) if finite else 0.0
        _check_clear(p, z_abs, threats, heights, keys, drone, what, finite)
    if math.hypot(goal[0] - start[0], goal[1] - start[1]) == 0:
        msg = "goal coincides with the start in x, y"
        raise GoalOccupiedError(msg)
    inst = uavcore.Instance(H=env.H, threats=threats, threat_heights=heights, start=start, goal=goal,
                            zmin=params.altitude_min, zmax=params.altitude_max, resolution=env.geom.resolution,
                            id=env.source, **env.constants)
    return inst, dropped


def warm_start_point(previous: PlanOutcome | None, prob: uavcore.Problem) -> np.ndarray | None:
    """The previous request's best vector if it is valid for ``prob``, else ``None``.

    It is valid when the previous problem had the same start, goal and number of waypoints
    (then the decision vector means the same path and has the same bounds); the terrain,
    threats and altitude band may have changed.
    """
    if previous is None or previous.result is None or previous.problem is None:
        return None
    old = previous.problem
    x = np.asarray(previous.result.x, dtype=np.float64)
    if (old.dim != prob.dim or x.shape != (prob.dim,) or not np.all(np.isfinite(x))
            or not np.array_equal(old.instance.start, prob.instance.start)
            or not np.array_equal(old.instance.goal, prob.instance.goal)):
        return None
    if np.any(x < prob.lower) or np.any(x > prob.upper):
        return None
    return x


class RequestClock:
    """The one deadline of a request, its stop flag, and the seconds each stage used.

    Args:
        time_limit: seconds from now (``<= 0``: no limit).
        should_stop: the request's stop flag (``None``: never).
    """

    def __init__(self, time_limit: float, should_stop: Callable[[], bool] | None = None) -> None:
        self.time_limit = float(time_limit) if time_limit > 0 else 0.0
        self.t0 = time.monotonic()
        self.deadline: float | None = self.t0 + self.time_limit if self.time_limit > 0 else None
        """Absolute :func:`time.monotonic` seconds, or ``None``."""
        self.seed_deadline: float | None = (self.t0 + SEED_SHARE * self.time_limit if self.time_limit > 0
                                            else None)
        """When the route oracle and the seed search must give up (:data:`SEED_SHARE` of the limit)."""
        self.should_stop = should_stop
        self.stages: dict[str, float] = {}

    def remaining(self) -> float | None:
        """Seconds left (``None``: no limit; may be ``<= 0``)."""
        return None if self.deadline is None else self.deadline - time.monotonic()

    def stopped(self) -> bool:
        """``should_stop`` says the request is no longer wanted."""
        return self.should_stop is not None and bool(self.should_stop())

    def elapsed(self) -> float:
        """Seconds since the request started."""
        return time.monotonic() - self.t0

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time a stage (added to :attr:`stages`, also when it raises)."""
        t = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - t)

    def add(self, name: str, seconds: float) -> None:
        """Count ``seconds`` for stage ``name``."""
        self.stages[name] = self.stages.get(name, 0.0) + max(0.0, float(seconds))

    def rounded(self) -> dict[str, float]:
        """:attr:`stages` in :data:`STAGES` order, rounded to microseconds."""
        return {k: round(self.stages[k], 6) for k in STAGES if k in self.stages}

    def preempted(self, req: PlanRequest, what: str) -> PlanPreemptedError:
        """The error of a request stopped through ``should_stop`` (``what``: where)."""
        return PlanPreemptedError(f"request {req.request_id} preempted {what}, {self.elapsed():.3f} s into planning")


def _seed_result(prob: uavcore.Problem, x0: np.ndarray | None, optimizer: str, budget: int, seed: int
                 ) -> OptimizeResult | None:
    """The best of the start points ``x0`` (route seeds, warm start) as a result stopped by the time
    limit before the optimizer started (``None``: no start point). Its evaluations are counted."""
    if x0 is None:
        return None
    t = time.perf_counter()
    X = np.atleast_2d(np.asarray(x0, dtype=np.float64))[:max(1, budget)]
    f = np.asarray(prob.evaluate(X), dtype=np.float64)
    f = np.where(np.isnan(f), np.inf, f)
    i = int(np.argmin(f))
    x = X[i].copy()
    return OptimizeResult(x=x, f=float(f[i]), nfev=len(X), evals_at_best=i + 1,
                          history=np.array([[i + 1, float(f[i])]]), stop_reason=StopReason.TIME_LIMIT,
                          message=(f"{STOP_MESSAGES[StopReason.TIME_LIMIT]} before the optimizer started: the best of "
                                   f"{len(X)} start point(s)"),
                          wall_time=time.perf_counter() - t, kernel_time=time.perf_counter() - t, optimizer=optimizer,
                          options={}, seed=seed, nit=0, budget=budget, problem=str(getattr(prob, "name", "")),
                          extra=dict(prob.describe(x)), verdict=prob.verdict(x))


def plan(env: Environment | None, params: PlannerParams, req: PlanRequest, *,
         should_stop: Callable[[], bool] | None = None, progress: ProgressFn | None = None,
         progress_interval: float = 0.2, previous: PlanOutcome | None = None) -> PlanOutcome:
    """Plan one request; never raises (errors become the outcome's status).

    Args:
        env: the scene (``None``: not ready).
        params: parameter snapshot.
        req: the request.
        should_stop: cooperative cancellation, seen by every stage: between stages, by the route
            oracle and the seed search every few milliseconds, by the optimizer between batches.
        progress: receives the best path so far, its cost and evaluations (:data:`ProgressFn`).
        progress_interval: seconds between progress calls (while the optimizer runs).
        previous: the previous request's outcome; with ``params.warm_start`` its best path
            warm-starts this one when :func:`warm_start_point` accepts it (the record's
            ``config["warm_start"]`` says whether it did).

    ``params.time_limit`` (> 0) is one deadline for the whole request, from the start of this call
    (module docstring): the route seeding may use :data:`SEED_SHARE` of it, the optimizer gets
    what remains.

    Returns:
        The outcome: ``OK`` with a path, ``PREEMPTED`` when ``should_stop`` fired (the node
        turns it into ``CANCELLED`` at shutdown), ``NO_VALID_PATH`` when the best path has a
        collision (:meth:`uavcore.Problem.collisions` > 0, whatever its cost), ``TIMEOUT`` when
        the time ran out with no path at all, or an error status. :attr:`PlanOutcome.stages`
        holds the seconds per stage.
    """
    t0 = time.perf_counter()
    clock = RequestClock(params.time_limit, should_stop)
    seed = params.seed if params.seed >= 0 else int(np.random.SeedSequence().generate_state(1)[0])
    config = {"params": params.to_dict(), "request": {"goal": list(req.goal), "start": None if req.start is None
                                                      else list(req.start), "source": req.source,
                                                      "request_id": req.request_id},
              "seed_used": seed, "warm_start": False}
    prob: uavcore.Problem | None = None
    dropped: list[tuple[str, int]] = []
    stop_reason, seeding = "", ""

    def outcome(status: PlanStatus, message: str, res: uavcore.OptimizeResult | None = None,
                points: np.ndarray | None = None) -> PlanOutcome:
        config["stages"] = clock.rounded()
        if seeding:
            config["seeding"] = seeding
        if stop_reason:
            config["stop_reason"] = stop_reason
        return PlanOutcome(status, message, res, points, prob, time.perf_counter() - t0, seed, config, dropped,
                           prob.instance.n_threats if prob is not None else 0, clock.rounded(), stop_reason,
                           seeding)

    try:
        if env is None:
            msg = "no environment loaded (the start-up instance failed to load); publish a heightmap"
            raise NotReadyError(msg)
        with clock.stage("scene"):
            optimizer = canonical_optimizer(params.optimizer)
            inst, dropped = _build(env, params, req)
            prob = uavcore.Problem(inst, params.waypoints, params.model_options(), parallel=params.parallel_kernel)
        if clock.stopped():
            raise clock.preempted(req, "after the scene build")
        cb = None
        if progress is not None:
            pr = prob

            def cb(x: np.ndarray, f: float, nfev: int) -> None:
                progress(pr.decode(x), float(f), int(nfev))

        x0 = warm_start_point(previous, prob) if params.warm_start else None
        config["warm_start"] = x0 is not None
        seeding = "off"
        if params.seed_route:  # the route oracle and the seed search, bounded by their share of the deadline
            t = time.perf_counter()
            # cache=False: no disk file per request (every goal is a new instance); the oracle's own
            # in-memory memo of complete reports is bounded (uavcore.route.seed)
            so = seed_outcome(prob, cache=False, deadline=clock.seed_deadline, should_stop=should_stop)
            oracle_s = float(so.seconds.get("oracle", 0.0))
            clock.add("oracle", oracle_s)
            clock.add("seed", time.perf_counter() - t - oracle_s)
            n_rows = 0 if so.rows is None else len(so.rows)
            seeding = (f"stopped ({so.stopped_by}), {n_rows} row(s)" if so.stopped
                       else f"complete, {n_rows} row(s)")
            if so.stopped_by == "should_stop" or clock.stopped():
                raise clock.preempted(req, "in the route oracle / seed search")
            if so.rows is not None:
                x0 = so.rows if x0 is None else np.vstack([so.rows, np.atleast_2d(x0)])
        left = clock.remaining()
        res = None
        if left is None or left > 0:
            with clock.stage("optimizer"):
                res = uavcore.minimize(prob, optimizer, budget=params.budget, seed=seed, time_limit=left,
                                       should_stop=should_stop, callback=cb, callback_interval=progress_interval,
                                       x0=x0)
            if res.stop_reason == StopReason.CANCELLED:
                stop_reason = StopReason.CANCELLED.value
                raise clock.preempted(req, f"in the optimizer, {res.nfev} evaluations")
            if res.nfev == 0:  # the time ran out before its first evaluation
                res = None
        if res is None:
            stop_reason = StopReason.TIME_LIMIT.value
            with clock.stage("seed"):  # evaluating the start points: the optimizer never ran
                res = _seed_result(prob, x0, optimizer, params.budget, seed)
            if res is None:
                msg = (f"time_limit ({params.time_limit:g} s) reached before any path was found: no route seed "
                       f"({seeding}), and no time left for the optimizer")
                raise TimeLimitError(msg)
        stop_reason = res.stop_reason.value
        with clock.stage("conversion"):
            points = prob.decode(res.x)
        if not math.isfinite(res.f):  # never OK nor feasible, whatever path produced it
            return outcome(PlanStatus.NO_VALID_PATH,
                           f"the best path's cost is not a finite number (total = {res.f}) after {res.nfev} "
                           "evaluations: it is neither OK nor feasible", res, points)
        if not res.feasible:
            # the route oracle tells "no threat-free route exists" (proved) from "none found"
            with clock.stage("verdict"):
                verdict = no_path_message(prob, cache=False, deadline=clock.deadline, should_stop=should_stop)
            if clock.stopped():
                raise clock.preempted(req, "in the no-path verdict")
            n_coll = res.extra.get("collisions")
            return outcome(PlanStatus.NO_VALID_PATH,
                           f"{verdict}: best path still has {n_coll} collision(s) (segment within R + D of a "
                           f"threat{', or below the terrain clearance' if params.terrain_clearance else ''}) "
                           f"after {res.nfev} evaluations", res, points)
        return outcome(PlanStatus.OK, f"{optimizer}: f = {res.f:.6g} in {res.nfev} evaluations ({res.message})",
                       res, points)
    except Exception as exc:  # noqa: BLE001 - every failure becomes a status, the node keeps serving
        if isinstance(exc, TimeLimitError):
            stop_reason = StopReason.TIME_LIMIT.value
        elif isinstance(exc, PlanPreemptedError):
            stop_reason = StopReason.CANCELLED.value
        return outcome(status_of(exc), str(exc) or type(exc).__name__)


WARM_UP_BUDGET = 6000
"""Most evaluations of the warm-up's request: twice what the default EA4eig needs to reach every kernel
it has (3 000; counted with Numba's dispatchers before and after a request of 30 000)."""


@dataclass
class WarmUp:
    """What :func:`warm_up` ran and how long it took.

    Attributes:
        seconds: the whole warm-up.
        steps: what ran, in words (one line each, for the log).
    """

    seconds: float = 0.0
    steps: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        return f"{self.seconds:.2f} s: " + ("; ".join(self.steps) if self.steps else "nothing to warm up")


def warm_up(env: Environment | None, params: PlannerParams) -> WarmUp:
    """Run, before the node says it is ready, everything a request with these parameters runs, so
    that the first request compiles nothing (Numba compiles a kernel at its first call, or loads it
    from its cache):

    * the batch kernels at 1 and 128 rows (cost, breakdown, collisions, decode);
    * the route oracle's kernels on tiny scenes (:func:`uavcore.route.decision.warm_up`);
    * one whole request on a scene made for it: the start and the goal at a fifth and four fifths
      of the map, the altitude band's middle, one threat between them - route seeding runs the
      oracle's searches only when a threat is in the way - and the optimizer over its budget (at
      most :data:`WARM_UP_BUDGET` evaluations): an ensemble's later phases have kernels of their
      own (EA4eig's CMA-ES update and sampling, its IDE trials, the selections), which a few
      hundred evaluations never reach.

    Returns:
        What ran (:class:`WarmUp`). Errors are left to the first real request to report.
    """
    t0 = time.perf_counter()
    out = WarmUp()
    try:  # the oracle's kernels: one that compiles during a request cannot be stopped by its deadline
        oracle_warm_up()
        out.steps.append(f"route oracle kernels in {time.perf_counter() - t0:.2f} s")
    except Exception as exc:  # noqa: BLE001 - the first request reports what is wrong
        out.steps.append(f"route oracle kernels: {exc}")
    if env is None:
        return out
    x0, x1, y0, y1 = env.geom.extent
    mid = 0.5 * (params.altitude_min + params.altitude_max)
    start = (x0 + 0.2 * (x1 - x0), y0 + 0.2 * (y1 - y0), 0.0)
    req = PlanRequest(goal=(x0 + 0.8 * (x1 - x0), y0 + 0.8 * (y1 - y0), 0.0), start=start, source="warmup")
    quiet = PlannerParams(**{**params.to_dict(), "budget_evaluations": min(params.budget, WARM_UP_BUDGET),
                             "budget_base": params.budget_base, "time_limit": 0.0, "default_altitude": mid,
                             "warm_start": False})
    # two threats one behind the other on the way (the oracle hands Numba read-only arrays for one threat or
    # none, and copies for more: each is a signature of its own, so the one-threat scene is searched too)
    r, base = 0.04 * min(x1 - x0, y1 - y0), float(np.min(env.H)) - 1.0
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    pair = {("warmup", 0): Threat(cx - r, cy - r, base, r), ("warmup", 1): Threat(cx + r, cy + r, base, r)}
    scene = env.with_threats(pair).with_start(start)
    single = env.with_threats({("warmup", 0): Threat(cx, cy, base, r)}).with_start(start)
    try:
        inst, _ = _build(scene, quiet, req)
        prob = uavcore.Problem(inst, quiet.waypoints, quiet.model_options(), parallel=quiet.parallel_kernel)
        rng = np.random.default_rng(0)
        for n in (1, 128):
            X = prob.random(n, rng)
            prob.evaluate(X)
            prob.breakdown(X)
            prob.collisions(X)
            prob.decode(X[0])
    except Exception as exc:  # noqa: BLE001 - the first request reports configuration errors
        out.steps.append(f"stopped: {exc}")
        out.seconds = time.perf_counter() - t0
        return out
    out.steps.append(f"batch kernels (1 and 128 rows) in {time.perf_counter() - t0:.2f} s")
    t1 = time.perf_counter()
    res = plan(scene, quiet, req, progress=lambda _pts, _f, _n: None)
    if quiet.seed_route:
        try:
            inst1, _ = _build(single, quiet, req)
            route_seed(uavcore.Problem(inst1, quiet.waypoints, quiet.model_options()), cache=False)
        except Exception:  # noqa: BLE001 - the first request reports what is wrong
            pass
    seeding = "route seeding around one and two threats, " if quiet.seed_route else ""
    out.steps.append(f"one request ({seeding}{quiet.optimizer} over {quiet.budget} "
                     f"evaluations: {res.status.name}) in {time.perf_counter() - t1:.2f} s")
    out.steps.append(f"kernel cache: {kernel_cache_dir()}")
    out.seconds = time.perf_counter() - t0
    return out


def kernel_cache_dir() -> str:
    """Where Numba keeps the compiled kernels of this install (docs/install.md: the kernel cache):
    next to the sources (``__pycache__``) when that folder is writable, else the user's cache
    folder, or ``NUMBA_CACHE_DIR`` when set."""
    try:
        from uavcore.model import _kernels

        cache = _kernels.cost_batch_serial._cache
        return f"{cache._cache_path} ({type(cache._impl.locator).__name__})"
    except Exception as exc:  # noqa: BLE001 - Numba's internals may move; the answer is for the log
        return f"unknown ({exc!r})"
