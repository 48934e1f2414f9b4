"""Recording hook: every request/response of the node as a :mod:`uavcore.records` run record.

:class:`Recorder` receives ``(request, config, OptimizeResult or error, Path message)`` for
each finished request and appends one run (configuration, result, breakdown, collision
count, convergence history, best path) to a rosbag2-style MCAP bag through
:class:`uavcore.records.RecordWriter` - the same format the benchmark sweeps write, so the
offline statistics read both. Failed, superseded and cancelled requests are recorded too
(``status = "failed"`` with the status name in the error and the config).

**The record folder** (:func:`check_record_dir`) is a bag directory, fixed at start-up
(``record_dir`` is read-only at run time) and normalised to an absolute path. The node
writes only files it creates: a new ``<folder>_<k>.mcap`` per recording (never an existing
name), and the folder's ``metadata.yaml`` index, which it regenerates from the MCAP files of
the folder - allowed only when the folder has no ``metadata.yaml`` yet or the one there is a
rosbag2 index of ``.mcap`` files (derived data: nothing is lost). A folder whose
``metadata.yaml`` is anything else, a ``.mcap`` file name, an existing file or an empty value
is refused with a reason.

**The node's own files** (:func:`is_own_file`) are told from everyone else's by two marks
the node writes itself: the name ``<folder name>_<k>.mcap`` (not a symlink) and, at the start
of the file, the ``uavcore`` MCAP metadata record with ``producer: uav_planner``
(:data:`PRODUCER`; every file a :class:`Recorder` writes has it, a repaired copy keeps it).
On opening, the node's own truncated bags (a node killed mid-recording) are repaired with
:func:`uavcore.records.seal_truncated` (their complete runs are copied to a new complete file,
the truncated file is removed), so ``rosbags`` and the ``mcap`` reader read every complete
run. Every other file of the folder (text or zeros named ``.mcap``, an empty file, another
program's MCAP, complete or truncated) is foreign: never repaired, moved, truncated or
deleted; the node names them once in the log and records beside them.

**Faults never stop planning.** Anything that goes wrong while opening the folder, repairing
it, writing a run or closing the file (no permission, no space, the file deleted or replaced
while the node writes it: checked before each run) turns recording off: the reason is logged
once, published once on ``~/cost`` (``status: RECORDING_OFF``) and kept in the ``recording``
KeyValue of every answer. Switching ``record`` off and on tries again. If
:mod:`uavcore.records` cannot be imported, constructing a :class:`Recorder` raises
:class:`RecordingUnavailableError` and the same happens.

:class:`RecordingSession` is the node's side of it: the folder checked once, a recorder
opened while ``record`` is on and closed when it goes off, and what ``~/cost`` says about it.
"""

from __future__ import annotations

import os
import re
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from nav_msgs.msg import Path as PathMsg

from uav_planner.core.errors import PlannerError, PlanStatus
from uav_planner.core.planner import PlanOutcome, PlanRequest
from uavcore.records import is_bag_index

__all__ = ["PRODUCER", "Recorder", "RecordingSession", "RecordingUnavailableError", "check_record_dir",
           "foreign_files", "is_own_file"]

PRODUCER = "uav_planner"
"""The ``producer`` the node writes in the ``uavcore`` metadata record of each of its files."""


def check_record_dir(value: str | os.PathLike[str]) -> Path:
    """The normalised absolute record folder for ``value``, or the reason it is refused.

    Raises:
        RecordingUnavailableError: a ``.mcap`` file name, an existing non-folder, or a folder whose
            ``metadata.yaml`` is not a rosbag2 index of ``.mcap`` files (the node would replace it).
    """
    text = os.fspath(value)
    if not text.strip():
        msg = "record_dir is empty; give a folder (a rosbag2 bag directory)"
        raise RecordingUnavailableError(msg)
    folder = Path(os.path.abspath(os.path.expanduser(text)))  # normalises "..", ".", "//"
    if folder.suffix == ".mcap":
        msg = f"record_dir {text!r} names an .mcap file; it must be a folder (a rosbag2 bag directory)"
        raise RecordingUnavailableError(msg)
    if folder.exists() and not folder.is_dir():
        msg = f"record_dir {folder} exists and is not a folder"
        raise RecordingUnavailableError(msg)
    meta = folder / "metadata.yaml"
    if meta.exists() and not is_bag_index(meta):
        msg = (f"record_dir {folder} holds a metadata.yaml that is not a rosbag2 index of .mcap files; the node "
               "would have to replace it and never overwrites a file it did not create: choose another folder")
        raise RecordingUnavailableError(msg)
    return folder


def is_own_file(path: Path) -> bool:
    """True when ``path`` is a file the node wrote into its folder: named ``<folder name>_<k>.mcap``
    (not a symlink) and carrying ``producer: uav_planner`` in its ``uavcore`` metadata record."""
    from uavcore.records.io import record_file_metadata

    if not re.fullmatch(re.escape(path.parent.name) + r"_\d+\.mcap", path.name):
        return False
    try:
        if path.is_symlink() or not path.is_file():
            return False
    except OSError:
        return False
    meta = record_file_metadata(path)
    return meta is not None and meta.get("producer") == PRODUCER


def foreign_files(folder: Path) -> list[str]:
    """Names of the ``*.mcap`` entries of ``folder`` that the node did not write (:func:`is_own_file`)."""
    try:
        return [p.name for p in sorted(folder.glob("*.mcap")) if not is_own_file(p)]
    except OSError:
        return []


class RecordingUnavailableError(PlannerError):
    """Recording was asked for but cannot be done (no :mod:`uavcore.records`, unwritable folder)."""

    status = PlanStatus.UNKNOWN


class Recorder:
    """Append the node's requests to one MCAP file in the bag folder ``directory``.

    Args:
        directory: the bag folder (checked by :func:`check_record_dir`); each recording writes a
            new ``<folder>_<k>.mcap`` in it, after repairing the node's own truncated files
            already there (``repaired`` lists them; ``left_alone`` names the foreign files).
        metadata: string key/values stored in the file (node name, start-up instance).

    Raises:
        RecordingUnavailableError: :mod:`uavcore.records` is missing, the folder is refused by
            :func:`check_record_dir`, or it cannot be created, repaired or written to (the
            reason is the message).
    """

    def __init__(self, directory: str | Path, metadata: dict[str, Any] | None = None) -> None:
        try:
            from uavcore.records import RecordWriter, RunRecord
        except ImportError as exc:  # pragma: no cover - depends on the build
            msg = f"recording unavailable: uavcore.records cannot be imported ({exc})"
            raise RecordingUnavailableError(msg) from None
        from uavcore.records import seal_truncated

        self._RunRecord = RunRecord
        self.directory = check_record_dir(directory)
        self.repaired: list[tuple[Path, Path | None, int]] = []
        try:
            # a node killed mid-recording left a file without summary: make it complete first
            self.repaired = seal_truncated(self.directory, producer=PRODUCER)
            self._writer = RecordWriter(self.directory, metadata={**(metadata or {}), "producer": PRODUCER})
            st = os.stat(self._writer.path)
        except Exception as exc:  # noqa: BLE001 - whatever the folder does, recording is what fails
            msg = f"cannot record in {self.directory}: {exc}"
            raise RecordingUnavailableError(msg) from None
        self._identity = (st.st_dev, st.st_ino)
        self.left_alone = foreign_files(self.directory)
        self._lock = threading.Lock()
        self._closed = False
        self.count = 0

    @property
    def path(self) -> Path:
        """The MCAP file being written."""
        return Path(self._writer.path)

    def record(self, request: PlanRequest, config: dict[str, Any], outcome: PlanOutcome,
               path_msg: PathMsg | None = None) -> None:
        """Write one finished request (successful or not).

        Args:
            request: the request.
            config: parameters and request as a JSON-friendly dict.
            outcome: what planning produced (its ``result`` may be ``None`` for an early error).
            path_msg: the published ``nav_msgs/Path`` (its pose count is recorded; the record
                stores the path in model coordinates with the map geometry).
        """
        RunRecord = self._RunRecord
        cfg = {**config, "status": outcome.status.name, "error_code": int(outcome.status),
               "message": outcome.message, "planning_time": outcome.planning_time,
               "published_poses": 0 if path_msg is None else len(path_msg.poses),
               "dropped_threats": [f"{ns}/{i}" for ns, i in outcome.dropped_threats]}
        run_id = f"node-{request.request_id}-{request.source}"
        params = config.get("params", {})
        if outcome.result is not None and outcome.problem is not None:
            geom_origin = (0.0, 0.0)
            env_origin = config.get("map_origin")
            if env_origin is not None:
                geom_origin = (float(env_origin[0]), float(env_origin[1]))
            run = RunRecord.from_result(outcome.problem, outcome.result, config=cfg, source="node", run_id=run_id,
                                        base_budget=None if params.get("budget_evaluations") else
                                        params.get("budget_base"),
                                        time_limit=params.get("time_limit") or None, origin=geom_origin)
        else:
            inst_id = outcome.problem.instance.id if outcome.problem is not None else str(params.get("instance", ""))
            run = RunRecord.failed(run_id=run_id, source="node", error=f"{outcome.status.name}: {outcome.message}",
                                   instance_id=inst_id, n_waypoints=int(params.get("waypoints", 0)),
                                   budget=int(params.get("budget_evaluations") or
                                              3 * int(params.get("waypoints", 0)) * int(params.get("budget_base", 0))),
                                   optimizer=str(params.get("optimizer", "")), config=cfg)
        with self._lock:
            if self._closed:
                msg = f"the recording {self.path} is already closed"
                raise RecordingUnavailableError(msg)
            self._check_file()
            self._writer.write_run(run)
            self.count += 1

    def _check_file(self) -> None:
        """Raise when the file being written is gone or is another file now (deleted, moved,
        replaced by someone else): writing on would write into a file nobody can read."""
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            msg = f"the recording file {self.path} vanished (deleted or moved by someone else) while the node wrote it"
            raise RecordingUnavailableError(msg) from None
        if (st.st_dev, st.st_ino) != self._identity:
            msg = f"the recording file {self.path} was replaced by another file while the node wrote it"
            raise RecordingUnavailableError(msg)

    def close(self) -> None:
        """Finish the file (summary and ``metadata.yaml``); a second call does nothing."""
        with self._lock:
            if not self._closed:
                self._closed = True
                self._writer.close()


class RecordingSession:
    """A node's recording over one start (the plain node's life, a managed node's configure).

    Args:
        record_dir: the ``record_dir`` parameter, checked here once (it is read-only).
        log: returns the logger to use now (``info``/``warning``/``error``).
        report: called with the reason each time recording turns off (the node publishes it
            on ``~/cost``); never raises into the session.

    Attributes:
        error: why recording is off (``None``: it is on, or not yet tried).

    Nothing here raises: every fault turns recording off (logged once, reported once) and the
    request being answered is answered as it would have been.
    """

    def __init__(self, record_dir: str, log: Callable[[], Any], report: Callable[[str], None] | None = None) -> None:
        self._log = log
        self._report = report
        self._folder: Path | None = None
        self._recorder: Recorder | None = None
        self.error: str | None = None
        try:
            self._folder = check_record_dir(record_dir)
        except RecordingUnavailableError as exc:
            self.error = str(exc)

    @property
    def status(self) -> str:
        """The ``recording`` KeyValue: the file written, or why there is none."""
        if self._recorder is not None:
            return str(self._recorder.path)
        return f"off: {self.error}" if self.error else "not started"

    def open(self, instance: str) -> None:
        """Start a new file in the folder (repairing the node's own truncated ones first); a
        failure turns recording off."""
        if self._folder is None:
            return
        try:
            rec = Recorder(self._folder, metadata={"instance": instance})
        except Exception as exc:  # noqa: BLE001 - RecordingUnavailableError, or anything unforeseen
            self._off(str(exc))
            return
        self._recorder, self.error = rec, None
        try:
            for old, new, n in rec.repaired:
                self._log().warning(f"repaired the truncated recording {old.name}: {n} complete run(s) "
                                    f"copied to {new.name if new else '(none)'}")
            if rec.left_alone:
                self._log().warning(f"record folder {rec.directory}: {len(rec.left_alone)} file(s) the node did not "
                                    "write are left alone (never repaired, moved or deleted): "
                                    + ", ".join(rec.left_alone))
            self._log().info(f"recording to {rec.path}")
        except Exception:  # noqa: BLE001 - a log line must not stop recording
            pass

    def _off(self, reason: str) -> None:
        """Recording is off from now on: close what is open, say why once (log and ``report``)."""
        rec, self._recorder = self._recorder, None
        if rec is not None:
            try:
                rec.close()
            except Exception as exc:  # noqa: BLE001
                reason = f"{reason} (closing {rec.path.name} failed too: {exc})"
        self.error = reason
        try:
            self._log().error(f"recording off: {reason}; planning goes on without recording")
        except Exception:  # noqa: BLE001
            pass
        if self._report is not None:
            try:
                self._report(reason)
            except Exception:  # noqa: BLE001
                pass

    def retry(self) -> None:
        """``record`` was switched: try to open a file again on the next request."""
        if self._folder is not None:
            self.error = None

    def record(self, request: PlanRequest, outcome: PlanOutcome, *, record: bool, instance: str,
               map_origin: tuple[float, float] | None, path_msg: PathMsg | None) -> None:
        """Record one finished request if ``record`` is on (opening or closing the file as it
        changed); a recording failure turns recording off, it never raises."""
        if self._recorder is not None and not record:
            rec, self._recorder = self._recorder, None
            try:
                rec.close()  # recording switched off: finish the current file
            except Exception as exc:  # noqa: BLE001
                self._off(f"closing {rec.path} when record was switched off failed: {exc}")
            return
        try:
            if record and self._recorder is None and self.error is None:
                self.open(instance)
            if not record or self._recorder is None:
                return
            config = dict(outcome.config)
            if map_origin is not None:
                config["map_origin"] = list(map_origin)
            self._recorder.record(request, config, outcome, path_msg)
        except Exception as exc:  # noqa: BLE001 - a recording failure never fails the plan
            self._off(f"recording request {request.request_id} failed: {exc}")

    def close(self) -> None:
        """Finish the file (a second call does nothing)."""
        rec, self._recorder = self._recorder, None
        if rec is not None:
            try:
                rec.close()
            except Exception as exc:  # noqa: BLE001
                self._log().error(f"closing the recording failed: {exc}")
