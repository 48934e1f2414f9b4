"""Shared pytest configuration.

Hypothesis profiles:

* ``uav`` (the default): derandomised, so every run of the suite draws the same examples
  and a failure reproduces exactly; no deadline (Numba compiles on first use).
* ``thorough``: randomised and many more examples (4000 per property); select it with
  ``HYPOTHESIS_PROFILE=thorough pytest tests/test_kernel_properties.py``.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "uav",
    derandomize=True,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "thorough",
    parent=settings.get_profile("uav"),
    derandomize=False,
    max_examples=4000,
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "uav"))
