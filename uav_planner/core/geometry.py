"""The ROS-free geometry of the node: map placement, poses, heightmap checks, threat edits.

Nothing here imports a ROS message type; :mod:`uav_planner.ros.msgs` turns messages into the
plain values these functions take, so :mod:`uav_planner.core.planner` and the tests of the rules
below run without ROS.

Conventions (REP-103/105): frame ``map``, SI units, ENU (x east, y north, z up).

**Map geometry.** :mod:`uavcore` works in map cells: ``x`` is the 1-based column and ``y``
the 1-based row of ``H[row, col]``, and a waypoint at cell coordinate ``x`` lies on the
centre of column ``x - 1``. A :class:`MapGeometry` places that grid in ``map`` like
``nav_msgs/OccupancyGrid``: ``origin`` is the map position of the outer corner of cell
``(row 0, col 0)``, rows grow with +y (north), columns with +x (east), so::

    map_x = origin_x + (x - 0.5) * resolution        x = (map_x - origin_x) / resolution + 0.5
    map_y = origin_y + (y - 0.5) * resolution        y = (map_y - origin_y) / resolution + 0.5

**Heightmaps** (``sensor_msgs/Image``, encoding ``32FC1``, metres): image row ``i`` is
``H[i]``, i.e. row 0 is the *southern* edge (as in OccupancyGrid), not the top of a picture.

**Heights** of a heightmap must lie within ``+-HEIGHT_LIMIT`` (100 km, far beyond any
terrain on Earth: -11 km to +9 km); larger finite values (``+-1.7e308``) would overflow the cost
to ``inf`` and are refused like NaN.

**Altitudes.** Poses carry absolute ENU altitudes; :mod:`uavcore` takes altitudes relative
to the terrain. A goal or start pose with ``z == 0`` (RViz's "2D Goal Pose") means "the
default altitude above the terrain".

**Threats** arrive as ``visualization_msgs/Marker`` CYLINDERs: ``pose.position`` is the
centre of the cylinder (so the base is at ``z - scale.z / 2``), ``scale.x`` the diameter and
``scale.z`` the height; markers are keyed by ``(ns, id)`` and ADD/MODIFY, DELETE and
DELETEALL edit the current set in message order, as RViz does. Each marker becomes one
:class:`ThreatEdit`; :func:`apply_threat_edits` checks and applies them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from uav_planner.core.errors import (
    FrameError,
    GoalOutsideMapError,
    InvalidMapError,
    InvalidThreatsError,
    StartOutsideMapError,
)
from uavcore.model.instance import threat_reaches_box

__all__ = [
    "COINCIDENT_M",
    "HEIGHT_LIMIT",
    "MAP_FRAME",
    "MapGeometry",
    "Threat",
    "ThreatEdit",
    "ThreatSet",
    "apply_threat_edits",
    "check_heightmap",
    "checked_position",
    "endpoint_to_cell",
    "ground_at",
    "heightmap_from_buffer",
    "is_map_frame",
    "merge_coincident",
    "path_poses",
    "threats_from_cells",
    "threats_to_cells",
]

MAP_FRAME = "map"
"""The fixed frame of every message the node reads and writes."""

_FRAMES_OK = ("", MAP_FRAME, "/" + MAP_FRAME)

HEIGHT_LIMIT = 100_000.0
"""Largest accepted ``|height|`` of a heightmap cell (m): far beyond any real terrain, small
enough that no sum or difference of heights in the cost model can overflow."""


@dataclass(frozen=True)
class MapGeometry:
    """Where a ``rows x cols`` grid of cells lies in the ``map`` frame.

    Args:
        rows: number of rows (y extent in cells).
        cols: number of columns (x extent in cells).
        resolution: metres per cell (> 0).
        origin_x: map x of the outer corner of cell (row 0, col 0).
        origin_y: map y of that corner.

    Raises:
        InvalidMapError: for a non-positive size or resolution or a non-finite origin.
    """

    rows: int
    cols: int
    resolution: float = 1.0
    origin_x: float = 0.0
    origin_y: float = 0.0

    def __post_init__(self) -> None:
        if self.rows < 2 or self.cols < 2:
            msg = f"map must be at least 2x2 cells, got {self.rows}x{self.cols}"
            raise InvalidMapError(msg)
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            msg = f"map resolution must be a positive number of metres per cell, got {self.resolution}"
            raise InvalidMapError(msg)
        if not (math.isfinite(self.origin_x) and math.isfinite(self.origin_y)):
            msg = f"map origin must be finite, got ({self.origin_x}, {self.origin_y})"
            raise InvalidMapError(msg)

    def to_cell(self, x: float, y: float) -> tuple[float, float]:
        """Map metres -> 1-based cell coordinates ``(x_cell, y_cell)``."""
        return ((x - self.origin_x) / self.resolution + 0.5, (y - self.origin_y) / self.resolution + 0.5)

    def to_map(self, xc: np.ndarray | float, yc: np.ndarray | float) -> tuple[Any, Any]:
        """1-based cell coordinates -> map metres (arrays or scalars)."""
        return (self.origin_x + (np.asarray(xc) - 0.5) * self.resolution,
                self.origin_y + (np.asarray(yc) - 0.5) * self.resolution)

    def contains_cell(self, xc: float, yc: float) -> bool:
        """True when a cell coordinate lies in ``[1, cols] x [1, rows]`` (the planner's box)."""
        return 1.0 <= xc <= self.cols and 1.0 <= yc <= self.rows

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` in map metres of the plannable box (cell centres)."""
        (x0, x1), (y0, y1) = self.to_map(np.array([1.0, self.cols]), np.array([1.0, self.rows]))
        return float(x0), float(x1), float(y0), float(y1)


@dataclass(frozen=True)
class Threat:
    """A cylindrical threat in the ``map`` frame (metres).

    Attributes:
        x, y: centre.
        z_base: absolute altitude of the cylinder's base.
        radius: radius (> 0).
        height: height above the base (> 0, ``inf`` for the faithful unbounded cylinder).
    """

    x: float
    y: float
    z_base: float
    radius: float
    height: float = math.inf


ThreatSet = dict[tuple[str, int], Threat]
"""Threats keyed by their marker ``(ns, id)``."""


# ---------------------------------------------------------------------------- poses
def is_map_frame(frame_id: str) -> bool:
    """True for the frames read as ``map``: ``map``, ``/map`` and the empty frame id."""
    return frame_id in _FRAMES_OK


def checked_position(frame_id: str, xyz: Sequence[float], what: str = "pose") -> tuple[float, float, float]:
    """A pose position checked finite and in frame ``map``.

    Args:
        frame_id: the pose's header frame. An empty ``frame_id`` means ``map`` (the only
            frame the node knows; hand-written messages often leave it empty), as does ``/map``.
        xyz: the position in metres.
        what: "start" or "goal", for messages.

    Returns:
        ``(x, y, z)`` as floats.

    Raises:
        FrameError: for any other frame.
        StartOutsideMapError / GoalOutsideMapError: for a non-finite position.
    """
    err = GoalOutsideMapError if what == "goal" else StartOutsideMapError
    if not is_map_frame(frame_id):
        msg = (f"{what} is in frame {frame_id!r}; only {MAP_FRAME!r} is supported "
               "(no tf2 available to transform it)")
        raise FrameError(msg)
    out = (float(xyz[0]), float(xyz[1]), float(xyz[2]))
    if not all(math.isfinite(v) for v in out):
        msg = f"{what} position {out} is not finite"
        raise err(msg)
    return out


def ground_at(H: np.ndarray, xc: float, yc: float) -> float:
    """The terrain under a cell coordinate (the model's MATLAB rounding, clamped to the grid)."""
    rows, cols = H.shape
    col = min(max(math.floor(xc + 0.5), 1), cols) - 1
    row = min(max(math.floor(yc + 0.5), 1), rows) - 1
    return float(H[row, col])


def endpoint_to_cell(xyz: Sequence[float], geom: MapGeometry, H: np.ndarray, default_altitude: float,
                     what: str = "goal") -> np.ndarray:
    """A map position -> ``[x_cell, y_cell, z_rel]`` for :class:`uavcore.Instance`.

    Args:
        xyz: ``(x, y, z)`` in map metres; ``z == 0`` means ``default_altitude`` above ground,
            any other ``z`` is an absolute altitude.
        geom: the map geometry.
        H: the heightmap (metres).
        default_altitude: altitude above the terrain used for ``z == 0``.
        what: "start" or "goal" (selects the error type and the message).

    Returns:
        The cell-coordinate endpoint with relative altitude.

    Raises:
        StartOutsideMapError / GoalOutsideMapError: outside the map or below the terrain.
    """
    err = GoalOutsideMapError if what == "goal" else StartOutsideMapError
    x, y, z = (float(v) for v in xyz)
    xc, yc = geom.to_cell(x, y)
    if not geom.contains_cell(xc, yc):
        x0, x1, y0, y1 = geom.extent
        msg = f"{what} ({x:.2f}, {y:.2f}) m is outside the map [{x0:.2f}, {x1:.2f}] x [{y0:.2f}, {y1:.2f}] m"
        raise err(msg)
    ground = ground_at(H, xc, yc)
    z_rel = default_altitude if z == 0.0 else z - ground
    if z_rel < 0:
        msg = f"{what} altitude {z:.2f} m is below the terrain ({ground:.2f} m) at ({x:.2f}, {y:.2f})"
        raise err(msg)
    return np.array([xc, yc, z_rel])


# ---------------------------------------------------------------------------- heightmaps
_ENCODINGS = {"32FC1": np.float32, "64FC1": np.float64}


def heightmap_from_buffer(buf: bytes, rows: int, cols: int, step: int, encoding: str, big_endian: bool,
                          max_cells: int) -> np.ndarray:
    """Decode the bytes of a one-channel float image into ``H[row, col]`` (float64, metres).

    Args:
        buf: the image data, ``step`` bytes per row; row ``i`` is ``H[i]`` (row 0 = southern edge).
        rows, cols: the image height and width.
        step: bytes per row (at least ``cols`` times the pixel size; padding is ignored).
        encoding: ``32FC1`` or ``64FC1`` (case-insensitive).
        big_endian: the byte order of the pixels.
        max_cells: the largest accepted ``rows * cols``.

    Returns:
        A new writable float64 array.

    Raises:
        InvalidMapError: unsupported encoding, inconsistent size/step/data length, fewer
            than 2x2 or more than ``max_cells`` cells, a NaN/inf value, or a height beyond
            ``+-HEIGHT_LIMIT``.
    """
    enc = encoding.strip()
    if enc.upper() not in _ENCODINGS:
        msg = f"heightmap encoding {enc!r} is not supported; use 32FC1 (float32 metres, one channel)"
        raise InvalidMapError(msg)
    dtype = np.dtype(_ENCODINGS[enc.upper()]).newbyteorder(">" if big_endian else "<")
    rows, cols = int(rows), int(cols)
    if rows < 2 or cols < 2:
        msg = f"heightmap must be at least 2x2 cells, got {rows}x{cols}"
        raise InvalidMapError(msg)
    if rows * cols > max_cells:
        msg = f"heightmap of {rows}x{cols} = {rows * cols} cells exceeds the limit max_map_cells = {max_cells}"
        raise InvalidMapError(msg)
    step = int(step)
    if step < cols * dtype.itemsize:
        msg = f"heightmap step {step} bytes is smaller than width x {dtype.itemsize} = {cols * dtype.itemsize}"
        raise InvalidMapError(msg)
    if len(buf) != step * rows:
        msg = f"heightmap data has {len(buf)} bytes, expected step x height = {step} x {rows} = {step * rows}"
        raise InvalidMapError(msg)
    raw = np.frombuffer(buf, dtype=np.uint8).reshape(rows, step)[:, : cols * dtype.itemsize]
    H = np.ascontiguousarray(raw).view(dtype).reshape(rows, cols).astype(np.float64)
    bad = ~np.isfinite(H)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        msg = f"heightmap has {int(bad.sum())} non-finite value(s) (NaN/inf), first at row {r}, col {c}"
        raise InvalidMapError(msg)
    big = np.abs(H) > HEIGHT_LIMIT
    if big.any():
        r, c = np.argwhere(big)[0]
        msg = (f"heightmap has {int(big.sum())} height(s) beyond +-{HEIGHT_LIMIT:g} m (HEIGHT_LIMIT), first "
               f"{H[r, c]:.6g} at row {r}, col {c}")
        raise InvalidMapError(msg)
    return H


def check_heightmap(H: np.ndarray) -> np.ndarray:
    """``H`` as an array, checked 2-D (what :func:`uav_planner.ros.msgs.heightmap_to_image` encodes).

    Raises:
        InvalidMapError: for any other shape.
    """
    H = np.asarray(H)
    if H.ndim != 2:
        msg = f"heightmap must be 2-D, got shape {H.shape}"
        raise InvalidMapError(msg)
    return H


# ---------------------------------------------------------------------------- threats
@dataclass(frozen=True)
class ThreatEdit:
    """One threat marker as plain data: what it does to the threat set.

    Attributes:
        index: position of the marker in its message (for error messages).
        ns, id: the marker key.
        action: ``"add"`` (ADD/MODIFY), ``"delete"``, ``"delete_all"``, or ``"unsupported"``.
        action_code: the marker's numeric action (for the message of an unsupported one).
        is_cylinder: the marker type is CYLINDER.
        type_code: the marker's numeric type (for the message of a wrong one).
        frame_id: the marker's header frame.
        x, y, z: the cylinder's centre (metres).
        diameter: ``scale.x``.
        height: ``scale.z``.
    """

    index: int
    ns: str
    id: int
    action: Literal["add", "delete", "delete_all", "unsupported"]
    action_code: int = 0
    is_cylinder: bool = True
    type_code: int = 3
    frame_id: str = ""
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    diameter: float = 0.0
    height: float = 0.0


def apply_threat_edits(current: Mapping[tuple[str, int], Threat], edits: Sequence[ThreatEdit]) -> ThreatSet:
    """The threat set after applying the edits in order (ADD/MODIFY, DELETE, DELETEALL).

    Args:
        current: the threats before the edits (never modified).
        edits: the edits, in message order.

    Returns:
        A new :data:`ThreatSet`.

    Raises:
        InvalidThreatsError: for an edit that is not a CYLINDER, has an unknown action,
            a non-map frame, a non-finite pose/scale or a non-positive diameter or height.
    """
    out: ThreatSet = dict(current)
    for e in edits:
        key = (str(e.ns), int(e.id))
        where = f"threat marker {e.index} (ns={e.ns!r}, id={e.id})"
        if e.action == "delete_all":
            out.clear()
            continue
        if e.action == "delete":
            out.pop(key, None)
            continue
        if e.action != "add":
            msg = f"{where} has unsupported action {e.action_code}"
            raise InvalidThreatsError(msg)
        if not e.is_cylinder:
            msg = f"{where} has type {e.type_code}; only CYLINDER (3) is supported"
            raise InvalidThreatsError(msg)
        if not is_map_frame(e.frame_id):
            msg = f"{where} is in frame {e.frame_id!r}; only 'map'"
            raise InvalidThreatsError(msg)
        vals = (e.x, e.y, e.z, e.diameter, e.height)
        if not all(math.isfinite(v) for v in vals):
            msg = f"{where} has a non-finite position or scale {vals}"
            raise InvalidThreatsError(msg)
        if e.diameter <= 0:
            msg = f"{where} is degenerate: diameter scale.x = {e.diameter} (the radius must be positive)"
            raise InvalidThreatsError(msg)
        if e.height <= 0:
            msg = f"{where} is degenerate: height scale.z = {e.height}"
            raise InvalidThreatsError(msg)
        out[key] = Threat(x=float(e.x), y=float(e.y), z_base=float(e.z - e.height / 2),
                          radius=float(e.diameter / 2), height=float(e.height))
    return out


def threats_from_cells(threats: np.ndarray, heights: np.ndarray, geom: MapGeometry, ns: str = "threats") -> ThreatSet:
    """An instance's ``threats[K, 4]`` (cells) and heights -> a :data:`ThreatSet` in metres."""
    out: ThreatSet = {}
    for k, ((x, y, zb, r), h) in enumerate(zip(np.asarray(threats).reshape(-1, 4), np.asarray(heights))):
        mx, my = geom.to_map(x, y)
        out[(ns, k)] = Threat(x=float(mx), y=float(my), z_base=float(zb), radius=float(r * geom.resolution),
                              height=float(h))
    return out


def threats_to_cells(threats: Mapping[tuple[str, int], Threat], geom: MapGeometry, margin_cells: float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray, list[tuple[str, int]], list[tuple[str, int]]]:
    """A :data:`ThreatSet` -> cell arrays for :class:`uavcore.Instance`.

    Every threat that can influence a path over the map is kept, wherever its centre lies
    (a centre off the map is legal): one whose disc of radius ``R + margin_cells`` (pass the
    drone size plus the danger distance, ``D + S``, in cells) comes closer than that to the
    plannable box ``[1, cols] x [1, rows]``. Only a threat that cannot matter (its whole danger
    zone lies off the map, where it costs exactly 0) is left out and returned in ``dropped``.

    Returns:
        ``(threats[K, 4], heights[K], kept_keys, dropped_keys)`` with rows
        ``[x_cell, y_cell, z_base, R_cells]``.
    """
    rows: list[list[float]] = []
    heights: list[float] = []
    kept: list[tuple[str, int]] = []
    dropped: list[tuple[str, int]] = []
    for key in sorted(threats):
        t = threats[key]
        xc, yc = geom.to_cell(t.x, t.y)
        r_cells = t.radius / geom.resolution
        if not threat_reaches_box(xc, yc, r_cells + margin_cells, (1.0, float(geom.cols), 1.0, float(geom.rows))):
            dropped.append(key)
            continue
        rows.append([xc, yc, t.z_base, t.radius / geom.resolution])
        heights.append(t.height)
        kept.append(key)
    return np.array(rows, dtype=np.float64).reshape(-1, 4), np.array(heights, dtype=np.float64), kept, dropped


# ---------------------------------------------------------------------------- paths
COINCIDENT_M = 1e-6
"""Consecutive poses closer than this (metres, 3-D) are one pose of the returned path."""


def merge_coincident(xyz: np.ndarray, tol: float = COINCIDENT_M) -> np.ndarray:
    """``xyz[N, 3]`` without its zero-length steps: a point closer than ``tol`` (3-D) to the last
    point kept is dropped, except that the last point (the goal) is always kept, in place of the
    kept point it coincides with. The first point (the start) is always kept.

    A decoded path has such steps where waypoints coincide (a step of length zero, or steps
    clipped to the same place at the map's edge or at the goal); they carry no heading, and a
    follower would read them as stops.
    """
    P = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if len(P) < 2:
        return P.copy()
    keep = [0]
    for i in range(1, len(P)):
        if float(np.linalg.norm(P[i] - P[keep[-1]])) >= tol:
            keep.append(i)
        elif i == len(P) - 1 and keep[-1] != 0:
            keep[-1] = i  # the goal stands for the waypoint(s) at its place
    if keep[-1] != len(P) - 1 and len(keep) == 1:
        keep.append(len(P) - 1)  # start and goal coincide: both stay (the planner refuses that request anyway)
    return P[keep]


def path_poses(points: np.ndarray, geom: MapGeometry) -> tuple[np.ndarray, np.ndarray]:
    """A decoded path ``[N, 3]`` (cell x, cell y, **absolute** z) -> map positions and orientations.

    Consecutive points that coincide (closer than :data:`COINCIDENT_M`) are one pose
    (:func:`merge_coincident`), so the path has no zero-length step. Each pose's orientation is the
    heading (yaw) and climb (pitch) of the segment leaving it (the last pose keeps the last
    segment's orientation).

    Returns:
        ``(xyz[N, 3], quaternions[N, 4])``, quaternions as ``(x, y, z, w)``.
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    mx, my = geom.to_map(P[:, 0], P[:, 1])
    xyz = merge_coincident(np.column_stack([mx, my, P[:, 2]]))
    n = len(xyz)
    quats = np.zeros((n, 4))
    for i in range(n):
        d = xyz[min(i + 1, n - 1)] - xyz[i] if i < n - 1 else (xyz[i] - xyz[i - 1] if n > 1 else np.zeros(3))
        yaw = math.atan2(d[1], d[0])
        pitch = -math.atan2(d[2], math.hypot(d[0], d[1]))
        cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
        quats[i] = (-sy * sp, cy * sp, sy * cp, cy * cp)
    return xyz, quats
