"""Where a sweep's tasks run: this process (``"serial"``), a local process pool (``"process"``)
or Dask (``"dask"``: a ``LocalCluster`` or a running scheduler). :func:`run_tasks` hands every
record back to the calling process as it finishes; workers only compute.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from uavcore.bench.task import run_task
from uavcore.errors import UavcoreError
from uavcore.records import RunRecord

__all__ = ["DaskNotAvailable", "DaskUnreachable", "dask_client", "dask_module", "progress_bar", "run_tasks"]


class DaskNotAvailable(ImportError, UavcoreError):
    """``--dask``/``--scheduler`` was asked for but ``dask.distributed`` is not installed."""


class DaskUnreachable(UavcoreError, ConnectionError):
    """The Dask scheduler given with ``--scheduler`` does not answer."""


def progress_bar(total: int, initial: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc="runs", unit="run", disable=not enabled, dynamic_ncols=True,
                smoothing=0.1)


def run_tasks(args: Sequence[tuple[Any, ...]], record: Callable[[RunRecord], None], *, backend: str = "process",
              workers: int | None = None, client: Any = None, scheduler: str | None = None,
              connect_timeout: float = 5.0, worker_wait: float = 60.0, warn: Callable[[str], None] = print) -> None:
    """Run :func:`run_task` on each argument tuple on ``backend`` (``"serial"``, ``"process"`` or
    ``"dask"``: ``client``, else a new client of ``scheduler`` or of a LocalCluster of ``workers``)
    and hand every record to ``record`` in the calling process as it finishes (sweeps write it,
    ``uav-bench verify`` compares it)."""
    if backend == "serial":
        for a in args:
            record(run_task(*a))
    elif backend == "process":
        _run_pool(args, workers or os.cpu_count() or 1, record)
    elif args:
        if client is None:
            client = dask_client(workers, scheduler, connect_timeout)
        _run_dask(args, client, scheduler, record, worker_wait, warn)


def _run_pool(args: Sequence[tuple[Any, ...]], workers: int, record: Callable[[RunRecord], None]) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait

    from uavcore.pools import process_pool

    # spawned workers start clean (no inherited threads or Numba state; JIT is cached on disk)
    # and stop when this process does (uavcore.pools)
    ex = process_pool(workers)
    try:
        # Keep a bounded number of tasks in flight so an interrupt loses little work.
        pending: set[Any] = set()
        it = iter(args)
        limit = 4 * workers
        exhausted = False
        while pending or not exhausted:
            while not exhausted and len(pending) < limit:
                try:
                    a = next(it)
                except StopIteration:
                    exhausted = True
                    break
                pending.add(ex.submit(run_task, *a))
            if not pending:
                break
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                record(fut.result())
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def dask_module() -> Any:
    try:
        import dask.distributed as dd
    except ImportError as exc:
        msg = ("Dask is not installed; install the extra with  pip install 'uav-planner[dask]'  "
               f"(or pip install 'dask[distributed]') to use --dask/--scheduler ({exc})")
        raise DaskNotAvailable(msg) from None
    return dd


def dask_client(workers: int | None, scheduler: str | None, connect_timeout: float) -> Any:
    """A connected ``dask.distributed.Client`` (its ``LocalCluster`` closes with it when there is no scheduler)."""
    dd = dask_module()
    if not scheduler:
        cluster = dd.LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                                  dashboard_address=None)
        client = dd.Client(cluster)
        client._uavcore_cluster = cluster
        return client
    import logging

    quiet = [logging.getLogger(n) for n in ("distributed", "distributed.client", "distributed.comm")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:
        lg.setLevel(logging.CRITICAL)
    try:
        return dd.Client(scheduler, timeout=f"{max(connect_timeout, 0.1)}s")
    except (OSError, TimeoutError, ValueError) as exc:
        addr = scheduler if "://" in scheduler else f"tcp://{scheduler}"
        msg = (f"no Dask scheduler answers at {addr} within {connect_timeout:g} s ({type(exc).__name__}); start one "
               f"with 'dask scheduler' and workers with 'dask worker {addr}' on the machines, or use --dask for "
               "a local cluster")
        raise DaskUnreachable(msg) from None
    finally:
        for lg, lev in zip(quiet, levels):
            lg.setLevel(lev)


def _run_dask(args: Iterable[tuple[Any, ...]], client: Any, scheduler: str | None,
              record: Callable[[RunRecord], None], worker_wait: float = 60.0,
              warn: Callable[[str], None] = print) -> None:
    import threading

    dd = dask_module()
    stop = threading.Event()

    def watch() -> None:  # warn (repeatedly) while no worker has joined
        while not stop.wait(worker_wait):
            try:
                n = len(client.scheduler_info().get("workers", {}))
            except Exception:
                return
            if n == 0:
                warn(f"warning: no Dask worker has joined the scheduler {scheduler or 'LocalCluster'} after "
                     f"{worker_wait:g} s; start workers with 'dask worker {scheduler or 'ADDRESS'}'")
            else:
                return

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        futures = [client.submit(run_task, *a, pure=False, key=f"uavcore-run-{a[0].run_id}-{i}")
                   for i, a in enumerate(args)]
        for fut in dd.as_completed(futures):
            record(fut.result())
            fut.release()
    finally:
        stop.set()
        cluster = getattr(client, "_uavcore_cluster", None)
        client.close()
        if cluster is not None:
            cluster.close()
