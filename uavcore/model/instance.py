"""Problem instances: terrain heightmap, cylindrical threats, start/goal and constants.

Coordinates are map cells: ``x`` is the column and ``y`` the row, both 1-based in
``[1, cols]`` and ``[1, rows]`` as in the reference MATLAB code. Altitudes ``z`` of the
start, goal and waypoints are relative to the terrain.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import threading
import weakref
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.errors import InvalidInstanceError

__all__ = ["FORMAT_VERSION", "Instance", "threat_reaches_box"]

FORMAT_VERSION = 1
"""Version of the single-file instance format written by :meth:`Instance.save`."""


def _is_immutable_f64(value: Any) -> bool:
    """An owned, read-only, C-contiguous float64 array (e.g. another instance's): safe to share."""
    return (isinstance(value, np.ndarray) and value.dtype == np.float64 and not value.flags.writeable
            and value.flags.owndata and value.flags.c_contiguous)


def _as_float_array(value: Any, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        arr = value if _is_immutable_f64(value) else np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        msg = f"{name} must be numeric, got {type(value).__name__} ({exc})"
        raise InvalidInstanceError(msg) from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "x".join("N" if s is None else str(s) for s in shape)
        msg = f"{name} must have shape ({want}), got {arr.shape}"
        raise InvalidInstanceError(msg)
    return arr


def _hash_array(h: Any, arr: np.ndarray) -> None:
    a = np.ascontiguousarray(arr, dtype=np.float64)
    h.update(str(a.shape).encode())
    h.update(a.data if a.size else b"")  # the raw bytes, without a tobytes() copy


# SHA-256 state after hashing a heightmap, per live read-only heightmap object: the two suite
# instances of a terrain share one array, so its 6.5 MB are hashed once, not twice.
_HEIGHTMAP_HASH: dict[int, tuple[weakref.ref[np.ndarray], Any]] = {}
_HEIGHTMAP_HASH_LOCK = threading.Lock()


def _heightmap_hash(H: np.ndarray) -> Any:
    """A fresh ``hashlib.sha256`` object that has consumed ``H`` (shape, then bytes)."""
    key = id(H)
    with _HEIGHTMAP_HASH_LOCK:
        entry = _HEIGHTMAP_HASH.get(key)
        if entry is not None and entry[0]() is H:
            return entry[1].copy()
    h = hashlib.sha256()
    _hash_array(h, H)
    if not H.flags.writeable:
        with _HEIGHTMAP_HASH_LOCK:
            if key not in _HEIGHTMAP_HASH:
                _HEIGHTMAP_HASH[key] = (weakref.ref(H), h.copy())
                weakref.finalize(H, _HEIGHTMAP_HASH.pop, key, None)
    return h


def threat_reaches_box(x: float, y: float, reach: float, limits: tuple[float, float, float, float]) -> bool:
    """True when the disc of radius ``reach`` around ``(x, y)`` comes closer than ``reach`` to the box.

    With ``reach = R + D + S`` this is the test of whether a threat can influence any path of
    the map: paths are clipped to ``limits = (xmin, xmax, ymin, ymax)``, and a (segment,
    threat) pair at a distance of ``R + D + S`` or more costs exactly 0. The centre itself may
    lie anywhere (off the map is legal).
    """
    xmin, xmax, ymin, ymax = limits
    dx = max(xmin - x, 0.0, x - xmax)
    dy = max(ymin - y, 0.0, y - ymax)
    return math.sqrt(dx * dx + dy * dy) < reach


@dataclass(frozen=True, eq=False)
class Instance:
    """One UAV path-planning instance.

    Args:
        H: terrain elevation, ``H[row, col]`` (metres), float64, finite, at least 2x2.
        threats: ``(K, 4)`` rows ``[x, y, z_base, R]``: centre (cells), base altitude of the
            cylinder (absolute, used for display and finite-height threats) and radius (cells).
            A centre off the map is legal (its cylinder may still reach into the map); every
            threat is kept and costed, :meth:`unreachable_threats` lists those that cannot matter.
        start: ``[x, y, z_rel]`` start point; ``z_rel`` is relative to the terrain.
        goal: ``[x, y, z_rel]`` goal point.
        threat_heights: ``(K,)`` cylinder heights above ``z_base``; ``inf`` (the default)
            is the faithful unbounded cylinder.
        zmin, zmax: altitude band relative to the terrain (faithful: 100, 200).
        drone_size: D (faithful 1).
        danger_dist: S, the width of the danger zone around each threat (faithful 10).
        j_pen: collision penalty (faithful 1e4; ``inf`` is SPSO's).
        resolution: metres per cell (1.0 for the suite); used by the ROS adapter.
        id: stable identifier, e.g. ``"uav56-v1/07"``.
        provenance: JSON-serialisable facts about how the instance was made.
    """

    H: np.ndarray
    threats: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    threat_heights: np.ndarray | None = None
    zmin: float = 100.0
    zmax: float = 200.0
    drone_size: float = 1.0
    danger_dist: float = 10.0
    j_pen: float = 1e4
    resolution: float = 1.0
    id: str = "custom"
    provenance: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        H = _as_float_array(self.H, "H (heightmap)", (None, None))
        if H.shape[0] < 2 or H.shape[1] < 2:
            msg = f"H (heightmap) must be at least 2x2, got {H.shape}"
            raise InvalidInstanceError(msg)
        bad = ~np.isfinite(H)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            msg = f"H (heightmap) has {int(bad.sum())} non-finite value(s), first at row {r}, col {c}"
            raise InvalidInstanceError(msg)
        threats = _as_float_array(
            np.empty((0, 4)) if self.threats is None or len(self.threats) == 0 else self.threats,
            "threats",
            (None, 4),
        )
        start = _as_float_array(self.start, "start", (3,))
        goal = _as_float_array(self.goal, "goal", (3,))
        k = threats.shape[0]
        heights = (
            np.full(k, np.inf) if self.threat_heights is None
            else _as_float_array(self.threat_heights, "threat_heights", (k,))
        )
        for name in ("zmin", "zmax", "drone_size", "danger_dist", "j_pen", "resolution"):
            val = getattr(self, name)
            try:
                if isinstance(val, (bool, np.bool_)):
                    raise TypeError
                fval = float(val)
            except (TypeError, ValueError):
                msg = f"{name} must be a real number, got {val!r}"
                raise InvalidInstanceError(msg) from None
            if name != "j_pen" and not math.isfinite(fval):
                msg = f"{name} must be finite, got {val}"
                raise InvalidInstanceError(msg)
            object.__setattr__(self, name, fval)
        if not (0 <= self.zmin < self.zmax):
            msg = f"altitude band must satisfy 0 <= zmin < zmax, got zmin={self.zmin}, zmax={self.zmax}"
            raise InvalidInstanceError(msg)
        if self.drone_size <= 0:
            msg = f"drone_size must be positive, got {self.drone_size}"
            raise InvalidInstanceError(msg)
        if self.danger_dist < 0:
            msg = f"danger_dist must be non-negative, got {self.danger_dist}"
            raise InvalidInstanceError(msg)
        if not (self.j_pen > 0):
            msg = f"j_pen must be positive (inf allowed), got {self.j_pen}"
            raise InvalidInstanceError(msg)
        if self.resolution <= 0:
            msg = f"resolution must be positive (metres per cell), got {self.resolution}"
            raise InvalidInstanceError(msg)

        rows, cols = H.shape
        if not np.isfinite(threats).all():
            i = int(np.argwhere(~np.isfinite(threats))[0, 0])
            msg = f"threats[{i}] has a non-finite value: {threats[i].tolist()}"
            raise InvalidInstanceError(msg)
        for i, (_tx, _ty, _tz, tr) in enumerate(threats):
            if tr <= 0:
                msg = f"threats[{i}] has a non-positive radius R={tr} (degenerate threat)"
                raise InvalidInstanceError(msg)
        if np.isnan(heights).any() or (heights <= 0).any():
            msg = "threat_heights must be positive (inf for unbounded cylinders)"
            raise InvalidInstanceError(msg)
        for name, p in (("start", start), ("goal", goal)):
            if not np.isfinite(p).all():
                msg = f"{name} must be finite, got {p.tolist()}"
                raise InvalidInstanceError(msg)
            if not (1 <= p[0] <= cols and 1 <= p[1] <= rows):
                msg = f"{name} ({p[0]}, {p[1]}) is outside the map [1, {cols}] x [1, {rows}]"
                raise InvalidInstanceError(msg)
            if p[2] < 0:
                msg = f"{name} altitude z={p[2]} is below the terrain (z is relative to the ground)"
                raise InvalidInstanceError(msg)
            # an endpoint above the top of a cylinder of finite height is not inside it (only the
            # extended finite-height model reads heights; the faithful cost charges such an endpoint's
            # segments as it charges any segment near an unbounded threat)
            c = min(max(math.floor(p[0] + 0.5), 1), cols) - 1
            r = min(max(math.floor(p[1] + 0.5), 1), rows) - 1
            z_abs = float(p[2] + H[r, c])
            for i, (tx, ty, tz, tr) in enumerate(threats):
                d = math.hypot(p[0] - tx, p[1] - ty)
                if d < tr + self.drone_size and not (math.isfinite(heights[i]) and z_abs >= tz + heights[i]):
                    msg = (f"{name} ({p[0]}, {p[1]}) lies inside threats[{i}] "
                           f"(distance {d:.3f} < R + drone_size = {tr + self.drone_size})")
                    raise InvalidInstanceError(msg)
        if math.hypot(goal[0] - start[0], goal[1] - start[1]) == 0:
            msg = "start and goal coincide in x, y"
            raise InvalidInstanceError(msg)

        for arr in (H, threats, start, goal, heights):
            arr.setflags(write=False)
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "threats", threats)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "threat_heights", heights)
        object.__setattr__(self, "_digest", None)

    # ------------------------------------------------------------------ geometry
    @property
    def rows(self) -> int:
        """Number of map rows (y extent)."""
        return int(self.H.shape[0])

    @property
    def cols(self) -> int:
        """Number of map columns (x extent)."""
        return int(self.H.shape[1])

    @property
    def n_threats(self) -> int:
        """Number of threats."""
        return int(self.threats.shape[0])

    @property
    def limits(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) in cells: (1, cols, 1, rows)."""
        return 1.0, float(self.cols), 1.0, float(self.rows)

    def unreachable_threats(self) -> list[int]:
        """Indices of the threats that cannot influence any path: their danger zone
        (``R + D + S``) does not reach the map box (see :func:`threat_reaches_box`)."""
        S = self.danger_dist
        return [i for i, (tx, ty, _zb, tr) in enumerate(self.threats.tolist())
                if not threat_reaches_box(tx, ty, tr + self.drone_size + S, self.limits)]

    def terrain_at(self, x: float, y: float) -> float:
        """Terrain elevation at a cell position with the reference's MATLAB rounding."""
        c = min(max(math.floor(x + 0.5), 1), self.cols) - 1
        r = min(max(math.floor(y + 0.5), 1), self.rows) - 1
        return float(self.H[r, c])

    def with_changes(self, **changes: Any) -> Instance:
        """A validated copy with some fields replaced (e.g. ``start=...``)."""
        return replace(self, **changes)

    # ------------------------------------------------------------------ identity
    def digest(self) -> str:
        """SHA-256 over everything that enters the cost (heightmap, threats, endpoints, constants).

        Computed once per object (instances are immutable: arrays are read-only).
        """
        cached = getattr(self, "_digest", None)
        if cached is not None:
            return cached
        h = _heightmap_hash(self.H)
        for arr in (self.threats, self.threat_heights, self.start, self.goal):
            _hash_array(h, arr)
        h.update(json.dumps(self._constants(), sort_keys=True).encode())
        out = h.hexdigest()
        object.__setattr__(self, "_digest", out)
        return out

    def _constants(self) -> dict[str, float]:
        return {
            "zmin": self.zmin, "zmax": self.zmax, "drone_size": self.drone_size,
            "danger_dist": self.danger_dist, "j_pen": self.j_pen, "resolution": self.resolution,
        }

    def metadata(self) -> dict[str, Any]:
        """JSON-serialisable description of everything but the heightmap."""
        return {
            "format_version": FORMAT_VERSION,
            "id": self.id,
            "shape": [self.rows, self.cols],
            "threats": self.threats.tolist(),
            "threat_heights": [None if math.isinf(h) else h for h in self.threat_heights.tolist()],
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            **{k: (None if math.isinf(v) else v) for k, v in self._constants().items()},
            "provenance": self.provenance,
            "digest": self.digest(),
        }

    # ------------------------------------------------------------------ I/O
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as one compressed ``.npz`` file (heightmap + JSON metadata)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, H=self.H, meta=np.frombuffer(json.dumps(self.metadata()).encode(), dtype=np.uint8))
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Instance:
        """Load a file written by :meth:`save`; the result is validated."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                H = z["H"]
                meta = json.loads(z["meta"].tobytes().decode())
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            msg = f"{path}: not a readable uavcore instance file ({type(exc).__name__}: {exc})"
            raise InvalidInstanceError(msg) from None
        if not isinstance(meta, dict):
            msg = f"{path}: instance metadata must be a JSON object, got {type(meta).__name__}"
            raise InvalidInstanceError(msg)
        try:
            return cls.from_metadata(H, meta)
        except InvalidInstanceError as exc:
            msg = f"{path}: {exc}"
            raise InvalidInstanceError(msg) from None

    @classmethod
    def from_metadata(cls, H: np.ndarray, meta: dict[str, Any]) -> Instance:
        """Build an instance from a heightmap and the dict of :meth:`metadata`.

        Raises:
            InvalidInstanceError: a field is missing or invalid, the format is newer than
                supported, or the stored ``digest`` does not match the content.
        """
        if not isinstance(meta, dict):
            msg = f"instance metadata must be a dict, got {type(meta).__name__}"
            raise InvalidInstanceError(msg)
        for key in ("start", "goal"):
            if key not in meta:
                msg = f"instance metadata lacks the required field {key!r}"
                raise InvalidInstanceError(msg)
        if not isinstance(meta.get("provenance", {}), dict):
            msg = f"provenance must be a JSON object, got {type(meta['provenance']).__name__}"
            raise InvalidInstanceError(msg)
        fv = meta.get("format_version", 1)
        if not isinstance(fv, int) or isinstance(fv, bool):
            msg = f"format_version must be an int, got {fv!r}"
            raise InvalidInstanceError(msg)
        if fv > FORMAT_VERSION:
            msg = f"instance format version {meta['format_version']} is newer than supported ({FORMAT_VERSION})"
            raise InvalidInstanceError(msg)

        heights = meta.get("threat_heights")
        try:
            threats = np.array(meta.get("threats", []), dtype=np.float64)
        except (TypeError, ValueError):
            msg = f"threats must be a list of [x, y, z_base, R] rows, got {meta.get('threats')!r:.80}"
            raise InvalidInstanceError(msg) from None
        if threats.size == 0:
            threats = threats.reshape(0, 4)
        inst = cls(
            H=H,
            threats=threats,
            start=meta["start"],
            goal=meta["goal"],
            threat_heights=None if heights is None else [math.inf if h is None else h for h in heights],
            zmin=meta.get("zmin", 100.0),
            zmax=meta.get("zmax", 200.0),
            drone_size=meta.get("drone_size", 1.0),
            danger_dist=meta.get("danger_dist", 10.0),
            j_pen=math.inf if meta.get("j_pen", 1e4) is None else meta.get("j_pen", 1e4),  # None encodes inf
            resolution=meta.get("resolution", 1.0),
            id=str(meta.get("id", "custom")),
            provenance=dict(meta.get("provenance", {})),
        )
        want = meta.get("digest")
        if want is not None and want != inst.digest():
            msg = f"instance {inst.id}: content digest mismatch (file corrupted or edited)"
            raise InvalidInstanceError(msg)
        return inst

    @classmethod
    def from_heightmap(
        cls,
        heightmap: np.ndarray | str | os.PathLike[str],
        threats: Any,
        start: Any,
        goal: Any,
        **kwargs: Any,
    ) -> Instance:
        """A custom instance from a heightmap, a threat list and start/goal.

        Args:
            heightmap: ``H[row, col]`` array, or a file: ``.npy``, ``.npz`` (array ``H``),
                ``.csv`` (comma-separated) or ``.txt`` (whitespace-separated).
            threats: ``[[x, y, z_base, R], ...]``; ``[x, y, R]`` rows get ``z_base = 0``;
                ``[]`` or ``None`` for no threats.
            start: ``[x, y, z_rel]`` (cells, cells, metres above the terrain).
            goal: ``[x, y, z_rel]``.
            **kwargs: any other :class:`Instance` field (``zmin``, ``j_pen``, ``id``, ...).

        Returns:
            The validated instance.

        Raises:
            InvalidInstanceError: unreadable file or any invalid field (named in the message).

        Example:
            >>> H = np.zeros((100, 120))
            >>> inst = Instance.from_heightmap(H, [[60, 50, 20]], [5, 5, 150], [110, 95, 150])
            >>> inst.threats.tolist()
            [[60.0, 50.0, 0.0, 20.0]]
        """
        if isinstance(heightmap, (str, os.PathLike)):
            p = Path(heightmap)
            if not p.is_file():
                msg = f"heightmap file {p} does not exist"
                raise InvalidInstanceError(msg)
            try:
                if p.suffix == ".npy":
                    H = np.load(p, allow_pickle=False)
                elif p.suffix == ".npz":
                    with np.load(p, allow_pickle=False) as z:
                        if "H" not in z:
                            msg = f"{p}: .npz heightmap must contain an array named 'H' (has {sorted(z.files)})"
                            raise InvalidInstanceError(msg)
                        H = z["H"]
                elif p.suffix in (".csv", ".txt"):
                    H = np.loadtxt(p, delimiter="," if p.suffix == ".csv" else None, ndmin=2)
                else:
                    msg = f"{p}: unsupported heightmap format {p.suffix!r} (use .npy, .npz, .csv or .txt)"
                    raise InvalidInstanceError(msg)
            except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
                if isinstance(exc, InvalidInstanceError):
                    raise
                msg = f"heightmap file {p} could not be read ({type(exc).__name__}: {exc})"
                raise InvalidInstanceError(msg) from None
            kwargs.setdefault("provenance", {"heightmap_file": str(p)})
        else:
            H = heightmap
        if threats is None or len(threats) == 0:
            t = np.empty((0, 4))
        else:
            try:
                t = np.array(threats, dtype=np.float64)
            except (TypeError, ValueError):
                msg = "threats must be a list of [x, y, z_base, R] or [x, y, R] rows of numbers"
                raise InvalidInstanceError(msg) from None
            if t.ndim == 2 and t.shape[1] == 3:
                t = np.column_stack([t[:, 0], t[:, 1], np.zeros(len(t)), t[:, 2]])
        return cls(H=H, threats=t, start=start, goal=goal, **kwargs)

    def __repr__(self) -> str:
        return (f"Instance(id={self.id!r}, map={self.rows}x{self.cols}, threats={self.n_threats}, "
                f"start={self.start.tolist()}, goal={self.goal.tolist()})")
