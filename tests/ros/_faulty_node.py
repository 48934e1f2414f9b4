"""The planner node (``python -m uav_planner``) with faults injected into chosen requests - for tests.

``UAV_TEST_FAULTS="stage:request,..."`` names, per stage, the request number that fails there:

* ``snapshot``: taking the parameter snapshot raises ``RuntimeError``;
* ``plan``: the planning step raises ``RuntimeError``;
* ``answer``: answering the request (the shell's ``_answer``) raises ``RuntimeError``, once;
* ``record``: writing its run raises ``OSError(ENOSPC)`` (a full disk);
* ``exit``: the planning step raises ``SystemExit`` (the worker thread ends).

Usage: ``python tests/ros/_faulty_node.py --ros-args ...`` (the node's own arguments).
"""

from __future__ import annotations

import errno
import os
import sys
from typing import Any


def _faults() -> dict[str, int]:
    out: dict[str, int] = {}
    for item in filter(None, os.environ.get("UAV_TEST_FAULTS", "").split(",")):
        stage, _, rid = item.partition(":")
        out[stage.strip()] = int(rid)
    return out


def install(faults: dict[str, int]) -> None:
    """Wrap the stages of :class:`~uav_planner.core.scheduler.Scheduler` and the recorder."""
    from uav_planner.core import scheduler
    from uav_planner.ros import recording

    init = scheduler.Scheduler.__init__

    def faulty_init(self: Any, plan: Any, finish: Any, *, snapshot: Any = None, **kw: Any) -> None:
        answered: set[int] = set()

        def plan_(job: Any) -> Any:
            if faults.get("plan") == job.rid:
                msg = f"injected fault in the planning step of request {job.rid}"
                raise RuntimeError(msg)
            if faults.get("exit") == job.rid:
                raise SystemExit(7)
            return plan(job)

        def finish_(job: Any) -> None:
            if faults.get("answer") == job.rid and job.rid not in answered:
                answered.add(job.rid)
                msg = f"injected fault while answering request {job.rid}"
                raise RuntimeError(msg)
            finish(job)

        def snapshot_() -> Any:
            cur = self._current
            if cur is not None and faults.get("snapshot") == cur.rid:
                msg = f"injected fault in the parameter snapshot of request {cur.rid}"
                raise RuntimeError(msg)
            return snapshot()

        init(self, plan_, finish_, snapshot=snapshot_ if snapshot is not None else None, **kw)

    scheduler.Scheduler.__init__ = faulty_init  # type: ignore[method-assign]

    record = recording.Recorder.record

    def faulty_record(self: Any, request: Any, *args: Any, **kw: Any) -> None:
        if faults.get("record") == request.request_id:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))
        record(self, request, *args, **kw)

    recording.Recorder.record = faulty_record  # type: ignore[method-assign]


if __name__ == "__main__":
    install(_faults())
    from uav_planner.__main__ import main

    sys.exit(main(sys.argv))
