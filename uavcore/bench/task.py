"""One task of a sweep and its run: :class:`SweepTask`, its seed (:func:`task_seed`) and
:func:`run_task`, which the workers execute (a process pool, Dask or this process, see
:mod:`uavcore.bench.backends`) and which turns the run into its record.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time
import traceback
import warnings
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from uavcore.errors import NonFiniteCostWarning
from uavcore.records import RunRecord
from uavcore.study.protocol import study_budget

__all__ = ["SweepTask", "count_nonfinite", "run_task", "task_seed"]


@dataclass(frozen=True, order=True)
class SweepTask:
    """One run of the grid.

    Attributes:
        optimizer: registry name.
        instance: suite index 0..55.
        n_waypoints: DV.
        base_budget: B (the run's budget is ``3 * DV * B``).
        repeat: repetition index 0..seeds-1.
        method: the method label (``DE[pop_size=20]``; empty = the bare optimizer name).
    """

    optimizer: str
    instance: int
    n_waypoints: int
    base_budget: int
    repeat: int
    method: str = ""

    @property
    def budget(self) -> int:
        """Evaluations: ``3 * DV * B`` (:func:`uavcore.study.protocol.study_budget`)."""
        return study_budget(self.n_waypoints, self.base_budget)

    @property
    def run_id(self) -> str:
        """Stable key, e.g. ``"DE|uav56-v1/07|DV10|B1000|r0"``."""
        from uavcore.suite import instance_id

        return (f"{self.method or self.optimizer}|{instance_id(self.instance)}|DV{self.n_waypoints}|"
                f"B{self.base_budget}|r{self.repeat}")


def task_seed(master_seed: int, task: SweepTask) -> int:
    """The integer seed of ``task``: a function of the master seed and the task key only."""
    key = (task.instance, task.n_waypoints, task.base_budget, task.repeat, zlib.crc32(task.optimizer.encode()))
    state = np.random.SeedSequence(int(master_seed), spawn_key=key).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1]))


@functools.lru_cache(maxsize=8)
def _instance(i: int) -> Any:
    """The suite instance ``i``, kept for the worker's next tasks.

    Loading one costs ~10-15 ms (the 900 x 900 heightmap is read and its digest verified),
    as much as a short run. Tasks come instance-major (:meth:`SweepSpec.tasks`), so a worker
    meets the same instance in consecutive tasks; eight (~50 MB of heightmaps) also cover
    orders that rotate over instances (e.g. ``bench_sweep_rate``'s, optimizer-major).
    Instances are immutable, so sharing them is safe.
    """
    from uavcore.suite import load_instance

    return load_instance(i)


@contextlib.contextmanager
def count_nonfinite() -> Iterator[list[int]]:
    """Count the evaluations whose cost was NaN inside the block (each
    :class:`NonFiniteCostWarning` brings its batch's count); the total is in the yielded
    list's one element once the block has ended. Other warnings are passed on as they came.

    Warning filters belong to the process, so this counts one run per process at a time (as the
    sweep's workers run: one thread each)."""
    total = [0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonFiniteCostWarning)  # every batch, not once per message
        yield total
    for w in caught:
        if issubclass(w.category, NonFiniteCostWarning):
            total[0] += getattr(w.message, "count", 0)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)


def run_task(task: SweepTask, master_seed: int, time_limit: float | None = None,
             options: dict[str, Any] | None = None) -> RunRecord:
    """Run one task and return its record; an exception becomes a ``failed`` record.

    Runs in the worker: loads the instance from the suite cache (kept for the next task),
    evaluates with the serial kernel (one thread per worker process).
    """
    import uavcore
    from uavcore.model.problem import Problem
    from uavcore.route.seed import seeded_start
    from uavcore.suite import instance_id

    seed = task_seed(master_seed, task)
    cfg = {"repeat": task.repeat, "master_seed": int(master_seed), "task_pid": os.getpid()}
    if (options or {}).get("seed_route"):  # route-seeded (via optimizer_options, off by default)
        cfg["seed_route"] = True
    try:
        prob = Problem(_instance(task.instance), task.n_waypoints, parallel=False)
        cpu0 = time.process_time()
        opts = dict(options or {})
        x0 = seeded_start(prob, bool(opts.pop("seed_route", False)))
        with count_nonfinite() as nonfinite:
            res = uavcore.minimize(prob, task.optimizer, budget=task.budget, seed=seed, time_limit=time_limit,
                                   x0=x0, **opts)
        cfg["cpu_time"] = time.process_time() - cpu0  # this process's CPU seconds (robust to a loaded machine)
        cfg["nonfinite_evaluations"] = nonfinite[0]  # evaluations whose cost was NaN (counted as +inf)
        if nonfinite[0]:
            warnings.warn(NonFiniteCostWarning(f"{task.run_id}: {nonfinite[0]} of {res.nfev} evaluations had a NaN "
                                               "cost (non-finite points?), counted as +inf", nonfinite[0]),
                          stacklevel=1)
        return RunRecord.from_result(prob, res, config=cfg, source="sweep", run_id=task.run_id,
                                     base_budget=task.base_budget, time_limit=time_limit)
    except Exception as exc:
        err = f"{type(exc).__name__}: {exc}"
        cfg["traceback"] = traceback.format_exc(limit=8)
        return RunRecord.failed(run_id=task.run_id, source="sweep", error=err, instance_id=instance_id(task.instance),
                                n_waypoints=task.n_waypoints, budget=task.budget, optimizer=task.optimizer,
                                options=dict(options or {}), seed=seed, base_budget=task.base_budget,
                                time_limit=time_limit, config=cfg)
