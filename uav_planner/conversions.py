"""Pure conversions between ROS 2 messages and :mod:`uavcore` types (no node, no executor).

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

**Altitudes.** Poses carry absolute ENU altitudes; :mod:`uavcore` takes altitudes relative
to the terrain. A goal or start pose with ``z == 0`` (RViz's "2D Goal Pose") means "the
default altitude above the terrain".

**Threats** are ``visualization_msgs/Marker`` CYLINDERs: ``pose.position`` is the centre of
the cylinder (so the base is at ``z - scale.z / 2``), ``scale.x`` the diameter and
``scale.z`` the height; markers are keyed by ``(ns, id)`` and ADD/MODIFY, DELETE and
DELETEALL edit the current set in message order, as RViz does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from sensor_msgs.msg import Image
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from uavcore.model.instance import threat_reaches_box
from uav_planner.errors import (
    FrameError,
    GoalOutsideMapError,
    InvalidMapError,
    InvalidThreatsError,
    StartOutsideMapError,
)

__all__ = [
    "MAP_FRAME",
    "MapGeometry",
    "Threat",
    "ThreatSet",
    "pose_position",
    "endpoint_to_cell",
    "image_to_heightmap",
    "heightmap_to_image",
    "apply_threat_markers",
    "threats_from_cells",
    "threats_to_cells",
    "threats_to_markers",
    "terrain_to_markers",
    "path_to_msg",
    "path_msg_to_array",
    "diagnostics",
    "fill_message",
]

MAP_FRAME = "map"
"""The fixed frame of every message the node reads and writes."""

_FRAMES_OK = ("", MAP_FRAME, "/" + MAP_FRAME)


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
def _check_frame(header: Header, what: str) -> None:
    if header.frame_id not in _FRAMES_OK:
        msg = (f"{what} is in frame {header.frame_id!r}; only {MAP_FRAME!r} is supported "
               "(no tf2 available to transform it)")
        raise FrameError(msg)


def pose_position(msg: PoseStamped | PoseWithCovarianceStamped, what: str = "pose") -> tuple[float, float, float]:
    """The position of a stamped pose in ``map``, checked finite and in frame ``map``.

    Args:
        msg: a ``PoseStamped`` or ``PoseWithCovarianceStamped``.
        what: "start" or "goal", for messages.

    Returns:
        ``(x, y, z)`` in metres.

    An empty ``frame_id`` means ``map`` (the only frame the node knows; hand-written
    messages often leave it empty), as does ``/map``.

    Raises:
        FrameError: for any other frame.
        StartOutsideMapError / GoalOutsideMapError: for a non-finite position.
    """
    err = GoalOutsideMapError if what == "goal" else StartOutsideMapError
    _check_frame(msg.header, what)
    pose = msg.pose.pose if isinstance(msg, PoseWithCovarianceStamped) else msg.pose
    p = pose.position
    xyz = (float(p.x), float(p.y), float(p.z))
    if not all(math.isfinite(v) for v in xyz):
        msg_ = f"{what} position {xyz} is not finite"
        raise err(msg_)
    return xyz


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
    col = min(max(math.floor(xc + 0.5), 1), geom.cols) - 1
    row = min(max(math.floor(yc + 0.5), 1), geom.rows) - 1
    ground = float(H[row, col])
    z_rel = default_altitude if z == 0.0 else z - ground
    if z_rel < 0:
        msg = f"{what} altitude {z:.2f} m is below the terrain ({ground:.2f} m) at ({x:.2f}, {y:.2f})"
        raise err(msg)
    return np.array([xc, yc, z_rel])


# ---------------------------------------------------------------------------- heightmaps
_ENCODINGS = {"32FC1": np.float32, "64FC1": np.float64}


def image_to_heightmap(msg: Image, max_cells: int) -> np.ndarray:
    """Decode a ``32FC1`` (or ``64FC1``) heightmap image into ``H[row, col]`` (float64, metres).

    Args:
        msg: the image; row ``i`` is ``H[i]`` (row 0 = southern edge).
        max_cells: the largest accepted ``height * width``.

    Returns:
        A new writable float64 array.

    Raises:
        InvalidMapError: unsupported encoding, inconsistent size/step/data length, fewer
            than 2x2 or more than ``max_cells`` cells, or a NaN/inf value.
    """
    enc = msg.encoding.strip()
    if enc.upper() not in _ENCODINGS:
        msg_ = f"heightmap encoding {enc!r} is not supported; use 32FC1 (float32 metres, one channel)"
        raise InvalidMapError(msg_)
    dtype = np.dtype(_ENCODINGS[enc.upper()]).newbyteorder(">" if msg.is_bigendian else "<")
    rows, cols = int(msg.height), int(msg.width)
    if rows < 2 or cols < 2:
        msg_ = f"heightmap must be at least 2x2 cells, got {rows}x{cols}"
        raise InvalidMapError(msg_)
    if rows * cols > max_cells:
        msg_ = f"heightmap of {rows}x{cols} = {rows * cols} cells exceeds the limit max_map_cells = {max_cells}"
        raise InvalidMapError(msg_)
    step = int(msg.step)
    if step < cols * dtype.itemsize:
        msg_ = f"heightmap step {step} bytes is smaller than width x {dtype.itemsize} = {cols * dtype.itemsize}"
        raise InvalidMapError(msg_)
    data = msg.data
    buf = data.tobytes() if hasattr(data, "tobytes") else bytes(data)
    if len(buf) != step * rows:
        msg_ = f"heightmap data has {len(buf)} bytes, expected step x height = {step} x {rows} = {step * rows}"
        raise InvalidMapError(msg_)
    raw = np.frombuffer(buf, dtype=np.uint8).reshape(rows, step)[:, : cols * dtype.itemsize]
    H = np.ascontiguousarray(raw).view(dtype).reshape(rows, cols).astype(np.float64)
    bad = ~np.isfinite(H)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        msg_ = f"heightmap has {int(bad.sum())} non-finite value(s) (NaN/inf), first at row {r}, col {c}"
        raise InvalidMapError(msg_)
    return H


def heightmap_to_image(H: np.ndarray, stamp: Time | None = None, frame_id: str = MAP_FRAME) -> Image:
    """Encode ``H[row, col]`` as a little-endian ``32FC1`` image (row 0 = southern edge)."""
    H = np.asarray(H)
    if H.ndim != 2:
        msg = f"heightmap must be 2-D, got shape {H.shape}"
        raise InvalidMapError(msg)
    img = Image()
    img.header = Header(stamp=stamp or Time(), frame_id=frame_id)
    img.height, img.width = int(H.shape[0]), int(H.shape[1])
    img.encoding = "32FC1"
    img.is_bigendian = 0
    img.step = 4 * img.width
    img.data = np.ascontiguousarray(H, dtype="<f4").tobytes()
    return img


# ---------------------------------------------------------------------------- threats
def apply_threat_markers(current: Mapping[tuple[str, int], Threat], msg: MarkerArray) -> ThreatSet:
    """The threat set after applying a MarkerArray's ADD/MODIFY, DELETE and DELETEALL in order.

    The whole message is validated first; on any error ``current`` is left as it was.

    Args:
        current: the threats before the message.
        msg: the MarkerArray.

    Returns:
        A new :data:`ThreatSet`.

    Raises:
        InvalidThreatsError: for a marker that is not a CYLINDER, has an unknown action,
            a non-map frame, a non-finite pose/scale or a non-positive diameter or height.
    """
    out: ThreatSet = dict(current)
    for i, m in enumerate(msg.markers):
        key = (str(m.ns), int(m.id))
        if m.action == Marker.DELETEALL:
            out.clear()
            continue
        if m.action == Marker.DELETE:
            out.pop(key, None)
            continue
        if m.action not in (Marker.ADD, Marker.MODIFY):
            msg_ = f"threat marker {i} (ns={m.ns!r}, id={m.id}) has unsupported action {m.action}"
            raise InvalidThreatsError(msg_)
        if m.type != Marker.CYLINDER:
            msg_ = f"threat marker {i} (ns={m.ns!r}, id={m.id}) has type {m.type}; only CYLINDER (3) is supported"
            raise InvalidThreatsError(msg_)
        if m.header.frame_id not in _FRAMES_OK:
            msg_ = f"threat marker {i} (ns={m.ns!r}, id={m.id}) is in frame {m.header.frame_id!r}; only 'map'"
            raise InvalidThreatsError(msg_)
        p, s = m.pose.position, m.scale
        vals = (p.x, p.y, p.z, s.x, s.z)
        if not all(math.isfinite(v) for v in vals):
            msg_ = f"threat marker {i} (ns={m.ns!r}, id={m.id}) has a non-finite position or scale {vals}"
            raise InvalidThreatsError(msg_)
        if s.x <= 0:
            msg_ = (f"threat marker {i} (ns={m.ns!r}, id={m.id}) is degenerate: diameter scale.x = {s.x} "
                    "(the radius must be positive)")
            raise InvalidThreatsError(msg_)
        if s.z <= 0:
            msg_ = f"threat marker {i} (ns={m.ns!r}, id={m.id}) is degenerate: height scale.z = {s.z}"
            raise InvalidThreatsError(msg_)
        out[key] = Threat(x=float(p.x), y=float(p.y), z_base=float(p.z - s.z / 2), radius=float(s.x / 2),
                          height=float(s.z))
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


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


def threats_to_markers(threats: Mapping[tuple[str, int], Threat], display_top: float,
                       stamp: Time | None = None) -> MarkerArray:
    """A :data:`ThreatSet` as a MarkerArray (a DELETEALL, then one translucent CYLINDER per threat).

    Unbounded (``inf``) cylinders are drawn up to the absolute altitude ``display_top``.
    Feeding the result back through :func:`apply_threat_markers` reproduces the set (with
    the unbounded heights made finite).
    """
    stamp = stamp or Time()
    out = MarkerArray()
    clear = Marker()
    clear.header = Header(stamp=stamp, frame_id=MAP_FRAME)
    clear.action = Marker.DELETEALL
    out.markers.append(clear)
    for (ns, mid), t in sorted(threats.items()):
        h = t.height if math.isfinite(t.height) else max(display_top - t.z_base, 1.0)
        m = Marker()
        m.header = Header(stamp=stamp, frame_id=MAP_FRAME)
        m.ns, m.id, m.type, m.action = ns, int(mid), Marker.CYLINDER, Marker.ADD
        m.pose.position = Point(x=t.x, y=t.y, z=t.z_base + h / 2)
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = 2.0 * t.radius
        m.scale.z = float(h)
        m.color = _color(0.9, 0.15, 0.1, 0.45)
        out.markers.append(m)
    return out


def terrain_to_markers(H: np.ndarray, geom: MapGeometry, stamp: Time | None = None,
                       max_side: int = 120) -> MarkerArray:
    """The terrain as one TRIANGLE_LIST mesh (downsampled to at most ``max_side`` per side),
    coloured from low (green) to high (brown/white), in frame ``map``."""
    stamp = stamp or Time()
    rows, cols = H.shape
    step = max(1, math.ceil(max(rows, cols) / max_side))
    ri = np.unique(np.r_[np.arange(0, rows, step), rows - 1])
    ci = np.unique(np.r_[np.arange(0, cols, step), cols - 1])
    Z = H[np.ix_(ri, ci)]
    X, Y = geom.to_map(ci + 1.0, ri + 1.0)
    lo, hi = float(Z.min()), float(Z.max())
    span = hi - lo if hi > lo else 1.0
    m = Marker()
    m.header = Header(stamp=stamp, frame_id=MAP_FRAME)
    m.ns, m.id, m.type, m.action = "terrain", 0, Marker.TRIANGLE_LIST, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = 1.0
    m.color = _color(1, 1, 1, 1)
    # one Point/colour per grid vertex, shared by the (up to six) triangles that use it
    U = (Z - lo) / span
    verts = [[Point(x=float(X[b]), y=float(Y[a]), z=float(Z[a, b])) for b in range(len(ci))] for a in range(len(ri))]
    vcols = [[_color(0.25 + 0.6 * u, 0.55 - 0.1 * u, 0.2 + 0.5 * u * u, 1.0) for u in row] for row in U.tolist()]
    corners = ((0, 0), (0, 1), (1, 1), (0, 0), (1, 1), (1, 0))
    tri = [(a + da, b + db) for a in range(len(ri) - 1) for b in range(len(ci) - 1) for da, db in corners]
    pts = [verts[a][b] for a, b in tri]
    cols_ = [vcols[a][b] for a, b in tri]
    m.points = pts
    m.colors = cols_
    return MarkerArray(markers=[m])


# ---------------------------------------------------------------------------- paths
def path_to_msg(points: np.ndarray, geom: MapGeometry, stamp: Time | None = None,
                frame_id: str = MAP_FRAME) -> Path:
    """A decoded path ``[N, 3]`` (cell x, cell y, **absolute** z) -> ``nav_msgs/Path`` in ``map``.

    Each pose's orientation is the heading (yaw) and climb (pitch) of the segment leaving it
    (the last pose keeps the last segment's orientation).
    """
    stamp = stamp or Time()
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    mx, my = geom.to_map(P[:, 0], P[:, 1])
    xyz = np.column_stack([mx, my, P[:, 2]])
    out = Path()
    out.header = Header(stamp=stamp, frame_id=frame_id)
    n = len(xyz)
    for i in range(n):
        d = xyz[min(i + 1, n - 1)] - xyz[i] if i < n - 1 else (xyz[i] - xyz[i - 1] if n > 1 else np.zeros(3))
        yaw = math.atan2(d[1], d[0])
        pitch = -math.atan2(d[2], math.hypot(d[0], d[1]))
        cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
        ps = PoseStamped()
        ps.header = Header(stamp=stamp, frame_id=frame_id)
        ps.pose = Pose()
        ps.pose.position = Point(x=float(xyz[i, 0]), y=float(xyz[i, 1]), z=float(xyz[i, 2]))
        ps.pose.orientation.w = cy * cp
        ps.pose.orientation.x = -sy * sp
        ps.pose.orientation.y = cy * sp
        ps.pose.orientation.z = sy * cp
        out.poses.append(ps)
    return out


def path_msg_to_array(msg: Path) -> np.ndarray:
    """The positions of a ``nav_msgs/Path`` as ``[N, 3]`` map metres."""
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses],
                    dtype=np.float64).reshape(-1, 3)


# ---------------------------------------------------------------------------- diagnostics
def _kv_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    if v is None:
        return ""
    return str(v)


def diagnostics(level: int | bytes, message: str, values: Mapping[str, Any], *, name: str = "uav_planner: plan",
                hardware_id: str = "", stamp: Time | None = None) -> DiagnosticArray:
    """One ``DiagnosticStatus`` in a ``DiagnosticArray``, with ``values`` as ordered KeyValues.

    Args:
        level: ``DiagnosticStatus.OK``/``WARN``/``ERROR`` (one byte) or an int 0..3.
        message: one-line summary.
        values: key -> value (bools as ``true``/``false``, floats with full precision).
        name: the status name.
        hardware_id: e.g. the instance id.
        stamp: header stamp.
    """
    lv = level[0] if isinstance(level, (bytes, bytearray)) and len(level) == 1 else level
    if isinstance(lv, bool) or not isinstance(lv, int) or not 0 <= lv <= 3:
        msg = f"diagnostic level must be 0..3 (or DiagnosticStatus.OK/WARN/ERROR/STALE), got {level!r}"
        raise ValueError(msg)
    st = DiagnosticStatus()
    st.level = bytes([lv])
    st.name = name
    st.message = message
    st.hardware_id = hardware_id
    st.values = [KeyValue(key=str(k), value=_kv_text(v)) for k, v in values.items()]
    arr = DiagnosticArray()
    arr.header = Header(stamp=stamp or Time(), frame_id=MAP_FRAME)
    arr.status = [st]
    return arr



# ---------------------------------------------------------------------------- YAML examples
def fill_message(msg: Any, values: Mapping[str, Any]) -> Any:
    """Set the fields of a ROS message from a nested dict (the YAML of ``msg_examples/``).

    Nested messages are filled recursively and lists of dicts become sequences of the
    field's message type. Unknown keys raise ``ValueError`` naming the key and the type.

    Returns:
        ``msg`` (filled in place).
    """
    import importlib

    types = msg.get_fields_and_field_types()
    for key, value in values.items():
        if key not in types:
            msg_ = f"{type(msg).__name__} has no field {key!r} (fields: {', '.join(types)})"
            raise ValueError(msg_)
        current = getattr(msg, key)
        ftype = types[key]
        if isinstance(value, Mapping):
            fill_message(current, value)
        elif isinstance(value, list) and value and isinstance(value[0], Mapping):
            inner = ftype[ftype.index("<") + 1: ftype.rindex(">")] if "<" in ftype else ftype
            pkg, name = inner.split("/")
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            setattr(msg, key, [fill_message(cls(), v) for v in value])
        elif ftype == "octet" and isinstance(value, int):
            setattr(msg, key, bytes([value]))
        elif ftype in ("float", "double") and isinstance(value, int):
            setattr(msg, key, float(value))
        else:
            setattr(msg, key, value)
    return msg
