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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import LinearNDInterpolator

from uavcore.rng import SeedLike, as_generator

__all__ = ["TerrainCloud", "grow_cloud", "generate_terrain", "mesh_cloud"]

_ANCHORS = np.array([[-100.0, -100.0], [-100.0, 100.0], [100.0, -100.0], [100.0, 100.0]])


@dataclass(frozen=True)
class TerrainCloud:
    """The generator's point cloud (normalised x, y; heights h; roughness r)."""

    x: np.ndarray
    y: np.ndarray
    h: np.ndarray
    r: np.ndarray


def _interp_naive(x0: np.ndarray, y0: np.ndarray, v0: np.ndarray, xn: np.ndarray, yn: np.ndarray) -> np.ndarray:
    """MATLAB ``TriScatteredInterp(..., 'linear')`` with the four zero anchors."""
    pts = np.vstack([_ANCHORS, np.column_stack([x0, y0])])
    vals = np.concatenate([np.zeros(4), v0])
    return LinearNDInterpolator(pts, vals)(xn, yn)


def grow_cloud(n: int, h0: float, r0: float, rr: float, rng: SeedLike = None) -> TerrainCloud:
    """Grow the normalised point cloud of ``generate_terrain(n, ., h0, r0, rr)``."""
    if n < 0:
        msg = f"n (iterations) must be >= 0, got {n}"
        raise ValueError(msg)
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
        x[new] = x[parents] + radius * np.cos(theta)
        y[new] = y[parents] + radius * np.sin(theta)
        xo, yo = x[:cnt], y[:cnt]
        r[new] = _interp_naive(xo, yo, r[:cnt], x[new], y[new]) + (dh * rr) * g.standard_normal(n_new)
        h[new] = _interp_naive(xo, yo, h[:cnt], x[new], y[new]) + (dh / dxy) * radius * r[new] * g.standard_normal(n_new)
        cnt += n_new
    x = (x - np.median(x)) / np.std(x, ddof=1)
    y = (y - np.median(y)) / np.std(y, ddof=1)
    return TerrainCloud(x=x, y=y, h=h, r=r)


def mesh_cloud(cloud: TerrainCloud, mesh_size: int) -> np.ndarray:
    """Interpolate the cloud's heights on ``meshgrid(linspace(-1, 1, mesh_size))``."""
    lin = np.linspace(-1.0, 1.0, mesh_size)
    xm, ym = np.meshgrid(lin, lin)
    return _interp_naive(cloud.x, cloud.y, cloud.h, xm.ravel(), ym.ravel()).reshape(mesh_size, mesh_size)


def generate_terrain(n: int = 8, mesh_size: int = 900, h0: float = 130.0, r0: float = 100.0,
                     rr: float = 300.0, rng: SeedLike = None) -> np.ndarray:
    """A ``mesh_size x mesh_size`` heightmap (float64) from McClure's algorithm.

    Args:
        n: iterations (the suite uses 8).
        mesh_size: output mesh size M (the suite uses 900).
        h0: initial elevation (the suite uses 130).
        r0: initial roughness.
        rr: roughness of roughness.
        rng: seed or Generator.
    """
    if mesh_size < 2:
        msg = f"mesh_size must be >= 2, got {mesh_size}"
        raise ValueError(msg)
    return mesh_cloud(grow_cloud(n, h0, r0, rr, rng), mesh_size)
