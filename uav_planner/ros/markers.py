"""Visualisation markers for RViz and Foxglove: the threats and the terrain in frame ``map``."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from uav_planner.core.geometry import MAP_FRAME, MapGeometry, Threat

__all__ = ["terrain_to_markers", "threats_to_markers"]


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


def threats_to_markers(threats: Mapping[tuple[str, int], Threat], display_top: float,
                       stamp: Time | None = None) -> MarkerArray:
    """A threat set as a MarkerArray (a DELETEALL, then one translucent CYLINDER per threat).

    Unbounded (``inf``) cylinders are drawn up to the absolute altitude ``display_top``.
    Feeding the result back through :func:`uav_planner.ros.msgs.apply_threat_markers` reproduces
    the set (with the unbounded heights made finite).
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
    m.points = [verts[a][b] for a, b in tri]
    m.colors = [vcols[a][b] for a, b in tri]
    return MarkerArray(markers=[m])
