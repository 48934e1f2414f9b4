"""Is the machine quiet enough to time on?

Timings here are ratios measured in the same run (wall time over time in the cost, the fast
kernel over a reference), but other processes on the CPUs do not slow both sides alike: a
ratio measured beside a running sweep can read lower or higher than on a quiet machine (on
the 2-core development machine EBOwithCMAR read 1.90 beside two sweep workers and a verify
pass, 2.10-2.13 quiet). The benchmarks therefore say when they start on a busy machine.
"""

from __future__ import annotations

import os

__all__ = ["busy_note", "load_average", "usable_cores"]


def usable_cores() -> int:
    """The CPUs this process may run on (its affinity mask where the system has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def load_average() -> float | None:
    """The 1-minute load average, or ``None`` where the system does not report one."""
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return None


def busy_note(load: float | None = None, cores: int | None = None) -> str | None:
    """A one-line warning when the 1-minute load average (``load``, default: now) is at least
    the number of usable cores (``cores``, default: this process's), i.e. when other work
    already keeps every CPU busy before the timing starts; ``None`` on a quieter machine or
    where no load average is reported."""
    load = load_average() if load is None else load
    cores = usable_cores() if cores is None else cores
    if load is None or load < cores:
        return None
    return (f"note: the 1-minute load average is {load:.2f} on {cores} usable core(s): other processes keep the "
            "CPUs busy, so the times below include waiting for them and their ratios are not those of a quiet "
            "machine (they can read lower or higher); compare only runs made under the same load")
