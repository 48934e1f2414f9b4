"""An independent check of a published path, written apart from the cost kernels (plain numpy,
nothing of ``uavcore``): the path is sampled densely and every sample is compared with every
threat cylinder and, when asked, the terrain.

Conventions are the node's (docs/node.md): map metres, ENU, threats as vertical cylinders of
radius ``R`` (a collision is a horizontal distance below ``R + drone_size``; a finite cylinder
only counts below its top), the terrain ``H[row, col]`` placed like an OccupancyGrid (cell
``(r, c)`` covers ``[origin + c * res, origin + (c + 1) * res)`` in x, rows in y).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Cylinder = tuple[float, float, float, float, float]
"""``(x, y, z_base, radius, height)`` in map metres (``height = inf``: unbounded)."""


@dataclass
class Check:
    """What the dense sampling found."""

    samples: int
    threat_hits: int
    min_threat_margin: float  # smallest horizontal distance minus (R + drone_size) over samples below a top
    terrain_hits: int
    min_clearance: float  # smallest sample altitude minus the terrain under it (inf without a terrain)

    @property
    def collision_free(self) -> bool:
        return self.threat_hits == 0 and self.terrain_hits == 0


def samples(points: np.ndarray, step: float) -> np.ndarray:
    """Points along the polyline ``points[N, 3]`` at most ``step`` apart (the vertices included)."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    out = [P[:1]]
    for a, b in zip(P[:-1], P[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b[:2] - a[:2]) / step)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.vstack(out)


def check_path(points: np.ndarray, threats: Sequence[Cylinder] = (), *, drone_size: float = 1.0,
               terrain: np.ndarray | None = None, resolution: float = 1.0, origin: tuple[float, float] = (0.0, 0.0),
               clearance: float = 0.0, step: float | None = None) -> Check:
    """Sample the path (at most ``step`` m apart, default a quarter cell) against the threats and,
    with ``terrain``, the ground under every sample plus ``clearance``."""
    step = step if step is not None else resolution / 4.0
    S = samples(points, step)
    hits, margin = 0, np.inf
    for x, y, zb, r, h in threats:
        d = np.hypot(S[:, 0] - x, S[:, 1] - y) - (r + drone_size)
        below = S[:, 2] < zb + h if np.isfinite(h) else np.ones(len(S), bool)
        if below.any():
            margin = min(margin, float(d[below].min()))
        hits += int(((d < 0) & below).sum())
    t_hits, clear = 0, np.inf
    if terrain is not None:
        H = np.asarray(terrain, dtype=float)
        col = np.clip(np.floor((S[:, 0] - origin[0]) / resolution).astype(int), 0, H.shape[1] - 1)
        row = np.clip(np.floor((S[:, 1] - origin[1]) / resolution).astype(int), 0, H.shape[0] - 1)
        above = S[:, 2] - H[row, col]
        clear = float(above.min())
        t_hits = int((above < clearance).sum())
    return Check(len(S), hits, margin, t_hits, clear)


def instance_cylinders(inst) -> list[Cylinder]:  # noqa: ANN001 - a uavcore.Instance (its data only)
    """The threats of an instance placed at origin (0, 0) as map-metre cylinders (cells -> metres)."""
    res = float(inst.resolution)
    return [((float(x) - 0.5) * res, (float(y) - 0.5) * res, float(zb), float(r) * res, float(h))
            for (x, y, zb, r), h in zip(np.asarray(inst.threats).reshape(-1, 4), np.asarray(inst.threat_heights))]
