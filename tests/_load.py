"""Timing bounds for a loaded machine, shared by the ROS-free and the ROS deadline tests."""

from __future__ import annotations

import os


def stretched(seconds: float) -> float:
    """A quiet machine's bound, stretched by how busy this one is: the 1-minute load average per
    usable core, when above 1 (CI runs two test suites on two cores; the bounds are the issue's,
    measured quiet). The measured value is printed beside the bound."""
    busy = os.getloadavg()[0] / max(1, len(os.sched_getaffinity(0)))
    return seconds * max(1.0, busy)
