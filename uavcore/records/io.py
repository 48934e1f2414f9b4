"""Write and read run records: :class:`RecordWriter` and :func:`read_runs`."""

from __future__ import annotations

import json
import os
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from uavcore.records import rosmsg
from uavcore.records.bag import BagWriter, iter_messages
from uavcore.records.record import (
    FORMAT,
    TOPIC_COST,
    TOPIC_PATH,
    TOPIC_RUN,
    TYPE_COST,
    TYPE_PATH,
    TYPE_RUN,
    RunRecord,
)

__all__ = [
    "MCAP_MAGIC",
    "NotARecordError",
    "RecordWriter",
    "decode_path",
    "is_mcap",
    "iter_runs",
    "path_message",
    "read_runs",
    "record_file_metadata",
    "record_files",
    "seal_truncated",
]


def _next_file(folder: Path) -> Path:
    """``folder/<folder name>_<k>.mcap`` with the next free k (rosbag2's naming)."""
    used = [int(m.group(1)) for p in folder.glob("*.mcap") if (m := re.search(r"_(\d+)\.mcap$", p.name))]
    k = max(used, default=-1) + 1
    while True:
        p = folder / f"{folder.name}_{k}.mcap"
        if not p.exists():
            return p
        k += 1


def _stamp(ns: int) -> Any:
    T = rosmsg.typestore().types
    return T["builtin_interfaces/msg/Time"](sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def path_message(run: RunRecord, stamp_ns: int) -> Any:
    """The ``nav_msgs/Path`` of ``run``'s best path (frame ``map``, poses heading along the path)."""
    import math

    T = rosmsg.typestore().types
    header = T["std_msgs/msg/Header"](stamp=_stamp(stamp_ns), frame_id="map")
    P = run.map_path()
    poses = []
    for i, (x, y, z) in enumerate(P):
        j = i + 1 if i + 1 < len(P) else i
        k = i if i + 1 < len(P) else max(i - 1, 0)
        yaw = math.atan2(P[j, 1] - P[k, 1], P[j, 0] - P[k, 0]) if len(P) > 1 else 0.0
        q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z)),
                                           orientation=q)
        poses.append(T["geometry_msgs/msg/PoseStamped"](header=header, pose=pose))
    return T["nav_msgs/msg/Path"](header=header, poses=poses)


def decode_path(msg: Any) -> list[tuple[float, float, float]]:
    """``(x, y, z)`` of the poses of a decoded ``nav_msgs/Path`` (any decoder's objects)."""
    return [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses]


def _cost_message(run: RunRecord, stamp_ns: int) -> Any:
    T = rosmsg.typestore().types
    header = T["std_msgs/msg/Header"](stamp=_stamp(stamp_ns), frame_id="map")
    level = 0 if run.ok and run.feasible else (1 if run.ok else 2)
    message = ("feasible path" if run.feasible else "best path crosses a threat") if run.ok else (run.error or "failed")
    status = T["diagnostic_msgs/msg/DiagnosticStatus"](
        level=level, name=f"uavcore/{run.source}", message=message,
        hardware_id=run.run_id,
        values=[T["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in run.summary_keyvalues()])
    return T["diagnostic_msgs/msg/DiagnosticArray"](header=header, status=[status])


class RecordWriter:
    """Append run records to a new rosbag2-style MCAP file, one chunk per run.

    Args:
        path: a folder (a bag directory: the file is ``<folder>/<folder name>_<k>.mcap`` with
            the next free ``k``, so re-opening a folder never touches earlier files) or a file
            name ending in ``.mcap`` (which must not exist). ``metadata.yaml`` is kept up to date
            beside the file.
        metadata: string key/values stored in the file (an MCAP metadata record named
            ``uavcore`` at the start, and the rosbag2 metadata's ``custom_data``).
        compression: chunk compression, ``"zstd"`` (default), ``"lz4"`` or ``"none"``.

    Thread-safe: :meth:`write_run` may be called from several threads (e.g. a node's
    planning thread and its executor).

    Example:
        >>> import tempfile, uavcore
        >>> from uavcore.records import RecordWriter, RunRecord, read_runs
        >>> prob = uavcore.Problem(uavcore.load_instance(0), 5)
        >>> res = uavcore.minimize(prob, "RS", budget=200, seed=1)
        >>> d = tempfile.mkdtemp()
        >>> with RecordWriter(d) as w:
        ...     w.write_run(RunRecord.from_result(prob, res, source="node"))
        >>> read_runs(d)[0].nfev
        200
    """

    def __init__(self, path: str | os.PathLike[str], *, metadata: dict[str, Any] | None = None,
                 compression: str = "zstd") -> None:
        p = Path(path)
        if p.suffix == ".mcap":
            file = p
        else:
            if p.exists() and not p.is_dir():
                msg = f"record path {p} exists and is not a folder"
                raise NotADirectoryError(msg)
            p.mkdir(parents=True, exist_ok=True)
            file = _next_file(p)
        meta = {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in (metadata or {}).items()}
        self._bag = BagWriter(file, compression=compression, custom_data=meta)
        self.path = self._bag.path
        self._lock = threading.Lock()
        self._last_ns = 0
        self.count = 0
        self._bag.add_topic(TOPIC_PATH, TYPE_PATH)
        self._bag.add_topic(TOPIC_COST, TYPE_COST)
        self._bag.add_topic(TOPIC_RUN, TYPE_RUN)
        self._bag.add_metadata("uavcore", {"format": FORMAT, **meta})
        self._bag.flush()

    def write_run(self, run: RunRecord) -> None:
        """Write one run (path, cost, JSON record) and flush it as its own chunk."""
        if not isinstance(run, RunRecord):
            msg = f"write_run expects a RunRecord, got {type(run).__name__}"
            raise TypeError(msg)
        text = run.to_json()
        with self._lock:
            t = max(time.time_ns(), self._last_ns + 1)
            self._last_ns = t
            self._bag.write(TOPIC_PATH, path_message(run, t), t)
            self._bag.write(TOPIC_COST, _cost_message(run, t), t)
            self._bag.write(TOPIC_RUN, rosmsg.typestore().types[TYPE_RUN](data=text), t)
            self._bag.flush()
            self.count += 1

    def close(self) -> None:
        """Finish the file (summary, rosbag2 metadata record, ``metadata.yaml``)."""
        with self._lock:
            self._bag.close()

    def __enter__(self) -> RecordWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


MCAP_MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes every MCAP file starts with."""


class NotARecordError(ValueError):
    """A path given as run records is not an MCAP file, or a folder holds no ``.mcap`` file."""


def is_mcap(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` starts with the MCAP magic bytes (or is a prefix of them: a file cut short by a
    killed writer, which holds no run)."""
    with open(path, "rb") as fh:
        head = fh.read(len(MCAP_MAGIC))
    return head == MCAP_MAGIC[: len(head)]


def record_files(path_or_dir: str | os.PathLike[str], *, require: bool = False) -> list[Path]:
    """The ``.mcap`` files of a file or folder (recursively, sorted).

    Args:
        path_or_dir: an ``.mcap`` file or a folder.
        require: raise :class:`NotARecordError` when a folder holds no ``.mcap`` file.

    Raises:
        FileNotFoundError: the path does not exist.
        NotARecordError: a file that is not MCAP (checked by its magic bytes), or with
            ``require``, a folder without ``.mcap`` files.
    """
    p = Path(path_or_dir)
    if p.is_file():
        if not is_mcap(p):
            msg = (f"{p} is not an MCAP record file (it does not start with the MCAP magic bytes); give .mcap "
                   "files written by 'uav-bench sweep' or the planner node, or folders of them")
            raise NotARecordError(msg)
        return [p]
    if p.is_dir():
        files = sorted(q for q in p.rglob("*.mcap") if q.is_file())
        if require and not files:
            msg = f"no .mcap record files under {p} (is this a sweep --out folder or a node record_dir?)"
            raise NotARecordError(msg)
        return files
    msg = f"record path {p} does not exist"
    raise FileNotFoundError(msg)


def iter_runs(path_or_dir: str | os.PathLike[str], errors: list[str] | None = None) -> Iterator[RunRecord]:
    """Run records of a file or folder, file by file, in write order.

    Messages are decoded with ``mcap_ros2``'s dynamic CDR decoder from the schemas stored in
    the file (so nothing but the file is needed). Truncated files yield their complete runs;
    the reason they end early is appended to ``errors``. Other topics (e.g. a node's own
    recordings in the same bag) are ignored.
    """
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    for f in record_files(path_or_dir):
        if not is_mcap(f):
            if errors is not None:
                errors.append(f"{f}: skipped, not an MCAP file")
            continue
        decoders: dict[str, Any] = {}
        for m in iter_messages(f, errors):
            if m.topic != TOPIC_RUN or m.type != TYPE_RUN:
                continue
            dec = decoders.get(m.schema)
            if dec is None:
                dec = factory.decoder_for("cdr", Schema(id=1, name=m.type, encoding="ros2msg", data=m.schema.encode()))
                decoders[m.schema] = dec
            try:
                rec = RunRecord.from_json(dec(m.data).data)
            except (ValueError, TypeError, KeyError) as exc:
                if errors is not None:
                    errors.append(f"{f}: skipped an unreadable run record at {m.log_time}: {exc}")
                continue
            rec.file = str(f)
            yield rec


def read_runs(path_or_dir: str | os.PathLike[str], errors: list[str] | None = None) -> list[RunRecord]:
    """All run records of an ``.mcap`` file or of every ``.mcap`` file under a folder.

    Args:
        path_or_dir: a record file or a folder (searched recursively).
        errors: optional list that receives a line per truncated file or unreadable record.
    """
    return list(iter_runs(path_or_dir, errors))


def record_file_metadata(path: str | os.PathLike[str]) -> dict[str, str] | None:
    """The ``uavcore`` metadata record (``format``, ``producer``...) a :class:`RecordWriter` puts at the
    start of its files, or ``None``: not such a file (not MCAP, empty, cut before it, unreadable).

    Only the first records are read (the metadata record precedes every message).
    """
    from mcap.records import Message, Metadata
    from mcap.stream_reader import StreamReader

    try:
        with open(path, "rb") as fh:
            for rec in StreamReader(fh, validate_crcs=True).records:
                if isinstance(rec, Metadata) and rec.name == "uavcore":
                    return dict(rec.metadata)
                if isinstance(rec, Message):
                    return None
    except Exception:  # noqa: BLE001 - not MCAP, truncated before the record, vanished, unreadable
        return None
    return None


def seal_truncated(folder: str | os.PathLike[str], *, min_age: float = 2.0,
                   producer: str | None = None) -> list[tuple[Path, Path | None, int]]:
    """Replace each truncated record file directly in ``folder`` by a complete one.

    A writer killed mid-file leaves an ``.mcap`` without summary and footer: :func:`read_runs`
    reads it, but ``rosbags``/``ros2 bag`` do not. This copies the complete runs of every such
    file (not modified for ``min_age`` seconds, so a live writer's file is left alone) into a
    new complete file of the folder (with the same ``uavcore`` metadata, plus
    ``recovered_from``), then deletes the truncated one.

    Only files a :class:`RecordWriter` wrote into this folder are touched: named
    ``<folder name>_<k>.mcap`` (not a symlink), starting with the ``uavcore`` metadata record
    (:func:`record_file_metadata`) and holding only the run-record topics; with ``producer``,
    also carrying that ``producer`` in it. Every other file (not MCAP, empty, another
    program's MCAP, complete or not) is left as it is. Only one process may write to a record
    folder while this runs.

    Returns:
        ``(truncated file, new file or None when it held no complete run, runs copied)`` per file.
    """
    from uavcore.records.bag import iter_messages

    out: list[tuple[Path, Path | None, int]] = []
    folder = Path(folder)
    if not folder.is_dir():
        return out
    ours = {TOPIC_RUN, TOPIC_PATH, TOPIC_COST}
    own_name = re.compile(re.escape(folder.name) + r"_\d+\.mcap")
    for f in sorted(folder.glob("*.mcap")):
        try:
            if (not own_name.fullmatch(f.name) or f.is_symlink() or not f.is_file()
                    or time.time() - f.stat().st_mtime < min_age):
                continue
        except OSError:  # vanished meanwhile
            continue
        meta = record_file_metadata(f)
        if meta is None or (producer is not None and meta.get("producer") != producer):
            continue
        errors: list[str] = []
        topics = {m.topic for m in iter_messages(f, errors)}
        if not errors or not topics <= ours:
            continue
        runs = read_runs(f)
        new: Path | None = None
        if runs:
            keep = {k: v for k, v in meta.items() if k not in ("format", "recovered_from")}
            w = RecordWriter(folder, metadata={**keep, "recovered_from": f.name})
            try:
                with w:
                    for r in runs:
                        w.write_run(r)
            except BaseException:
                w.path.unlink(missing_ok=True)  # no half copy: the truncated file stays, to be repaired later
                raise
            new = w.path
        f.unlink()
        out.append((f, new, len(runs)))
    if out:
        from uavcore.records.bag import write_metadata_yaml

        write_metadata_yaml(folder)
    return out
