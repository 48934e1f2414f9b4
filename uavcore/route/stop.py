"""Deadlines and cancellation of the route oracle and the seed search.

Every public entry point of :mod:`uavcore.route` (``planar_route``, ``decision_route``,
``terrain_route``, ``oracle_report``, ``route_seed``, ``with_route_seed``, ``seed_outcome``) takes

* ``deadline``: an absolute :func:`time.monotonic` time in seconds (``None``: no limit), and/or
* ``should_stop``: a callable returning ``True`` once the work is no longer wanted (a newer goal,
  a caller gone, a cancel, a signal).

The long loops run in Numba kernels that do a bounded amount of work per call (:data:`WORK_CHUNK`
units, a few milliseconds) and return to Python, where :meth:`Stop.check` looks at both; a stop
ends the computation with the verdict ``"stopped"`` (never "none"), and nothing stopped is cached.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from uavcore.errors import UavcoreError

__all__ = ["STOPPED", "WORK_CHUNK", "RouteStopped", "Stop"]

STOPPED = "stopped"
"""The verdict of a computation ended by its deadline or its stop flag."""

WORK_CHUNK = 1 << 18
"""Units of work (candidate discs tested, relaxations) per kernel call between two checks: a few
milliseconds on one core."""

_POLL_S = 0.002  # ``should_stop`` is asked at most this often (a callable may be costly)


class RouteStopped(UavcoreError):
    """Raised inside the oracle when its deadline passed or ``should_stop()`` said so; the public
    functions turn it into a ``"stopped"`` result."""

    def __init__(self, by: str, stage: str, elapsed: float) -> None:
        self.by = by
        self.stage = stage
        self.elapsed = elapsed
        what = "the deadline passed" if by == "deadline" else "stop requested"
        super().__init__(f"stopped ({what}) after {elapsed:.3f} s, in stage {stage!r}")


class Stop:
    """The deadline and stop flag of one computation, and the seconds it spent per stage.

    Args:
        deadline: absolute :func:`time.monotonic` seconds, or ``None``.
        should_stop: ``() -> bool``, or ``None``.
    """

    def __init__(self, deadline: float | None = None, should_stop: Callable[[], bool] | None = None) -> None:
        self.deadline = None if deadline is None else float(deadline)
        self.should_stop = should_stop
        self.t0 = time.perf_counter()
        self.seconds: dict[str, float] = {}
        self.stage_name = ""
        self._polled = -1.0

    @property
    def active(self) -> bool:
        """A deadline or a stop flag is set."""
        return self.deadline is not None or self.should_stop is not None

    def check(self) -> None:
        """Raise :class:`RouteStopped` when the deadline has passed or ``should_stop()`` is true."""
        if self.deadline is not None and time.monotonic() >= self.deadline:
            raise RouteStopped("deadline", self.stage_name, time.perf_counter() - self.t0)
        if self.should_stop is not None:
            now = time.perf_counter()
            if now - self._polled >= _POLL_S:
                self._polled = now
                if self.should_stop():
                    raise RouteStopped("should_stop", self.stage_name, now - self.t0)

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time a stage (added to :attr:`seconds` under ``name``, also when it is stopped)."""
        prev = self.stage_name
        self.stage_name = name
        t = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t
            self.stage_name = prev

    def rounded(self) -> dict[str, float]:
        """:attr:`seconds` rounded to microseconds (for reports)."""
        return {k: round(v, 6) for k, v in self.seconds.items()}
