"""Tucker McClure's algorithmic terrain generator (MathWorks, 2012), reimplemented.

``generate_terrain.m`` grows a point cloud: ``n0 = randi(5)`` initial points, then ``n``
iterations in which every existing point gets three children at angle ``U[0, 2pi)`` and
radius ``0.75^k (1 + U[0, 1))``. A child's roughness and height are the linear
interpolation (Delaunay of the *old* points plus four zero anchors at ``(+-100, +-100)``)
plus noise scaled by ``0.5^k``. The cloud is normalised about its median (``std`` with
N - 1) and interpolated on a ``linspace(-1, 1, M)`` mesh. ``hm[i, j]``: i is the row (y).

Randomness comes from a :class:`numpy.random.Generator`; MATLAB's streams cannot be
matched, so the draw order below is ours and is part of the suite's definition:
``n0``; ``x``, ``y``, ``h``, ``r`` of the initial points; then per iteration ``theta``,
``radius``, roughness noise, height noise.

Two implementations give the same heightmap (to rounding, ~1e-12 relative):

* ``method="reference"``: the direct port, a scipy ``LinearNDInterpolator`` per
  interpolation (30-50 s for a 900 x 900 terrain).
* ``method="fast"`` (default): the *same* Qhull Delaunay triangulations, but
  point location by a Numba visibility walk that starts at each child's parent (a
  vertex of the old triangulation, so the walk is a few steps) or, for the mesh, at
  the previous node of a serpentine grid scan; barycentric interpolation in Numba.
  The final triangulation is built only from the points in a box around the mesh
  ``[-1, 1]^2``; this is exact because every triangle actually used is verified to have
  a circumcircle free of the dropped points (then it is a triangle of the full
  Delaunay triangulation), with a larger box and finally the full cloud as fallbacks.
  See ``docs/terrain.md``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from uavcore.fpmath import cos as fp_cos
from uavcore.fpmath import sin as fp_sin
from uavcore.rng import SeedLike, as_generator
from uavcore.terrain import _kernels as K

__all__ = ["MESH_BOXES", "TerrainCloud", "TerrainMethod", "generate_terrain", "grow_cloud", "mesh_cloud"]

TerrainMethod = Literal["fast", "reference"]

_log = logging.getLogger(__name__)

_ANCHORS = np.array([[-100.0, -100.0], [-100.0, 100.0], [100.0, -100.0], [100.0, 100.0]])
_N_ANCHORS = 4

#: Half-widths of the boxes tried, in order, for the final (mesh) triangulation; the
#: full cloud is the last resort. The mesh spans ``[-1, 1]^2``.
MESH_BOXES: tuple[float, ...] = (1.08, 1.3)

# relative slack of the empty-circumcircle check (conservative: a near-tie falls back)
_CIRCLE_TOL = 1e-9


@dataclass(frozen=True)
class TerrainCloud:
    """The generator's point cloud.

    Attributes:
        x: normalised x of every point (median 0, sample std 1).
        y: normalised y.
        h: heights.
        r: roughness values.
    """

    x: np.ndarray
    y: np.ndarray
    h: np.ndarray
    r: np.ndarray


def _check_method(method: str) -> None:
    if method not in ("fast", "reference"):
        msg = f"method must be 'fast' or 'reference', got {method!r}"
        raise ValueError(msg)


# ---------------------------------------------------------------------- reference path
def _interp_naive(x0: np.ndarray, y0: np.ndarray, v0: np.ndarray, xn: np.ndarray, yn: np.ndarray) -> np.ndarray:
    """MATLAB ``TriScatteredInterp(..., 'linear')`` with the four zero anchors."""
    from scipy.interpolate import LinearNDInterpolator  # here: scipy.interpolate takes 0.3-0.5 s to import

    pts = np.vstack([_ANCHORS, np.column_stack([x0, y0])])
    vals = np.concatenate([np.zeros(4), v0])
    return LinearNDInterpolator(pts, vals)(xn, yn)


# ---------------------------------------------------------------------- fast path
@dataclass(frozen=True)
class _Tri:
    """A Qhull Delaunay triangulation of anchors + points, as flat arrays for the kernels."""

    tri: Any  # scipy.spatial.Delaunay
    px: np.ndarray
    py: np.ndarray
    simplices: np.ndarray
    neighbors: np.ndarray

    @classmethod
    def build(cls, x: np.ndarray, y: np.ndarray) -> _Tri:
        # Same input (anchors first) and options as LinearNDInterpolator: same triangulation.
        from scipy.spatial import Delaunay  # here: terrains are generated once, then read from the cache

        pts = np.vstack([_ANCHORS, np.column_stack([x, y])])
        tri = Delaunay(pts)
        return cls(tri=tri, px=np.ascontiguousarray(pts[:, 0]), py=np.ascontiguousarray(pts[:, 1]),
                   simplices=np.ascontiguousarray(tri.simplices), neighbors=np.ascontiguousarray(tri.neighbors))

    def locate(self, qx: np.ndarray, qy: np.ndarray, start: np.ndarray, chain: bool) -> tuple[np.ndarray, np.ndarray]:
        """Triangle index and barycentric coordinates of each query (walk, scipy fallback)."""
        nt = self.simplices.shape[0]
        idx, bary = K.locate(self.px, self.py, self.simplices, self.neighbors, qx, qy,
                             np.asarray(start, dtype=np.int64), chain, max(1000, nt))
        bad = np.flatnonzero(idx < 0)
        if bad.size:  # walk failed (rounding) or query outside the hull: ask Qhull
            found = self.tri.find_simplex(np.column_stack([qx[bad], qy[bad]])).astype(np.int64)
            idx[bad] = found
            ok = bad[found >= 0]
            if ok.size:
                bary[ok] = K.barycentric(self.px, self.py, self.simplices, idx[ok], qx[ok], qy[ok])
        return idx, bary

    def interpolate(self, values: np.ndarray, idx: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """Linear interpolation of per-point ``values`` (anchors get 0)."""
        v = np.concatenate([np.zeros(_N_ANCHORS), values])
        return K.interpolate(v, self.simplices, idx, bary)


def _grow_fast(x: np.ndarray, y: np.ndarray, cnt: int, xn: np.ndarray, yn: np.ndarray,
               parents: np.ndarray) -> tuple[_Tri, np.ndarray, np.ndarray]:
    t = _Tri.build(x[:cnt], y[:cnt])
    start = t.tri.vertex_to_simplex[parents + _N_ANCHORS]
    idx, bary = t.locate(xn, yn, start, chain=False)
    return t, idx, bary


def grow_cloud(n: int, h0: float, r0: float, rr: float, rng: SeedLike = None,
               method: TerrainMethod = "fast") -> TerrainCloud:
    """Grow the normalised point cloud of ``generate_terrain(n, ., h0, r0, rr)``.

    Args:
        n: iterations (>= 0); the cloud has ``n0 * 4^n`` points, ``n0 = randi(5)``.
        h0: initial elevation.
        r0: initial roughness.
        rr: roughness of roughness.
        rng: seed or Generator.
        method: ``"fast"`` or ``"reference"`` (same result to rounding).

    Returns:
        The normalised cloud.

    Raises:
        ValueError: ``n < 0`` or unknown ``method``.
    """
    if n < 0:
        msg = f"n (iterations) must be >= 0, got {n}"
        raise ValueError(msg)
    _check_method(method)
    g = as_generator(rng)
    n0 = int(g.integers(1, 6))  # randi(5)
    m = 3
    nf = n0 * (m + 1) ** n
    x = np.zeros(nf)
    y = np.zeros(nf)
    h = np.zeros(nf)
    r = np.zeros(nf)
    x[:n0] = g.standard_normal(n0)
    y[:n0] = g.standard_normal(n0)
    h[:n0] = r0 * g.standard_normal(n0) + h0
    r[:n0] = rr * g.standard_normal(n0) + r0
    cnt = n0
    for k in range(1, n + 1):
        dxy = 0.75**k
        dh = 0.5**k
        n_new = m * cnt
        parents = np.repeat(np.arange(cnt), m)
        new = slice(cnt, cnt + n_new)
        theta = 2 * np.pi * g.random(n_new)
        radius = dxy * (g.random(n_new) + 1)
        x[new] = x[parents] + radius * fp_cos(theta)
        y[new] = y[parents] + radius * fp_sin(theta)
        xn, yn = x[new], y[new]
        if method == "reference":
            xo, yo = x[:cnt], y[:cnt]
            r[new] = _interp_naive(xo, yo, r[:cnt], xn, yn) + (dh * rr) * g.standard_normal(n_new)
            h[new] = (_interp_naive(xo, yo, h[:cnt], xn, yn)
                      + (dh / dxy) * radius * r[new] * g.standard_normal(n_new))
        else:
            t, idx, bary = _grow_fast(x, y, cnt, xn, yn, parents)
            r[new] = t.interpolate(r[:cnt], idx, bary) + (dh * rr) * g.standard_normal(n_new)
            h[new] = t.interpolate(h[:cnt], idx, bary) + (dh / dxy) * radius * r[new] * g.standard_normal(n_new)
        cnt += n_new
    x = (x - np.median(x)) / np.std(x, ddof=1)
    y = (y - np.median(y)) / np.std(y, ddof=1)
    return TerrainCloud(x=x, y=y, h=h, r=r)


def _circumcircles(px: np.ndarray, py: np.ndarray, simp: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres and radii of the circumcircles of triangles ``simp[T, 3]``."""
    ax, ay = px[simp[:, 0]], py[simp[:, 0]]
    bx, by = px[simp[:, 1]] - ax, py[simp[:, 1]] - ay
    cx, cy = px[simp[:, 2]] - ax, py[simp[:, 2]] - ay
    d = 2.0 * (bx * cy - by * cx)
    b2 = bx * bx + by * by
    c2 = cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    return ax + ux, ay + uy, np.hypot(ux, uy)


def _verified(t: _Tri, idx: np.ndarray, box: float, dropped: np.ndarray) -> bool:
    """Whether every used triangle of the box triangulation is Delaunay in the full cloud.

    A triangle whose open circumdisk holds no point of the full cloud is a triangle of the
    full Delaunay triangulation (general position), so a query in it interpolates the same
    three values. Kept points are empty by construction; dropped points all lie outside
    ``[-box, box]^2``, so only circles that reach outside the box are checked against them.
    """
    if (idx < 0).any() or t.tri.coplanar.size:
        return False
    used = np.unique(idx)
    cx, cy, rad = _circumcircles(t.px, t.py, t.simplices[used])
    reach = rad * (1 + _CIRCLE_TOL) + 1e-12
    out = (cx - reach <= -box) | (cx + reach >= box) | (cy - reach <= -box) | (cy + reach >= box)
    if not out.any() or dropped.shape[0] == 0:
        return True
    from scipy.spatial import cKDTree

    d, _ = cKDTree(dropped).query(np.column_stack([cx[out], cy[out]]), k=1)
    return bool(np.all(d > reach[out]))


def _mesh_fast(cloud: TerrainCloud, mesh_size: int, boxes: tuple[float, ...]) -> np.ndarray:
    lin = np.linspace(-1.0, 1.0, mesh_size)
    qx, qy, flat = K.serpentine_grid(lin)
    start = np.zeros(1, dtype=np.int64)
    for box in (*boxes, None):
        if box is None:
            keep = np.ones(cloud.x.shape[0], dtype=bool)
        else:
            keep = (np.abs(cloud.x) < box) & (np.abs(cloud.y) < box)
            if keep.all():
                continue  # same as the full cloud, done last
        t = _Tri.build(cloud.x[keep], cloud.y[keep])
        idx, bary = t.locate(qx, qy, start, chain=True)
        if box is not None:
            dropped = np.column_stack([cloud.x[~keep], cloud.y[~keep]])
            if not _verified(t, idx, box, dropped):
                _log.debug("mesh: box %.2f (%d of %d points) not verified, trying the next", box,
                           int(keep.sum()), keep.size)
                continue
        out = np.empty(mesh_size * mesh_size)
        out[flat] = t.interpolate(cloud.h[keep], idx, bary)
        return out.reshape(mesh_size, mesh_size)
    raise AssertionError("unreachable: the full cloud is always accepted")  # pragma: no cover


def mesh_cloud(cloud: TerrainCloud, mesh_size: int, method: TerrainMethod = "fast",
               boxes: tuple[float, ...] = MESH_BOXES) -> np.ndarray:
    """Interpolate the cloud's heights on ``meshgrid(linspace(-1, 1, mesh_size))``.

    Args:
        cloud: a normalised cloud from :func:`grow_cloud`.
        mesh_size: M, the output is ``M x M`` (row = y).
        method: ``"fast"`` or ``"reference"``.
        boxes: (fast only) half-widths of the restricted triangulations to try before the
            full cloud; ``()`` always triangulates the full cloud. The result does not
            depend on it (every restricted result is verified exact).

    Returns:
        The ``M x M`` float64 heightmap.
    """
    _check_method(method)
    if mesh_size < 2:
        msg = f"mesh_size must be >= 2, got {mesh_size}"
        raise ValueError(msg)
    if method == "reference":
        lin = np.linspace(-1.0, 1.0, mesh_size)
        xm, ym = np.meshgrid(lin, lin)
        return _interp_naive(cloud.x, cloud.y, cloud.h, xm.ravel(), ym.ravel()).reshape(mesh_size, mesh_size)
    if any(not (b > 1.0) for b in boxes):
        msg = f"boxes must all be > 1 (the mesh spans [-1, 1]), got {boxes}"
        raise ValueError(msg)
    return _mesh_fast(cloud, mesh_size, tuple(boxes))


def generate_terrain(n: int = 8, mesh_size: int = 900, h0: float = 130.0, r0: float = 100.0,
                     rr: float = 300.0, rng: SeedLike = None, method: TerrainMethod = "fast") -> np.ndarray:
    """A ``mesh_size x mesh_size`` heightmap (float64) from McClure's algorithm.

    Args:
        n: iterations (the suite uses 8).
        mesh_size: output mesh size M (the suite uses 900).
        h0: initial elevation (the suite uses 130).
        r0: initial roughness.
        rr: roughness of roughness.
        rng: seed or Generator.
        method: ``"fast"`` (default) or ``"reference"`` (the naive scipy port; slow).

    Returns:
        ``H[row, col]``, row = y, of shape ``(mesh_size, mesh_size)``.

    Raises:
        ValueError: bad ``n``, ``mesh_size`` or ``method``.

    Example:
        >>> H = generate_terrain(n=4, mesh_size=64, rng=1)
        >>> H.shape
        (64, 64)
    """
    _check_method(method)
    if mesh_size < 2:
        msg = f"mesh_size must be >= 2, got {mesh_size}"
        raise ValueError(msg)
    return mesh_cloud(grow_cloud(n, h0, r0, rr, rng, method=method), mesh_size, method=method)
