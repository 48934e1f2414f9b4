"""Recording hook: every request/response of the node as a :mod:`uavcore.records` run record.

:class:`Recorder` receives ``(request, config, OptimizeResult or error, Path message)`` for
each finished request and appends one run (configuration, result, breakdown, convergence
history, best path) to a rosbag2-style MCAP bag through :class:`uavcore.records.RecordWriter`
- the same format the benchmark sweeps write, so the offline statistics read both.
Failed requests are recorded too (``status = "failed"`` with the error).

If :mod:`uavcore.records` cannot be imported, constructing a :class:`Recorder` raises
:class:`RecordingUnavailableError`; the node reports it on ``~/cost`` and keeps planning.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from nav_msgs.msg import Path as PathMsg

from uav_planner.errors import PlannerError, PlanStatus
from uav_planner.planner import PlanOutcome, PlanRequest

__all__ = ["Recorder", "RecordingUnavailableError"]


class RecordingUnavailableError(PlannerError):
    """Recording was asked for but cannot be done (no :mod:`uavcore.records`, unwritable folder)."""

    status = PlanStatus.UNKNOWN


class Recorder:
    """Append the node's requests to one MCAP file in the bag folder ``directory``.

    Args:
        directory: the bag folder; each node run writes a new ``<folder>_<k>.mcap`` in it.
        metadata: string key/values stored in the file (node name, start-up instance).

    Raises:
        RecordingUnavailableError: :mod:`uavcore.records` is missing or the folder cannot be created.
    """

    def __init__(self, directory: str | Path, metadata: dict[str, Any] | None = None) -> None:
        try:
            from uavcore.records import RecordWriter, RunRecord
        except ImportError as exc:  # pragma: no cover - depends on the build
            msg = f"recording unavailable: uavcore.records cannot be imported ({exc})"
            raise RecordingUnavailableError(msg) from None
        self._RunRecord = RunRecord
        self.directory = Path(directory)
        try:
            self._writer = RecordWriter(self.directory, metadata={"producer": "uav_planner", **(metadata or {})})
        except OSError as exc:
            msg = f"recording unavailable: cannot write to {self.directory} ({exc})"
            raise RecordingUnavailableError(msg) from None
        self._lock = threading.Lock()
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
            self._writer.write_run(run)
            self.count += 1

    def close(self) -> None:
        """Finish the file (summary and ``metadata.yaml``)."""
        with self._lock:
            self._writer.close()
