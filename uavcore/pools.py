"""Local process pools for long work: spawned workers that stop when their parent does.

Sweeps, verify passes, IOH logging, the ELA study, the suite generator and the results table
run their work in a local pool. The workers are *spawned* (a fork of a process that already
runs threads, Numba's or a ROS executor's, can deadlock in the child), and on Linux each asks
the kernel for ``SIGTERM`` when its parent exits (``PR_SET_PDEATHSIG``). Without that, killing
a sweep (``kill PID``, a scheduler's time limit, an out-of-memory kill) left its workers
finishing their current runs, minutes at B = 1e5, for nobody: the parent that would have
recorded them is gone. Records already written are kept either way (they are flushed per run).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

__all__ = ["process_pool"]

_PR_SET_PDEATHSIG = 1


def process_pool(workers: int, *, initializer: Callable[..., Any] | None = None,
                 initargs: tuple[Any, ...] = ()) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``workers`` spawned processes that stop with this process
    (Linux; elsewhere they stop after their current task, as a plain pool's do). Create it and
    use it from one thread: the kernel signals the workers when the thread that started them
    ends. ``initializer(*initargs)`` runs in each worker after the hook is set."""
    import multiprocessing as mp

    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_start,
                               initargs=(os.getpid(), initializer, initargs))


def _start(parent: int, initializer: Callable[..., Any] | None, initargs: tuple[Any, ...]) -> None:
    _stop_with_parent(parent)
    if initializer is not None:
        initializer(*initargs)


def _stop_with_parent(parent: int) -> None:
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # no prctl (another libc): the pool still works
            pass
    if os.getppid() != parent:  # the parent died before the hook was in place
        os._exit(0)
