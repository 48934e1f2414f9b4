"""rosbag2-convention MCAP files: a chunk-per-flush writer and a truncation-tolerant reader.

What is written follows rosbag2's MCAP storage plugin (Jazzy, ``rosbag2_storage_mcap``):

* header profile ``ros2``; schemas named ``pkg/msg/Type`` with encoding ``ros2msg`` and the
  concatenated definition text (:func:`uavcore.records.rosmsg.message_definition`);
* channels with ``message_encoding="cdr"`` and the metadata keys ``offered_qos_profiles``
  (a YAML **string**, QoS version 9 spelling) and ``topic_type_hash``;
* messages with ``log_time``/``publish_time`` in ns and ``sequence`` 0;
* a metadata record named ``rosbag2`` whose ``serialized_metadata`` is the BagMetadata YAML,
  written when the file is closed;
* ``metadata.yaml`` beside the ``.mcap`` file(s), listing every complete ROS 2 ``.mcap`` file
  of the folder (so the folder opens as one bag with rosbag2 / ``rosbags``). It is (re)written
  when a file is opened and when it is closed (then it lists that file).

Crash safety: :meth:`BagWriter.flush` ends the current chunk and flushes it to the OS, so a
process killed afterwards (even with SIGKILL) leaves every flushed chunk readable by
:func:`iter_messages`, which reads the file as a stream and stops quietly at a truncated or
corrupt tail instead of needing the summary section.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import yaml

from uavcore.records import rosmsg

__all__ = [
    "QOS_RELIABLE_VOLATILE",
    "BagWriter",
    "RawMessage",
    "check_bag_folder",
    "is_bag_index",
    "iter_messages",
    "scan_file",
    "write_metadata_yaml",
]

_INF_DURATION = {"sec": 9223372036, "nsec": 854775807}

QOS_RELIABLE_VOLATILE: list[dict[str, Any]] = [{
    "history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
    "deadline": dict(_INF_DURATION), "lifespan": dict(_INF_DURATION), "liveliness": "automatic",
    "liveliness_lease_duration": dict(_INF_DURATION), "avoid_ros_namespace_conventions": False,
}]
"""Default offered QoS of the record topics (rosbag2 QoS YAML, version 9 spelling)."""


def _now_ns() -> int:
    return time.time_ns()


@dataclass
class _Topic:
    name: str
    type: str
    channel_id: int
    qos: list[dict[str, Any]]
    count: int = 0


class BagWriter:
    """Write one rosbag2-style MCAP file.

    Args:
        path: the ``.mcap`` file to create (its folder is created; an existing file is an error, and
            so is a folder whose ``metadata.yaml`` is not a rosbag2 index: :func:`check_bag_folder`).
        chunk_size: bytes after which the mcap writer closes a chunk on its own; keep it larger
            than anything written between two :meth:`flush` calls so that a logical unit (a run)
            never spans two chunks.
        compression: ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
        ros_distro: the ``ros_distro`` written to the bag metadata.
        custom_data: string key/values for the bag metadata's ``custom_data``.
    """

    def __init__(self, path: str | os.PathLike[str], *, chunk_size: int = 64 * 1024 * 1024,
                 compression: str = "zstd", ros_distro: str = "jazzy",
                 custom_data: dict[str, str] | None = None) -> None:
        from mcap.writer import CompressionType, Writer

        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in comp:
            msg = f"compression must be one of {sorted(comp)}, got {compression!r}"
            raise ValueError(msg)
        self.path = Path(path)
        if self.path.suffix != ".mcap":
            msg = f"record file name must end in .mcap, got {self.path}"
            raise ValueError(msg)
        if self.path.exists():
            msg = f"record file {self.path} already exists (files are never appended to)"
            raise FileExistsError(msg)
        check_bag_folder(self.path.parent)  # before the file exists: a user's metadata.yaml is never replaced
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.ros_distro = ros_distro
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._fh: IO[bytes] = open(self.path, "xb")
        self._writer = Writer(self._fh, chunk_size=chunk_size, compression=comp[compression])
        self._writer.start(profile="ros2", library="uavcore-records")
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._t_first: int | None = None
        self._t_last = 0
        self._closed = False
        self._fh.flush()
        write_metadata_yaml(self.path.parent)

    # ------------------------------------------------------------------ topics and messages
    def add_topic(self, name: str, typename: str, qos: list[dict[str, Any]] | None = None) -> None:
        """Declare topic ``name`` of type ``pkg/msg/Type`` (idempotent)."""
        if name in self._topics:
            if self._topics[name].type != typename:
                msg = f"topic {name!r} already declared with type {self._topics[name].type}"
                raise ValueError(msg)
            return
        if typename not in self._schemas:
            self._schemas[typename] = self._writer.register_schema(
                name=typename, encoding="ros2msg", data=rosmsg.message_definition(typename).encode())
        qos = qos if qos is not None else QOS_RELIABLE_VOLATILE
        meta = {"offered_qos_profiles": yaml.safe_dump(qos, sort_keys=False),
                "topic_type_hash": rosmsg.type_hash(typename)}
        cid = self._writer.register_channel(topic=name, message_encoding="cdr",
                                            schema_id=self._schemas[typename], metadata=meta)
        self._topics[name] = _Topic(name, typename, cid, qos)

    def write(self, topic: str, msg: Any, log_time: int, publish_time: int | None = None) -> None:
        """Serialize ``msg`` (a rosbags typestore object) to CDR and add it to the current chunk."""
        self.write_raw(topic, rosmsg.serialize(msg, self._topics[topic].type), log_time, publish_time)

    def write_raw(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None) -> None:
        """Add already-serialized CDR bytes (e.g. from ``create_subscription(..., raw=True)``)."""
        if self._closed:
            msg = f"record file {self.path} is closed"
            raise ValueError(msg)
        t = self._topics.get(topic)
        if t is None:
            msg = f"topic {topic!r} was not declared with add_topic()"
            raise KeyError(msg)
        self._writer.add_message(channel_id=t.channel_id, log_time=int(log_time), data=data,
                                 publish_time=int(log_time if publish_time is None else publish_time), sequence=0)
        t.count += 1
        self._t_first = log_time if self._t_first is None else min(self._t_first, log_time)
        self._t_last = max(self._t_last, log_time)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Add an MCAP metadata record (string key/values)."""
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def flush(self) -> None:
        """End the current chunk and hand it to the OS (survives a SIGKILL of this process)."""
        self._writer.flush()
        self._fh.flush()

    # ------------------------------------------------------------------ metadata and closing
    def bag_metadata(self) -> dict[str, Any]:
        """The rosbag2 BagMetadata (version 9) of this file, as a dict."""
        return _bag_metadata([self.path.name], [(t.name, t.type, t.qos, t.count) for t in self._topics.values()],
                             self._t_first, self._t_last, self.ros_distro, self.custom_data, qos_as_string=True)

    def close(self) -> None:
        """Write the ``rosbag2`` metadata record and the summary, close, and update ``metadata.yaml``."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.add_metadata("rosbag2", {
                "serialized_metadata": yaml.safe_dump({"rosbag2_bagfile_information": self.bag_metadata()},
                                                      sort_keys=False)})
            self._writer.finish()
        finally:
            self._fh.close()
        write_metadata_yaml(self.path.parent)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _bag_metadata(files: list[str], topics: list[tuple[str, str, list[dict[str, Any]], int]],
                  t_first: int | None, t_last: int, ros_distro: str, custom: dict[str, str],
                  *, qos_as_string: bool, per_file: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    start = t_first or 0
    duration = max(0, t_last - start) if t_first is not None else 0
    total = sum(c for *_, c in topics)
    return {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {
                "name": name, "type": typ, "serialization_format": "cdr",
                "offered_qos_profiles": yaml.safe_dump(qos, sort_keys=False) if qos_as_string else qos,
                "type_description_hash": _type_hash(typ)},
             "message_count": count}
            for name, typ, qos, count in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": list(files),
        "files": per_file if per_file is not None else [
            {"path": f, "starting_time": {"nanoseconds_since_epoch": start},
             "duration": {"nanoseconds": duration}, "message_count": total} for f in files],
        "custom_data": dict(custom),
        "ros_distro": ros_distro,
    }


# ---------------------------------------------------------------------- reading


@dataclass(frozen=True)
class RawMessage:
    """One message as stored: topic, type, CDR bytes, times, and the ros2msg schema text."""

    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int
    schema: str


def iter_messages(path: str | os.PathLike[str], errors: list[str] | None = None) -> Iterator[RawMessage]:
    """Every message of an MCAP file in file order, reading it as a stream.

    The summary is not needed: a file whose writer was killed yields every message of its
    complete chunks and stops at the first truncated or corrupt record (whose description is
    appended to ``errors`` when given).
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as fh:
        reader = StreamReader(fh, validate_crcs=True)
        it = reader.records
        while True:
            try:
                rec = next(it)
            except StopIteration:
                return
            except Exception as exc:
                if errors is not None:
                    errors.append(f"{path}: stopped at offset {fh.tell()}: {type(exc).__name__}: {exc}")
                return
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    continue
                sc = schemas.get(ch.schema_id)
                yield RawMessage(topic=ch.topic, type=sc.name if sc else "", data=bytes(rec.data),
                                 log_time=rec.log_time, publish_time=rec.publish_time,
                                 schema=sc.data.decode() if sc else "")


def scan_file(path: str | os.PathLike[str]) -> tuple[dict[str, tuple[str, str, int]], int | None, int]:
    """``({topic: (type, qos_yaml, count)}, first log_time, last log_time)`` of a file, by stream reading."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    topics: dict[int, list[Any]] = {}
    t0: int | None = None
    t1 = 0
    with open(path, "rb") as fh:
        try:
            schemas: dict[int, str] = {}
            for rec in StreamReader(fh).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel) and rec.id not in topics:
                    topics[rec.id] = [rec.topic, schemas.get(rec.schema_id, ""),
                                      rec.metadata.get("offered_qos_profiles", ""), 0]
                elif isinstance(rec, Message) and rec.channel_id in topics:
                    topics[rec.channel_id][3] += 1
                    t0 = rec.log_time if t0 is None else min(t0, rec.log_time)
                    t1 = max(t1, rec.log_time)
        except Exception:
            pass
    out: dict[str, tuple[str, str, int]] = {}
    for name, typ, qos, n in topics.values():
        prev = out.get(name)
        out[name] = (typ, qos, n + (prev[2] if prev else 0))
    return out, t0, t1


_MCAP_MAGIC = b"\x89MCAP0\r\n"
_ROS_TYPE = re.compile(r"[A-Za-z]\w*/msg/[A-Za-z]\w*")


def _type_hash(typename: str) -> str:
    """:func:`rosmsg.type_hash`, or ``""`` for a type this installation does not know (another program's)."""
    try:
        return rosmsg.type_hash(typename)
    except Exception:  # noqa: BLE001 - unknown package or message
        return ""


def _complete_ros2_mcap(path: Path) -> bool:
    """True when ``path`` is a complete MCAP file of the ``ros2`` profile: the magic bytes at both
    ends and a ``ros2`` header (False for text, zeros, an empty or truncated file, another
    profile, or a file that cannot be read)."""
    from mcap.records import Header
    from mcap.stream_reader import StreamReader

    n = len(_MCAP_MAGIC)
    try:
        with open(path, "rb") as fh:
            if fh.read(n) != _MCAP_MAGIC:
                return False
            fh.seek(-n, os.SEEK_END)
            if fh.read(n) != _MCAP_MAGIC:
                return False
            fh.seek(0)
            header = next(iter(StreamReader(fh).records))
        return isinstance(header, Header) and header.profile == "ros2"
    except Exception:  # noqa: BLE001 - unreadable, vanished, or not MCAP after all
        return False


def is_bag_index(meta: str | os.PathLike[str]) -> bool:
    """True when ``meta`` is a rosbag2 ``metadata.yaml`` of ``.mcap`` files (one this module may
    rewrite); False for anything else: a user's own ``metadata.yaml``, unreadable text, another
    storage plug-in's index."""
    try:
        doc = yaml.safe_load(Path(meta).read_text())
        info = doc["rosbag2_bagfile_information"]
        files = info.get("relative_file_paths", [])
        return (info.get("storage_identifier") == "mcap" and isinstance(files, list)
                and all(isinstance(f, str) and f.endswith(".mcap") and "/" not in f for f in files))
    except Exception:  # noqa: BLE001 - unreadable, not YAML, or not a rosbag2 index
        return False


def check_bag_folder(folder: str | os.PathLike[str]) -> None:
    """Raise unless ``folder``'s ``metadata.yaml`` is absent or a rosbag2 index of ``.mcap`` files.

    Writing a record file into a folder rewrites that folder's ``metadata.yaml``; a file of that
    name that is not a bag index belongs to someone else and is never replaced.

    Raises:
        FileExistsError: naming the ``metadata.yaml`` that would be lost.
    """
    meta = Path(folder) / "metadata.yaml"
    if meta.exists() and not is_bag_index(meta):
        msg = (f"{meta} is not a rosbag2 index of .mcap files and would be replaced by writing records into "
               f"{Path(folder)}: write them into a folder of their own")
        raise FileExistsError(msg)


def write_metadata_yaml(folder: str | os.PathLike[str], ros_distro: str = "jazzy") -> Path:
    """(Re)write ``folder/metadata.yaml`` describing the complete ``*.mcap`` files in ``folder`` as one bag.

    Message counts and times are read from the files themselves. Only complete ROS 2 MCAP
    files are listed (the ``ros2`` profile, the magic bytes at both ends, ROS 2 message types
    ``pkg/msg/Type``): a file being written or cut short by a killed writer (until
    :func:`uavcore.records.seal_truncated` repairs it), and whatever else carries the ``.mcap``
    suffix (text, zeros, an empty file, another program's MCAP), are left out, so ``rosbags``
    opens the folder and reads every listed file. The file is replaced atomically.

    Raises:
        FileExistsError: ``folder`` holds a ``metadata.yaml`` that is not a rosbag2 index
            (:func:`check_bag_folder`); it is left as it is.
    """
    folder = Path(folder)
    check_bag_folder(folder)
    files = []
    scans = []
    for f in sorted(p for p in folder.glob("*.mcap") if p.is_file() and _complete_ros2_mcap(p)):
        try:
            scan = scan_file(f)
        except OSError:  # vanished or unreadable since the listing
            continue
        if all(_ROS_TYPE.fullmatch(typ) for typ, _, _ in scan[0].values()):  # else not a ROS 2 bag file
            files.append(f)
            scans.append(scan)
    topics: dict[str, list[Any]] = {}
    per_file = []
    t_first: int | None = None
    t_last = 0
    for f, (tops, t0, t1) in zip(files, scans):
        n = 0
        for name, (typ, qos, count) in tops.items():
            entry = topics.setdefault(name, [typ, qos, 0])
            entry[2] += count
            n += count
        if t0 is not None:
            t_first = t0 if t_first is None else min(t_first, t0)
            t_last = max(t_last, t1)
        per_file.append({"path": f.name, "starting_time": {"nanoseconds_since_epoch": t0 or 0},
                         "duration": {"nanoseconds": max(0, t1 - (t0 or 0)) if t0 is not None else 0},
                         "message_count": n})
    topic_list = []
    for name, (typ, qos, count) in topics.items():
        qos_list = yaml.safe_load(qos) if qos else []
        topic_list.append((name, typ, qos_list or [], count))
    meta = _bag_metadata([f.name for f in files], topic_list, t_first, t_last, ros_distro, {},
                         qos_as_string=False, per_file=per_file)
    out = folder / "metadata.yaml"
    tmp = folder / f".metadata.yaml.{os.getpid()}.tmp"
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": meta}, sort_keys=False))
    os.replace(tmp, out)
    return out
