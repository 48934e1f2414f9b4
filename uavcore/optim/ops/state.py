"""Named state of the compiled SHADE-family generation kernels.

A generation kernel receives the run's arrays as a few named records (Numba compiles a
``namedtuple`` of arrays like separate arguments) instead of a long positional list, and
reads the small integer state ``st`` through the named indices below.
"""

from __future__ import annotations

from collections import namedtuple

__all__ = ["ST_CAP", "ST_HYBRID", "ST_K", "ST_NA", "ST_NP", "Population", "Shade"]

ST_NP = 0
"""``st[ST_NP]``: the current population size."""
ST_NA = 1
"""``st[ST_NA]``: the number of rows in the archive."""
ST_K = 2
"""``st[ST_K]``: the success-memory slot written next."""
ST_CAP = 3
"""``st[ST_CAP]``: the archive capacity."""
ST_HYBRID = 4
"""``st[ST_HYBRID]``: 1 while ELSHADE-SPACMA's CMA-ES hybridisation is on, else 0."""

Population = namedtuple("Population", "X f U F CR class1")
"""The population ``X[:NP]`` and costs ``f``, the trials ``U`` with their ``F`` and ``CR``, and
``class1`` (ELSHADE-SPACMA: the trial came from mutation, not from a CMA-ES sample)."""

Shade = namedtuple("Shade", "st A hA M_F M_CR fcp")
"""SHADE state: the integer state ``st`` (indices ``ST_*``), the archive rows ``A`` and their
hashes ``hA``, the success memories ``M_F``, ``M_CR`` and (ELSHADE-SPACMA) the FCP memory."""
