"""Recording hook: every request/response of the node as a :mod:`uavcore.records` run record.

:class:`Recorder` receives ``(request, config, OptimizeResult or error, Path message)`` for
each finished request and appends one run (configuration, result, breakdown, collision
count, convergence history, best path) to a rosbag2-style MCAP bag through
:class:`uavcore.records.RecordWriter` - the same format the benchmark sweeps write, so the
offline statistics read both. Failed, superseded and cancelled requests are recorded too
(``status = "failed"`` with the status name in the error and the config).

**The record folder** (:func:`check_record_dir`) is a bag directory, fixed at start-up
(``record_dir`` is read-only at run time) and normalised to an absolute path. The node
writes only files it creates: a new ``<folder>_<k>.mcap`` per node run (never an existing
name), and the folder's ``metadata.yaml`` index, which it regenerates from the ``.mcap``
files of the folder - allowed only when the folder has no ``metadata.yaml`` yet or the one
there is a rosbag2 index of ``.mcap`` files (derived data: nothing is lost). A folder whose
``metadata.yaml`` is anything else, a ``.mcap`` file name or an existing file is refused
with a reason. On opening, truncated bags in the folder (a node killed mid-recording) are
repaired with :func:`uavcore.records.seal_truncated` (their complete runs are copied to a
new complete file, the truncated file is removed), so ``rosbags`` and the ``mcap`` reader
read every complete run.

If :mod:`uavcore.records` cannot be imported, constructing a :class:`Recorder` raises
:class:`RecordingUnavailableError`; the node reports it on ``~/cost`` and keeps planning.

:class:`RecordingSession` is the node's side of it: the folder checked once, a recorder
opened while ``record`` is on and closed when it goes off, and what ``~/cost`` says about it.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from nav_msgs.msg import Path as PathMsg

from uav_planner.core.errors import PlannerError, PlanStatus
from uav_planner.core.planner import PlanOutcome, PlanRequest

__all__ = ["Recorder", "RecordingSession", "RecordingUnavailableError", "check_record_dir"]


def _is_bag_index(meta: Path) -> bool:
    """True when ``meta`` is a rosbag2 ``metadata.yaml`` that lists only ``.mcap`` files."""
    try:
        import yaml

        doc = yaml.safe_load(meta.read_text())
        info = doc["rosbag2_bagfile_information"]
        files = info.get("relative_file_paths", [])
        return (info.get("storage_identifier") == "mcap" and isinstance(files, list)
                and all(isinstance(f, str) and f.endswith(".mcap") and "/" not in f for f in files))
    except Exception:  # noqa: BLE001 - unreadable or not a rosbag2 index
        return False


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
    if meta.exists() and not _is_bag_index(meta):
        msg = (f"record_dir {folder} holds a metadata.yaml that is not a rosbag2 index of .mcap files; the node "
               "would have to replace it and never overwrites a file it did not create: choose another folder")
        raise RecordingUnavailableError(msg)
    return folder


class RecordingUnavailableError(PlannerError):
    """Recording was asked for but cannot be done (no :mod:`uavcore.records`, unwritable folder)."""

    status = PlanStatus.UNKNOWN


class Recorder:
    """Append the node's requests to one MCAP file in the bag folder ``directory``.

    Args:
        directory: the bag folder (checked by :func:`check_record_dir`); each node run writes a
            new ``<folder>_<k>.mcap`` in it, after repairing truncated files already there
            (``repaired`` lists them).
        metadata: string key/values stored in the file (node name, start-up instance).

    Raises:
        RecordingUnavailableError: :mod:`uavcore.records` is missing, the folder is refused by
            :func:`check_record_dir` or cannot be created.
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
            self.repaired = seal_truncated(self.directory)
            self._writer = RecordWriter(self.directory, metadata={"producer": "uav_planner", **(metadata or {})})
        except OSError as exc:
            msg = f"recording unavailable: cannot write to {self.directory} ({exc})"
            raise RecordingUnavailableError(msg) from None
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
            self._writer.write_run(run)
            self.count += 1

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

    Attributes:
        error: why recording is unavailable (``None``: it is not, or not yet tried).
    """

    def __init__(self, record_dir: str, log: Callable[[], Any]) -> None:
        self._log = log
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
        return str(self._recorder.path) if self._recorder is not None else (self.error or "not started")

    def open(self, instance: str) -> None:
        """Start a new file in the folder (repairing truncated ones first); errors are logged and kept."""
        if self._folder is None:
            return
        try:
            self._recorder = Recorder(self._folder, metadata={"instance": instance})
            self.error = None
            for old, new, n in self._recorder.repaired:
                self._log().warning(f"repaired the truncated recording {old.name}: {n} complete run(s) "
                                    f"copied to {new.name if new else '(none)'}")
            self._log().info(f"recording to {self._recorder.path}")
        except PlannerError as exc:
            self._recorder = None
            self.error = str(exc)
            self._log().error(str(exc))

    def retry(self) -> None:
        """``record`` was switched: try to open a file again on the next request."""
        if self._folder is not None:
            self.error = None

    def record(self, request: PlanRequest, outcome: PlanOutcome, *, record: bool, instance: str,
               map_origin: tuple[float, float] | None, path_msg: PathMsg | None) -> None:
        """Record one finished request if ``record`` is on (opening or closing the file as it
        changed); a recording failure is logged, never raised."""
        if self._recorder is not None and not record:
            self._recorder.close()  # recording switched off: finish the current file
            self._recorder = None
        if record and self._recorder is None and self.error is None:
            self.open(instance)
        if not record or self._recorder is None:
            return
        config = dict(outcome.config)
        if map_origin is not None:
            config["map_origin"] = list(map_origin)
        try:
            self._recorder.record(request, config, outcome, path_msg)
        except Exception as exc:  # noqa: BLE001 - a recording failure never fails the plan
            self._log().error(f"recording failed: {exc}")

    def close(self) -> None:
        """Finish the file (a second call does nothing)."""
        rec, self._recorder = self._recorder, None
        if rec is not None:
            try:
                rec.close()
            except Exception as exc:  # noqa: BLE001
                self._log().error(f"closing the recording failed: {exc}")
