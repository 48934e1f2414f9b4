"""The route oracle's search in the decision space of a :class:`~uavcore.model.Problem`.

:func:`decision_route` (is there a threat-free route of ``n`` steps inside the encoding's bounds,
resolution-complete on a lattice) and :func:`terrain_route` (the terrain-aware warm start); the
planar search and the shared disc and lattice helpers are in :mod:`uavcore.route.oracle`, whose
module docstring describes both questions. :func:`warm_up` compiles every kernel of the oracle.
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
from uavcore.route.index import SceneIndex
from uavcore.route.oracle import (
    SAFETY,
    PlanarResult,
    _discs_index,
    _lattice,
    _tall_threats,
    planar_route,
    route_is_clear,
)
from uavcore.route.stop import STOPPED, WORK_CHUNK, RouteStopped, Stop

__all__ = ["DS_LATTICE_STEPS", "TERRAIN_LATTICE_STEPS", "DecisionResult", "decision_route", "terrain_route",
           "warm_up"]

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
