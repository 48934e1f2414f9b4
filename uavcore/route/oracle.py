"""The route oracle: does a threat-free path exist, and which one?

Two questions, answered by geometric search over the free space (the map box minus the open
discs of radius ``R + D`` around the threat centres, the region where the cost's F2 does not
charge ``J_pen``):

* :func:`planar_route` -- **in the plane**: a shortest route on a 16-connected lattice of spacing
  ``resolution`` cells (every edge checked exactly against the discs), shortened by line-of-sight
  shortcuts. When it finds none, a conservative cell test decides whether that is a proof: the
  lattice cells covered by the discs are removed, and if start and goal are not
  8-connected through the remaining cells, *no* threat-free route exists at all (a continuous route
  passes through a chain of 8-adjacent cells that each meet the free space; a cell that meets two or
  more discs is also removed when each of its 8 x 8 sub-squares lies inside one of them, so walls of
  overlapping discs thicker than about ``resolution / 8`` are seen). Otherwise the answer
  is "unknown" (a passage narrower than the resolution).
* :func:`decision_route` -- **within the decision space** of a :class:`~uavcore.model.Problem`:
  ``n`` steps of length ``r <= r_max``, compass headings ``phi`` inside the encoding's bounds
  (the faithful cone ``[phi0 - pi/4, phi0 + pi/4]`` with its phi/phi0 quirk, or the extended
  model's wider bounds), each waypoint clipped to the map as the decoding clips it (so a step
  aimed out of the map slides along the edge with a heading outside the cone), and a free last
  segment to the goal. Resolution-complete: every route whose waypoints lie on the lattice of
  spacing ``resolution`` is considered (a shortest one over ``n`` layers is returned); "none" means
  none on that lattice, not a proof.

Every route returned is verified exactly (distance ``>= R + D + clearance`` from every centre, for
every segment) and comes with its decision vector (see :mod:`uavcore.route.fit`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from uavcore.model.instance import Instance
from uavcore.route import _geom as G
from uavcore.route import _index as X
from uavcore.route.index import SceneIndex, scene_index
from uavcore.route.stop import STOPPED, WORK_CHUNK, RouteStopped, Stop

__all__ = [
    "DEFAULT_PLANAR_RESOLUTION",
    "SAFETY",
    "STOPPED",
    "DecisionResult",
    "PlanarResult",
    "collision_count",
    "decision_route",
    "planar_route",
    "route_is_clear",
    "terrain_route",
    "threat_discs",
]

DEFAULT_PLANAR_RESOLUTION = 2.0
"""Lattice spacing (cells) of the planar search."""

SAFETY = 1e-6
"""Extra distance (cells) every returned route keeps beyond ``R + D`` (rounding of the decoding)."""


def threat_discs(instance: Instance, clearance: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(cx, cy, rr)`` of the collision discs: radius ``R + D + clearance``."""
    t = np.asarray(instance.threats, dtype=np.float64).reshape(-1, 4)
    rr = t[:, 3] + float(instance.drone_size) + float(clearance)
    return np.ascontiguousarray(t[:, 0]), np.ascontiguousarray(t[:, 1]), np.ascontiguousarray(rr)


def collision_count(instance: Instance, path_xy: np.ndarray) -> int:
    """Number of (segment, threat) pairs of the polyline ``path_xy[N, >=2]`` whose xy distance is
    ``< R + D`` -- the pairs the cost's F2 charges ``J_pen`` (plain geometry, the DistP2S rule)."""
    p = np.asarray(path_xy, dtype=np.float64)[:, :2]
    cx, cy, rr = threat_discs(instance)
    n = 0
    for a, b in zip(p[:-1], p[1:], strict=True):
        for k in range(cx.shape[0]):
            c = np.array([cx[k], cy[k]])
            if np.all(a == b):
                d = float(np.hypot(*(c - a)))
            elif np.dot(a - b, c - b) * np.dot(b - a, c - a) >= 0:
                d = abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])) / float(np.hypot(*(b - a)))
            else:
                d = min(float(np.hypot(*(c - a))), float(np.hypot(*(c - b))))
            n += d < rr[k]
    return int(n)


def route_is_clear(instance: Instance, path_xy: np.ndarray, clearance: float = 0.0) -> bool:
    """Every segment of ``path_xy`` keeps ``>= R + D + clearance`` from every threat centre."""
    cx, cy, rr = threat_discs(instance, clearance)
    p = np.asarray(path_xy, dtype=np.float64)
    return all(G.seg_clear(a[0], a[1], b[0], b[1], cx, cy, rr) for a, b in zip(p[:-1], p[1:], strict=True))


def _lattice(instance: Instance, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Lattice coordinates spanning the map box exactly (spacing <= ``resolution``)."""
    if not (math.isfinite(resolution) and resolution > 0):
        msg = f"resolution must be a positive number of cells, got {resolution!r}"
        raise ValueError(msg)
    xmin, xmax, ymin, ymax = instance.limits
    nx = max(2, math.ceil((xmax - xmin) / resolution) + 1)
    ny = max(2, math.ceil((ymax - ymin) / resolution) + 1)
    return np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny)


def _discs_index(instance: Instance, clearance: float, keep: np.ndarray | None = None) -> SceneIndex:
    """The cached :class:`~uavcore.route.index.SceneIndex` of the scene's discs of radius
    ``R + D + clearance`` (only the threats ``keep`` when given)."""
    cx, cy, rr = threat_discs(instance, clearance)
    if keep is not None:
        cx, cy, rr = cx[keep], cy[keep], rr[keep]
    return scene_index(cx, cy, rr, instance.limits)


def _abs_altitude(instance: Instance, p: np.ndarray) -> float:
    """Absolute altitude of the start or goal ``p = [x, y, z_rel]`` (terrain at its rounded cell)."""
    return float(p[2]) + instance.terrain_at(float(p[0]), float(p[1]))


def _highest_reachable(instance: Instance) -> float:
    """The highest absolute altitude a decoded path can have at any of its points: a waypoint is
    clipped to ``z_rel <= zmax`` above the terrain; the start and goal are where they are."""
    return max(float(instance.zmax) + float(np.max(instance.H)), _abs_altitude(instance, instance.start),
               _abs_altitude(instance, instance.goal))


def _tall_threats(instance: Instance, finite_height_threats: bool) -> np.ndarray | None:
    """With finite-height threats, the mask of the threats no path can pass above (top above the
    highest reachable altitude: every segment near them collides, as for unbounded cylinders);
    ``None`` when every threat is such (or the model's threats are unbounded)."""
    if not finite_height_threats or instance.n_threats == 0:
        return None
    tops = instance.threats[:, 2] + instance.threat_heights
    tall = tops > _highest_reachable(instance)
    return None if bool(np.all(tall)) else tall


@dataclass
class PlanarResult:
    """Answer of :func:`planar_route`.

    Attributes:
        status: ``"exists"`` (``route`` is threat-free), ``"none"`` (proved: no threat-free route
            exists at all), ``"unknown"`` (none found at this resolution, not disproved) or
            ``"stopped"`` (the deadline passed or a stop was requested: no answer).
        reason: one line saying why.
        route: ``(m, 2)`` xy polyline from start to goal (``None`` unless ``"exists"``).
        length: its xy length (cells).
        resolution: lattice spacing used (cells).
        clearance: the extra distance beyond ``R + D`` the route keeps.
        seconds: wall seconds per stage of the computation (``index``, ``free``, ``search``,
            ``shortcut``, ``cover``).
        stopped_by: ``"deadline"`` or ``"should_stop"`` for a ``"stopped"`` answer, else ``""``.
    """

    status: str
    reason: str
    route: np.ndarray | None = None
    length: float = math.inf
    resolution: float = DEFAULT_PLANAR_RESOLUTION
    clearance: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    stopped_by: str = ""

    @property
    def exists(self) -> bool:
        """A threat-free planar route was found."""
        return self.status == "exists"

    @property
    def stopped(self) -> bool:
        """The computation was stopped before it had an answer."""
        return self.status == STOPPED

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        d = asdict(self)
        d["route"] = None if self.route is None else np.asarray(self.route).tolist()
        d["length"] = None if not math.isfinite(self.length) else float(self.length)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PlanarResult:
        """Inverse of :meth:`to_dict`."""
        kw = dict(d)
        kw["route"] = None if kw.get("route") is None else np.asarray(kw["route"], dtype=np.float64)
        kw["length"] = math.inf if kw.get("length") is None else float(kw["length"])
        return cls(**kw)


def _point_hit(instance: Instance, p: np.ndarray, clearance: float, finite_height_threats: bool = False) -> int:
    """The first threat whose disc holds the start or goal ``p`` (``-1``: none); with finite-height
    threats only a threat whose top is above ``p``'s altitude holds it (a path can end above one)."""
    cx, cy, rr = threat_discs(instance, clearance)
    inside = (cx - p[0]) ** 2 + (cy - p[1]) ** 2 < rr**2
    if finite_height_threats:
        inside &= _abs_altitude(instance, p) < instance.threats[:, 2] + instance.threat_heights
    hit = np.flatnonzero(inside)
    return int(hit[0]) if hit.size else -1


def _shortcut(route: np.ndarray, ix: SceneIndex, stop: Stop | None = None) -> np.ndarray:
    pts = np.asarray(route, dtype=np.float64)
    px = np.ascontiguousarray(pts[:, 0])
    py = np.ascontiguousarray(pts[:, 1])
    keep = np.zeros(len(pts), dtype=np.int64)
    st = np.array([0, 1], dtype=np.int64)
    while not X.shortcut_chunk(px, py, *ix.args, keep, st, WORK_CHUNK):
        if stop is not None:
            stop.check()
    return pts[keep[: st[1]]]


def shortcut(instance: Instance, route: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """Greedy line-of-sight shortening of a threat-free polyline (keeps it threat-free)."""
    return _shortcut(route, _discs_index(instance, clearance + SAFETY))


def _dijkstra(xs: np.ndarray, ys: np.ndarray, free: np.ndarray, src: np.ndarray, src_d: np.ndarray,
              ix: SceneIndex, stop: Stop) -> tuple[np.ndarray, np.ndarray]:
    """:func:`uavcore.route._geom.grid_dijkstra` in bounded chunks (the stop checked in between)."""
    dist, parent, done, heap, pos, hs = X.dijkstra_state(free.size, src, src_d)
    while not X.dijkstra_chunk(xs, ys, free, dist, parent, done, heap, pos, hs, *ix.args, WORK_CHUNK):
        stop.check()
    return dist, parent


def planar_route(instance: Instance, resolution: float = DEFAULT_PLANAR_RESOLUTION,
                 clearance: float = 0.0, *, finite_height_threats: bool = False, deadline: float | None = None,
                 should_stop: Callable[[], bool] | None = None) -> PlanarResult:
    """Does a threat-free route from start to goal exist in the plane (the map minus the discs)?

    Args:
        instance: the scene (map box, threats, start, goal, drone size).
        resolution: lattice spacing in cells (a passage narrower than about this may be missed,
            giving ``"unknown"``, never a wrong ``"none"``).
        clearance: extra distance beyond ``R + D`` the route must keep (e.g. the danger zone ``S``).
        finite_height_threats: the model's threats have finite heights (the extended model's switch):
            a path may pass above a threat whose top is below the highest reachable altitude, so only
            the threats taller than that can prove "none", a start or goal above a threat is not
            inside it, and without such a proof the answer is ``"unknown"``.
        deadline: absolute :func:`time.monotonic` seconds after which the search gives up.
        should_stop: ``() -> bool``, asked between bounded chunks of work; ``True`` gives up.

    Returns:
        A :class:`PlanarResult` (``"stopped"`` when the deadline or ``should_stop`` ended it; the
        time per stage in ``seconds`` in every case).
    """
    stop = Stop(deadline, should_stop)
    try:
        res = _planar(instance, resolution, clearance, finite_height_threats, stop)
    except RouteStopped as e:
        res = PlanarResult(STOPPED, str(e), resolution=resolution, clearance=clearance, stopped_by=e.by)
    res.seconds = stop.rounded()
    return res


def _planar(instance: Instance, resolution: float, clearance: float, finite: bool, stop: Stop) -> PlanarResult:
    s = np.asarray(instance.start[:2], dtype=np.float64)
    g = np.asarray(instance.goal[:2], dtype=np.float64)
    xs, ys = _lattice(instance, resolution)
    stop.check()
    tall = _tall_threats(instance, finite)
    for name, p in (("start", instance.start), ("goal", instance.goal)):
        k = _point_hit(instance, p, clearance, finite)
        if k >= 0:
            t = instance.threats[k]
            above = "" if tall is None else (f", its top at {t[2] + instance.threat_heights[k]:g} m above the "
                                              f"{name}'s {_abs_altitude(instance, p):g} m")
            return PlanarResult("none", f"the {name} ({p[0]:g}, {p[1]:g}) lies inside threat {k} "
                                f"(centre ({t[0]:g}, {t[1]:g}), R + D + clearance = "
                                f"{t[3] + instance.drone_size + clearance:g}{above})",
                                resolution=resolution, clearance=clearance)
    with stop.stage("index"):
        ix = _discs_index(instance, clearance + SAFETY)
    if ix.seg_clear(s[0], s[1], g[0], g[1]):
        route = np.array([s, g])
        return PlanarResult("exists", "the straight segment from start to goal is threat-free", route,
                            float(np.hypot(*(g - s))), resolution, clearance)
    with stop.stage("free"):
        free = ix.free_nodes(xs, ys, stop)
    nx = xs.shape[0]

    def near(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i0 = int(np.searchsorted(xs, p[0]))
        j0 = int(np.searchsorted(ys, p[1]))
        idx, dist = [], []
        for j in range(max(0, j0 - 2), min(len(ys), j0 + 2)):
            for i in range(max(0, i0 - 2), min(nx, i0 + 2)):
                if free[j, i] and ix.seg_clear(p[0], p[1], xs[i], ys[j]):
                    idx.append(j * nx + i)
                    dist.append(math.hypot(xs[i] - p[0], ys[j] - p[1]))
        return np.array(idx, dtype=np.int64), np.array(dist, dtype=np.float64)

    src, src_d = near(s)
    dst, dst_d = near(g)
    if src.size and dst.size:
        with stop.stage("search"):
            dist, parent = _dijkstra(xs, ys, free, src, src_d, ix, stop)
        tot = dist[dst] + dst_d
        b = int(np.argmin(tot))
        if math.isfinite(tot[b]):
            chain = []
            u = int(dst[b])
            while u >= 0:
                chain.append((xs[u % nx], ys[u // nx]))
                u = int(parent[u])
            route = np.vstack([s, np.array(chain[::-1]), g])
            with stop.stage("shortcut"):
                route = _shortcut(route, ix, stop)
            length = float(np.sum(np.hypot(*np.diff(route, axis=0).T)))
            return PlanarResult("exists", f"found a threat-free route of {len(route) - 2} corner(s) on the "
                                f"{resolution:g}-cell lattice", route, length, resolution, clearance)
    # none found: is it a proof? cells covered by the discs are removed; a route needs a chain of
    # 8-adjacent remaining cells from the start's cell to the goal's. With finite-height threats only
    # the threats no path can pass above take part.
    from scipy import ndimage

    with stop.stage("cover"):
        blocked = _discs_index(instance, clearance, tall).blocked_cells(xs, ys, stop)
        labels, _ = ndimage.label(~blocked, structure=np.ones((3, 3), dtype=bool))

    def cell(p: np.ndarray) -> tuple[int, int]:
        i = min(max(int(np.searchsorted(xs, p[0], side="right")) - 1, 0), len(xs) - 2)
        j = min(max(int(np.searchsorted(ys, p[1], side="right")) - 1, 0), len(ys) - 2)
        return j, i

    ls, lg = labels[cell(s)], labels[cell(g)]
    if tall is None:
        if ls == 0 or lg == 0 or ls != lg:
            return PlanarResult("none", "no threat-free route exists: the threat discs (R + D) separate the "
                                "start from the goal (proved by a conservative cell cover of the free space "
                                f"at {resolution:g} cells)", resolution=resolution, clearance=clearance)
        return PlanarResult("unknown", f"no route found on the {resolution:g}-cell lattice, but the discs do not "
                            "provably separate start and goal (a passage narrower than the resolution?)",
                            resolution=resolution, clearance=clearance)
    top = _highest_reachable(instance)
    n_tall = int(np.count_nonzero(tall))
    if ls == 0 or lg == 0 or ls != lg:
        return PlanarResult("none", f"no threat-free route exists: the discs (R + D) of the {n_tall} threat(s) "
                            f"whose tops are above the highest reachable altitude ({top:g} m) separate the "
                            "start from the goal (proved by a conservative cell cover of the free space at "
                            f"{resolution:g} cells)", resolution=resolution, clearance=clearance)
    return PlanarResult("unknown", f"no route around every threat found on the {resolution:g}-cell lattice; "
                        f"{instance.n_threats - n_tall} of the {instance.n_threats} finite-height threats have "
                        f"tops below the highest reachable altitude ({top:g} m), so a path over them may exist "
                        "(not searched) and the planar cover proves nothing", resolution=resolution,
                        clearance=clearance)


# ---------------------------------------------------------------------------- decision space
DS_LATTICE_STEPS = (16, 32)
"""Default decision-space lattices, coarse to fine: ``resolution = max(2, r_max / k)`` cells for each
``k`` until one finds a route (the finer one costs about 16x the coarse one)."""

TERRAIN_LATTICE_STEPS = (8, 16)
"""Lattices of :func:`terrain_route` (a warm start, so coarser and faster than the oracle's)."""


@dataclass
class DecisionResult:
    """Answer of :func:`decision_route`.

    Attributes:
        status: ``"exists"`` (``x`` decodes to a threat-free path), ``"none"`` (no route on the
            lattice; for headings the encoding cannot express, or a start walled in, see ``reason``)
            or ``"stopped"`` (the deadline passed or a stop was requested: no answer).
        reason: one line.
        x: decision vector (``None`` unless ``"exists"``).
        route: ``(n + 2, 2)`` decoded xy path (start, waypoints, goal).
        length: its xy length.
        method: ``"planar-fit"`` (the planar route fitted) or ``"lattice"`` (the layered search).
        resolution: lattice spacing (cells) of the layered search.
        seconds: wall seconds per stage (``planar``: the planar answer when computed here, ``fit``,
            ``index``, ``free``, ``layered``, ``verify``).
        stopped_by: ``"deadline"`` or ``"should_stop"`` for a ``"stopped"`` answer, else ``""``.
    """

    status: str
    reason: str
    x: np.ndarray | None = None
    route: np.ndarray | None = None
    length: float = math.inf
    method: str = ""
    resolution: float = 0.0
    clearance: float = 0.0
    seconds: dict[str, float] = field(default_factory=dict)
    stopped_by: str = ""

    @property
    def exists(self) -> bool:
        """A threat-free route in the decision space was found."""
        return self.status == "exists"

    @property
    def stopped(self) -> bool:
        """The computation was stopped before it had an answer."""
        return self.status == STOPPED

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        d = asdict(self)
        for key in ("x", "route"):
            d[key] = None if d[key] is None else np.asarray(d[key]).tolist()
        d["length"] = None if not math.isfinite(self.length) else float(self.length)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DecisionResult:
        """Inverse of :meth:`to_dict`."""
        kw = dict(d)
        for key in ("x", "route"):
            kw[key] = None if kw.get(key) is None else np.asarray(kw[key], dtype=np.float64)
        kw["length"] = math.inf if kw.get("length") is None else float(kw["length"])
        return cls(**kw)


def _verified(problem, x: np.ndarray, clearance: float) -> np.ndarray | None:
    """The decoded xy path of ``x`` if it is threat-free (exact check), else ``None``."""
    path = np.asarray(problem.decode(x))[:, :2]
    return path if route_is_clear(problem.instance, path, clearance) else None


def _stopped_decision(e: RouteStopped, clearance: float) -> DecisionResult:
    return DecisionResult(STOPPED, str(e), clearance=clearance, stopped_by=e.by)


def decision_route(problem, resolution: float | None = None, clearance: float = 0.0,
                   planar: PlanarResult | None = None, *, deadline: float | None = None,
                   should_stop: Callable[[], bool] | None = None) -> DecisionResult:
    """Does a threat-free path exist within ``problem``'s decision space? (see the module docstring)

    The planar route (``planar``, computed if not given) is tried first: fitted to the ``n``
    waypoints it answers "exists" when its headings fit the bounds. Otherwise a layered search over
    the lattice of spacing ``resolution`` (default ``max(2, r_max / 16)`` cells) finds a shortest
    route of ``n`` steps obeying the step and heading bounds with the decoding's map clipping
    (default: ``r_max / 16``, then ``r_max / 32`` if the coarse lattice has none).

    Args:
        problem: a :class:`uavcore.Problem` (its bounds define the decision space; with its option
            ``finite_height_threats`` the planar answer is the finite-height one, see :func:`planar_route`).
        resolution: lattice spacing of the layered search (cells).
        clearance: extra distance beyond ``R + D`` the route keeps.
        planar: a precomputed :func:`planar_route` answer with the same clearance (a ``"stopped"`` one
            gives a ``"stopped"`` answer).
        deadline: absolute :func:`time.monotonic` seconds after which the search gives up.
        should_stop: ``() -> bool``, asked between bounded chunks of work; ``True`` gives up.
    """
    from uavcore.route.fit import RouteFitError, fit_polyline

    stop = Stop(deadline, should_stop)
    inst = problem.instance
    r_max = float(problem.upper[0])
    try:
        if planar is None:
            with stop.stage("planar"):
                planar = planar_route(inst, clearance=clearance,
                                      finite_height_threats=problem.options.finite_height_threats,
                                      deadline=deadline, should_stop=should_stop)
        if planar.stopped:
            raise RouteStopped(planar.stopped_by or "should_stop", "planar", time.perf_counter() - stop.t0)
        if planar.status == "none":
            res = DecisionResult("none", "no planar route: " + planar.reason, clearance=clearance)
        else:
            res = None
            if planar.exists:
                with stop.stage("fit"):
                    try:
                        x = fit_polyline(problem, planar.route)
                    except RouteFitError:
                        x = None
                    path = None if x is None else _verified(problem, x, clearance)
                if path is not None:
                    length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
                    res = DecisionResult("exists", "the planar route fits the encoding", x, path, length,
                                         "planar-fit", 0.0, clearance)
            if res is None:
                levels = ([float(resolution)] if resolution is not None
                          else [max(2.0, r_max / k) for k in DS_LATTICE_STEPS])
                res = _layered(problem, levels, clearance, False, stop)
                if res.status == "none" and planar.status == "unknown" and _tall_threats(
                        inst, problem.options.finite_height_threats) is not None:
                    res.reason += " (routes over the finite-height threats are not searched)"
    except RouteStopped as e:
        res = _stopped_decision(e, clearance)
    res.seconds = stop.rounded()
    return res


def _node_heights(instance: Instance, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Terrain height at every lattice node (MATLAB-rounded cell, clamped to the map), ``(ny, nx)``."""
    H = np.asarray(instance.H, dtype=np.float64)
    rows, cols = H.shape
    c = np.clip(np.floor(xs + 0.5).astype(np.int64), 1, cols) - 1
    r = np.clip(np.floor(ys + 0.5).astype(np.int64), 1, rows) - 1
    return H[np.ix_(r, c)]


def _layered_search(xs: np.ndarray, ys: np.ndarray, free: np.ndarray, s: np.ndarray, g: np.ndarray, n: int,
                    r_max: float, phi_lo: float, phi_hi: float, ix: SceneIndex, hz: np.ndarray, hs: float,
                    hg: float, stop: Stop) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`uavcore.route._geom.layered_search` in bounded chunks: ``(best, par_node, par_vi, par_vj)``."""
    nn = free.size
    offs = X.layered_offsets(float(xs[1] - xs[0]), float(ys[1] - ys[0]), r_max, phi_lo, phi_hi)
    cost = np.full((n + 1, nn), np.inf)
    par_node = np.full((n + 1, nn), -3, dtype=np.int64)
    par_vi = np.zeros((n + 1, nn), dtype=np.int64)
    par_vj = np.zeros((n + 1, nn), dtype=np.int64)
    sx, sy, gx, gy = float(s[0]), float(s[1]), float(g[0]), float(g[1])
    start_ok = X.layered_first(xs, ys, free, sx, sy, r_max, phi_lo, phi_hi, *ix.args, hz, hs, cost, par_node,
                               par_vi, par_vj)
    stop.check()
    edge = np.zeros((nn, offs.shape[0]), dtype=np.uint8)  # lazily filled: 0 unknown, 1 free, 2 blocked
    st = np.array([1, 0], dtype=np.int64)
    while not X.layered_chunk(xs, ys, free, n, offs, *ix.args, hz, cost, par_node, par_vi, par_vj, edge, st,
                              WORK_CHUNK):
        stop.check()
    del edge
    st = np.zeros(1, dtype=np.int64)
    best = np.array([-1], dtype=np.int64)
    best_c = np.array([np.inf])
    while not X.layered_last(xs, ys, free, n, sx, sy, gx, gy, start_ok, *ix.args, hz, hs, hg, cost, st, best,
                             best_c, WORK_CHUNK):
        stop.check()
    return int(best[0]), par_node, par_vi, par_vj


def _layered(problem, levels: list[float], clearance: float, terrain: bool, stop: Stop) -> DecisionResult:
    """The layered lattice search of :func:`decision_route` over ``levels`` (coarse first).

    ``terrain=False`` minimises the planar length; ``terrain=True`` the length of the path flying at
    the start's height above the terrain at every waypoint (the terrain-aware seed)."""
    inst = problem.instance
    n = problem.n_waypoints
    r_max = float(problem.upper[0])
    phi_lo, phi_hi = float(problem.lower[2]), float(problem.upper[2])
    s, g = inst.start[:2].astype(np.float64), inst.goal[:2].astype(np.float64)
    with stop.stage("index"):
        ix = _discs_index(inst, clearance + SAFETY)
    for h in levels:
        xs, ys = _lattice(inst, h)
        with stop.stage("free"):
            free = ix.free_nodes(xs, ys, stop)
        if terrain:
            hz = _node_heights(inst, xs, ys)
            hs = float(_node_heights(inst, s[:1], s[1:])[0, 0])
            hg = float(_node_heights(inst, g[:1], g[1:])[0, 0])
        else:
            hz, hs, hg = np.zeros((ys.size, xs.size)), 0.0, 0.0
        with stop.stage("layered"):
            best, par_node, par_vi, par_vj = _layered_search(xs, ys, free, s, g, n, r_max, phi_lo, phi_hi, ix,
                                                             hz, hs, hg, stop)
        if best != -1:
            break
    if best == -1:
        return DecisionResult("none", f"no route of {n} steps (r <= {r_max:.4g}, compass heading in "
                              f"[{math.degrees(phi_lo):.1f}, {math.degrees(phi_hi):.1f}] deg) on the "
                              f"{'/'.join(f'{v:.3g}' for v in levels)}-cell lattice", resolution=h, clearance=clearance)
    nx = xs.shape[0]
    steps = np.zeros((n, 2))
    if best >= 0:
        pos = np.zeros((n + 1, 2))
        pos[0] = s
        u = best
        targets: list[tuple[int, int] | None] = [None] * (n + 1)
        nodes = [0] * (n + 1)
        for k in range(n, 0, -1):
            nodes[k] = u
            pu = int(par_node[k, u])
            if pu == G._STAY:
                targets[k] = None
            else:
                targets[k] = (int(par_vi[k, u]), int(par_vj[k, u]))
                u = pu
        for k in range(1, n + 1):
            v = nodes[k]
            pos[k] = (xs[v % nx], ys[v // nx])
            if targets[k] is None:
                steps[k - 1] = 0.0
            else:
                vi, vj = targets[k]
                q = np.array([xs[0] + vi * (xs[1] - xs[0]), ys[0] + vj * (ys[1] - ys[0])])
                steps[k - 1] = q - pos[k - 1]
    from uavcore.route.fit import encode_steps

    with stop.stage("verify"):
        x = encode_steps(problem, steps)
        path = _verified(problem, x, clearance)
    if path is None:  # rounding at a boundary; never observed, reported rather than hidden
        return DecisionResult("none", "the lattice route failed the exact check after encoding", resolution=h,
                              clearance=clearance)
    length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    return DecisionResult("exists", f"a route of {n} steps on the {h:.3g}-cell lattice", x, path, length,
                          "terrain" if terrain else "lattice", h, clearance)


def terrain_route(problem, clearance: float = 0.0, resolution: float | None = None, *,
                  deadline: float | None = None, should_stop: Callable[[], bool] | None = None) -> DecisionResult:
    """A threat-free route within ``problem``'s decision space that suits the terrain.

    The layered lattice search of :func:`decision_route`, with every step weighted by the length of a
    path flying at the start's height above the terrain at its waypoints (what the length term F1
    charges a path that keeps its relative altitude), instead of the planar length: the shortest planar
    route hugs threats across ridges, this one follows valleys. A warm start for the optimizer
    (:func:`uavcore.route.seed.route_seed`), not part of the oracle's answers. The lattice is
    ``resolution`` cells (default ``max(2, r_max / 8)``, then ``r_max / 16``). ``deadline`` and
    ``should_stop`` as in :func:`decision_route` (a ``"stopped"`` answer).
    """
    r_max = float(problem.upper[0])
    levels = [float(resolution)] if resolution is not None else [max(2.0, r_max / k) for k in TERRAIN_LATTICE_STEPS]
    stop = Stop(deadline, should_stop)
    try:
        stop.check()
        res = _layered(problem, levels, clearance, True, stop)
    except RouteStopped as e:
        res = _stopped_decision(e, clearance)
    res.seconds = stop.rounded()
    return res


def warm_up() -> float:
    """Run every kernel of the oracle and the seed search once on tiny scenes (compiling them, or
    loading them from Numba's cache), so that the first real request does not pay for it. Returns the
    seconds it took."""
    import time as _time

    from uavcore.model.problem import Problem

    t = _time.perf_counter()
    H = np.zeros((60, 60))
    ring = [[15 + 8 * math.cos(a), 30 + 8 * math.sin(a), 0.0, 3.0] for a in np.linspace(0, 2 * math.pi, 12,
                                                                                          endpoint=False)]
    wall = [[30.0, float(y), 0.0, 3.0] for y in range(1, 61, 4) if not 26 <= y <= 34]
    for threats in (ring, wall):
        inst = Instance(H=H, threats=np.array(threats), start=np.array([15.0, 30.0, 150.0]),
                        goal=np.array([50.0, 45.0, 150.0]), id="warm-up")
        pl = planar_route(inst)
        prob = Problem(inst, 3)
        decision_route(prob, planar=pl)
        decision_route(prob, resolution=4.0, planar=PlanarResult("unknown", ""))
        terrain_route(prob)
    return _time.perf_counter() - t
