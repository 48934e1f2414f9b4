"""The per-scene spatial index of the threat discs, cached per scene.

A :class:`SceneIndex` holds the collision discs of a scene (centres and radii ``R + D + clearance``)
in a uniform bucket grid over the map box (:mod:`uavcore.route._index`), so that each segment,
lattice node or lattice cell is tested against the discs near it only. It is built once per scene
and kept in a small process-wide LRU cache (:func:`scene_index`) keyed on the *content* of the discs
and the map box (a SHA-256 of the arrays and the limits): a request on the same scene (another goal,
another DV) reuses it, and a scene whose threats, drone size, clearance or map change gets a new
entry (the old one ages out). An index also memoises, per lattice, the free-node mask and the
covered-cell mask once they are complete; a computation stopped half-way stores nothing.
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict

import numpy as np

from uavcore.route import _index as X
from uavcore.route.stop import WORK_CHUNK, Stop

__all__ = ["SCENE_CACHE_SIZE", "SceneIndex", "clear_scene_cache", "scene_index"]

SCENE_CACHE_SIZE = 16
"""Scene indexes kept (least recently used dropped); a scene uses up to four (two clearances, each
with and without the safety margin)."""

_MASKS_PER_SCENE = 8
_FLAT_MAX = 32  # up to this many discs: one bucket (a plain scan is as fast)
_MAX_BUCKETS_PER_SIDE = 256
_MAX_ITEMS = 20_000_000
_PAD = 1e-7  # cells; far above the rounding of coordinates, far below any lattice spacing


def _grid(rr: np.ndarray, limits: tuple[float, float, float, float]) -> np.ndarray:
    """The bucket grid of :mod:`uavcore.route._index` for discs of radii ``rr`` over ``limits``: side
    about one disc diameter (at least 1/256 of the map), coarser when the discs would fill too many
    buckets; a single bucket for a few discs."""
    xmin, xmax, ymin, ymax = limits
    w = max(xmax - xmin, 1e-9)
    h = max(ymax - ymin, 1e-9)
    cell = max(w, h) / _MAX_BUCKETS_PER_SIDE
    if rr.size > _FLAT_MAX:
        cell = max(cell, 2.0 * float(np.median(rr)))
        cell = min(cell, max(w, h))
        while True:
            items = float(np.sum((np.minimum(2.0 * rr, max(w, h)) / cell + 2.0) ** 2))
            if items <= _MAX_ITEMS or cell >= max(w, h):
                break
            cell *= 2.0
    else:
        cell = max(w, h)
    nbx = max(1, math.ceil(w / cell))
    nby = max(1, math.ceil(h / cell))
    gp = np.zeros(X.GP_LEN)
    gp[X.GP_X0], gp[X.GP_Y0], gp[X.GP_INV], gp[X.GP_CELL] = xmin, ymin, 1.0 / cell, cell
    gp[X.GP_NBX], gp[X.GP_NBY], gp[X.GP_PAD] = nbx, nby, _PAD
    return gp


def _lattice_key(xs: np.ndarray, ys: np.ndarray) -> tuple[float, ...]:
    return (float(xs[0]), float(xs[-1]), float(xs.size), float(ys[0]), float(ys[-1]), float(ys.size))


class SceneIndex:
    """The discs ``(cx, cy, rr)`` of one scene over the map box ``limits``, bucketed.

    Build with :func:`scene_index` (cached). The arrays are read-only.
    """

    def __init__(self, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                 limits: tuple[float, float, float, float], key: str) -> None:
        self.key = key
        self.limits = tuple(float(v) for v in limits)
        self.cx = np.ascontiguousarray(cx, dtype=np.float64)
        self.cy = np.ascontiguousarray(cy, dtype=np.float64)
        self.rr = np.ascontiguousarray(rr, dtype=np.float64)
        self.gp = _grid(self.rr, self.limits)
        self.bstart, self.bitems = X.build_index(self.cx, self.cy, self.rr, self.gp)
        for a in (self.cx, self.cy, self.rr, self.gp, self.bstart, self.bitems):
            a.setflags(write=False)
        self._free: OrderedDict[tuple[float, ...], np.ndarray] = OrderedDict()
        self._blocked: OrderedDict[tuple[float, ...], np.ndarray] = OrderedDict()
        self._lock = threading.Lock()

    @property
    def args(self) -> tuple[np.ndarray, ...]:
        """``(cx, cy, rr, bstart, bitems, gp)``: the kernels' disc and index arguments."""
        return self.cx, self.cy, self.rr, self.bstart, self.bitems, self.gp

    @property
    def n(self) -> int:
        """Number of discs."""
        return int(self.cx.shape[0])

    def seg_clear(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """The segment keeps a distance ``>= rr[k]`` from every centre (exact)."""
        return bool(X.seg_clear_ix(float(ax), float(ay), float(bx), float(by), *self.args, np.zeros(1, np.int64)))

    def _memo(self, store: OrderedDict, key: tuple[float, ...]) -> np.ndarray | None:
        with self._lock:
            v = store.get(key)
            if v is not None:
                store.move_to_end(key)
            return v

    def _keep(self, store: OrderedDict, key: tuple[float, ...], v: np.ndarray) -> None:
        v.setflags(write=False)
        with self._lock:
            store[key] = v
            while len(store) > _MASKS_PER_SCENE:
                store.popitem(last=False)

    def free_nodes(self, xs: np.ndarray, ys: np.ndarray, stop: Stop | None = None) -> np.ndarray:
        """``free[j, i]``: lattice node ``(xs[i], ys[j])`` is at distance ``>= rr`` from every centre
        (:func:`uavcore.route._geom.free_nodes`), memoised per lattice. Read-only."""
        key = _lattice_key(xs, ys)
        v = self._memo(self._free, key)
        if v is not None:
            return v
        free = np.ones((ys.shape[0], xs.shape[0]), dtype=np.bool_)
        k = 0
        while k < self.n:
            if stop is not None:
                stop.check()
            k = X.free_nodes_chunk(xs, ys, self.cx, self.cy, self.rr, free, k, WORK_CHUNK)
        self._keep(self._free, key, free)
        return free

    def blocked_cells(self, xs: np.ndarray, ys: np.ndarray, stop: Stop | None = None) -> np.ndarray:
        """``blocked[j, i]``: the lattice cell ``[xs[i], xs[i+1]] x [ys[j], ys[j+1]]`` is covered by the
        discs (:func:`uavcore.route._geom.blocked_cells`), memoised per lattice. Read-only."""
        key = _lattice_key(xs, ys)
        v = self._memo(self._blocked, key)
        if v is not None:
            return v
        out = np.zeros((ys.shape[0] - 1, xs.shape[0] - 1), dtype=np.bool_)
        near = np.empty(self.n, dtype=np.int64)
        stamp = np.zeros(self.n, dtype=np.int64)
        j = 0
        while j < ys.shape[0] - 1:
            if stop is not None:
                stop.check()
            j = X.blocked_cells_chunk(xs, ys, *self.args, out, near, stamp, j, WORK_CHUNK)
        self._keep(self._blocked, key, out)
        return out


_CACHE: OrderedDict[str, SceneIndex] = OrderedDict()
_CACHE_LOCK = threading.Lock()


def _digest(cx: np.ndarray, cy: np.ndarray, rr: np.ndarray, limits: tuple[float, float, float, float]) -> str:
    h = hashlib.sha256()
    for a in (cx, cy, rr):
        a = np.ascontiguousarray(a, dtype=np.float64)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    h.update(repr(tuple(float(v) for v in limits)).encode())
    return h.hexdigest()


def scene_index(cx: np.ndarray, cy: np.ndarray, rr: np.ndarray, limits: tuple[float, float, float, float],
                cache: bool = True) -> SceneIndex:
    """The :class:`SceneIndex` of these discs over the map box ``limits`` (from the cache when the
    same content was indexed before; ``cache=False`` builds a fresh one and keeps it out of the cache)."""
    key = _digest(cx, cy, rr, limits)
    if cache:
        with _CACHE_LOCK:
            ix = _CACHE.get(key)
            if ix is not None:
                _CACHE.move_to_end(key)
                return ix
    ix = SceneIndex(cx, cy, rr, limits, key)
    if cache:
        with _CACHE_LOCK:
            _CACHE[key] = ix
            while len(_CACHE) > SCENE_CACHE_SIZE:
                _CACHE.popitem(last=False)
    return ix


def clear_scene_cache() -> None:
    """Forget every cached scene index (benchmarks' cold runs, tests)."""
    with _CACHE_LOCK:
        _CACHE.clear()
