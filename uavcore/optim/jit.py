"""The process's Numba JIT clock: seconds spent compiling (or loading compiled code from the
disk cache), so run times can be reported without them.

A fresh process compiles each kernel on its first call (tens of seconds for the larger
optimizers when the cache is cold, a fraction of a second to load it when warm); that time
lands in whichever run calls the kernel first. :data:`JIT` adds up the time Numba holds its
global compiler lock (the ``numba:compiler_lock`` event, which covers compiling and cache
loading, nested acquisitions counted once), in every thread of the process. Runs read it
before and after (:meth:`JitClock.since`): ``OptimizeResult.compile_time`` is the part of a run's
wall time that was compilation, and the evaluator leaves it out of ``kernel_time``. A run that
shares its process with another thread that compiles at the same time is charged that thread's
compilation too.
"""

from __future__ import annotations

import threading
import time

from numba.core import event as _event

__all__ = ["JIT", "JitClock"]


class JitClock(_event.Listener):
    """Seconds spent inside Numba's compiler lock since the clock was installed (:attr:`seconds`)."""

    def __init__(self) -> None:
        self._depth: dict[int, int] = {}
        self._start: dict[int, float] = {}
        self._guard = threading.Lock()
        self.seconds = 0.0
        """Total seconds so far (only grows)."""

    def on_start(self, event: _event.Event) -> None:  # noqa: ARG002 - the Listener signature
        """The compiler lock is being taken (maybe again, by the same thread)."""
        tid = threading.get_ident()
        with self._guard:
            d = self._depth.get(tid, 0)
            if d == 0:
                self._start[tid] = time.perf_counter()
            self._depth[tid] = d + 1

    def on_end(self, event: _event.Event) -> None:  # noqa: ARG002 - the Listener signature
        """The compiler lock was released."""
        tid = threading.get_ident()
        with self._guard:
            d = self._depth.get(tid, 0) - 1
            if d <= 0:
                self._depth.pop(tid, None)
                t0 = self._start.pop(tid, None)
                if t0 is not None:
                    self.seconds += time.perf_counter() - t0
            else:
                self._depth[tid] = d

    def since(self, mark: float) -> float:
        """Seconds of compilation since ``mark`` (an earlier :attr:`seconds`)."""
        return self.seconds - mark


JIT = JitClock()
"""The process's clock, installed when this module is first imported."""
_event.register("numba:compiler_lock", JIT)
