"""ROS 2 messages <-> the plain data of :mod:`uav_planner.core.geometry` (no node, no executor).

Each function here only reads or writes message fields; the rules (frames, ranges,
heightmap checks, threat edits) live in :mod:`uav_planner.core.geometry`, which imports no ROS
type. The conventions (frame ``map``, ENU, heightmap rows, threat cylinders) are described
there.
"""

from __future__ import annotations

import functools
import importlib
import struct
from collections.abc import Mapping
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from sensor_msgs.msg import Image
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

from uav_planner.core.errors import InvalidMapError
from uav_planner.core.geometry import (
    MAP_FRAME,
    MapGeometry,
    Threat,
    ThreatEdit,
    ThreatSet,
    apply_threat_edits,
    check_heightmap,
    checked_position,
    heightmap_from_buffer,
    is_map_frame,
    path_poses,
)

__all__ = [
    "apply_threat_markers",
    "fill_message",
    "heightmap_to_image",
    "image_to_heightmap",
    "marker_edits",
    "markers_from_wire",
    "path_msg_to_array",
    "path_to_msg",
    "pose_position",
    "wire_frame",
]


# ---------------------------------------------------------------------------- frames on the wire
def wire_frame(raw: bytes) -> str | None:
    """The ``header.frame_id`` bytes of a serialized (CDR) message whose first field is a
    ``std_msgs/Header`` (``PoseStamped``, ``PoseWithCovarianceStamped``, ``Image``), decoded as
    sent - with any NUL in it.

    The C layer that turns a message into Python cuts a string at its first NUL, so a frame
    ``"map\x00x"`` would read as ``"map"``; the node reads the bytes on the wire instead.

    Returns:
        The frame as sent, or ``None`` when ``raw`` is too short or not CDR.
    """
    if len(raw) < 16 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    little = raw[1] == 1
    (n,) = struct.unpack_from("<I" if little else ">I", raw, 12)  # after the 4-byte encapsulation and the stamp
    if n == 0 or 16 + n > len(raw):
        return None
    return raw[16:16 + n - 1].decode("utf-8", errors="replace")  # the CDR string ends with one NUL


# ---------------------------------------------------------------------------- poses
def pose_position(msg: PoseStamped | PoseWithCovarianceStamped, what: str = "pose",
                  frame: str | None = None) -> tuple[float, float, float]:
    """The position of a stamped pose in ``map``, checked finite and in frame ``map``.

    Args:
        msg: a ``PoseStamped`` or ``PoseWithCovarianceStamped``.
        what: "start" or "goal", for messages.
        frame: the frame as sent (:func:`wire_frame`), when the message was read from the wire;
            ``None``: ``msg.header.frame_id``.

    Returns:
        ``(x, y, z)`` in metres.

    Raises:
        FrameError: for a frame other than ``map`` (``""`` and ``/map`` mean ``map``).
        StartOutsideMapError / GoalOutsideMapError: for a non-finite position.
    """
    pose = msg.pose.pose if isinstance(msg, PoseWithCovarianceStamped) else msg.pose
    p = pose.position
    return checked_position(msg.header.frame_id if frame is None else frame, (p.x, p.y, p.z), what)


# ---------------------------------------------------------------------------- heightmaps
def image_to_heightmap(msg: Image, max_cells: int, frame: str | None = None) -> np.ndarray:
    """Decode a ``32FC1`` (or ``64FC1``) heightmap image into ``H[row, col]`` (float64, metres).

    Args:
        msg: the image; row ``i`` is ``H[i]`` (row 0 = southern edge).
        max_cells: the largest accepted ``height * width``.
        frame: the frame as sent (:func:`wire_frame`); ``None``: ``msg.header.frame_id``.

    Returns:
        A new writable float64 array.

    Raises:
        InvalidMapError: a frame other than ``map`` (``""`` and ``/map`` mean ``map``), or see
            :func:`uav_planner.core.geometry.heightmap_from_buffer`.
    """
    frame = msg.header.frame_id if frame is None else frame
    if not is_map_frame(frame):
        msg_ = f"heightmap is in frame {frame!r}; only {MAP_FRAME!r} (its placement is set by heightmap_origin_x/y)"
        raise InvalidMapError(msg_)
    data = msg.data
    buf = data.tobytes() if hasattr(data, "tobytes") else bytes(data)
    return heightmap_from_buffer(buf, int(msg.height), int(msg.width), int(msg.step), msg.encoding,
                                 bool(msg.is_bigendian), max_cells)


def heightmap_to_image(H: np.ndarray, stamp: Time | None = None, frame_id: str = MAP_FRAME) -> Image:
    """Encode ``H[row, col]`` as a little-endian ``32FC1`` image (row 0 = southern edge)."""
    H = check_heightmap(H)
    img = Image()
    img.header = Header(stamp=stamp or Time(), frame_id=frame_id)
    img.height, img.width = int(H.shape[0]), int(H.shape[1])
    img.encoding = "32FC1"
    img.is_bigendian = 0
    img.step = 4 * img.width
    img.data = np.ascontiguousarray(H, dtype="<f4").tobytes()
    return img


# ---------------------------------------------------------------------------- threats
_ACTIONS = {Marker.ADD: "add", Marker.MODIFY: "add", Marker.DELETE: "delete", Marker.DELETEALL: "delete_all"}


def marker_edits(msg: Any) -> list[ThreatEdit]:
    """The markers of a MarkerArray (rclpy's, or :func:`markers_from_wire`'s) as
    :class:`~uav_planner.core.geometry.ThreatEdit` s, in order."""
    out: list[ThreatEdit] = []
    for i, m in enumerate(msg.markers):
        p, s = m.pose.position, m.scale
        out.append(ThreatEdit(index=i, ns=str(m.ns), id=int(m.id), action=_ACTIONS.get(m.action, "unsupported"),
                              action_code=int(m.action), is_cylinder=m.type == Marker.CYLINDER,
                              type_code=int(m.type), frame_id=m.header.frame_id, x=p.x, y=p.y, z=p.z,
                              diameter=s.x, height=s.z))
    return out


@functools.lru_cache(maxsize=1)
def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def markers_from_wire(raw: bytes) -> Any:
    """A serialized (CDR) ``visualization_msgs/MarkerArray`` read with its strings as sent: a
    marker's frame ``"map\x00x"`` stays so (the C layer that turns a message into Python would cut
    it at the NUL). Read by rosbags' CDR reader, also faster than rclpy's conversion (10 000
    markers: 0.5 s against 0.9 s); the result has the message's fields, as
    :func:`marker_edits` reads them.

    Raises:
        Exception: ``raw`` is not a serialized MarkerArray (the caller rejects the message).
    """
    return _typestore().deserialize_cdr(bytes(raw), "visualization_msgs/msg/MarkerArray")


def apply_threat_markers(current: Mapping[tuple[str, int], Threat], msg: Any) -> ThreatSet:
    """The threat set after applying a MarkerArray's ADD/MODIFY, DELETE and DELETEALL in order.

    The whole message is validated first; on any error ``current`` is left as it was.

    Raises:
        InvalidThreatsError: see :func:`uav_planner.core.geometry.apply_threat_edits`.
    """
    return apply_threat_edits(current, marker_edits(msg))


# ---------------------------------------------------------------------------- paths
def path_to_msg(points: np.ndarray, geom: MapGeometry, stamp: Time | None = None,
                frame_id: str = MAP_FRAME) -> Path:
    """A decoded path ``[N, 3]`` (cell x, cell y, **absolute** z) -> ``nav_msgs/Path`` in ``map``.

    Orientations as in :func:`uav_planner.core.geometry.path_poses` (heading and climb of the
    segment leaving each pose).
    """
    stamp = stamp or Time()
    xyz, quats = path_poses(points, geom)
    out = Path()
    out.header = Header(stamp=stamp, frame_id=frame_id)
    for (x, y, z), (qx, qy, qz, qw) in zip(xyz.tolist(), quats.tolist()):
        ps = PoseStamped()
        ps.header = Header(stamp=stamp, frame_id=frame_id)
        ps.pose = Pose()
        ps.pose.position = Point(x=x, y=y, z=z)
        ps.pose.orientation.w = qw
        ps.pose.orientation.x = qx
        ps.pose.orientation.y = qy
        ps.pose.orientation.z = qz
        out.poses.append(ps)
    return out


def path_msg_to_array(msg: Path) -> np.ndarray:
    """The positions of a ``nav_msgs/Path`` as ``[N, 3]`` map metres."""
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses],
                    dtype=np.float64).reshape(-1, 3)


# ---------------------------------------------------------------------------- YAML examples
def fill_message(msg: Any, values: Mapping[str, Any]) -> Any:
    """Set the fields of a ROS message from a nested dict (the YAML of ``msg_examples/``).

    Nested messages are filled recursively and lists of dicts become sequences of the
    field's message type. Unknown keys raise ``ValueError`` naming the key and the type.

    Returns:
        ``msg`` (filled in place).
    """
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
