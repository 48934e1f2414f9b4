"""Named state of the compiled SHADE-family generation kernels.

A generation kernel receives the run's arrays as a few records instead of a long positional
list, and reads the small integer state ``st`` through the named indices below. A record is a
plain tuple built by the constructors here (keyword arguments name every field) and unpacked
by name at the top of each kernel: Numba passes a plain tuple of arrays as cheaply as separate
arguments, where a ``namedtuple`` costs about 2 µs more per call.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ST_CAP", "ST_HYBRID", "ST_K", "ST_NA", "ST_NP", "population", "shade"]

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


def population(*, X: np.ndarray, f: np.ndarray, U: np.ndarray, F: np.ndarray, CR: np.ndarray,
               class1: np.ndarray) -> tuple[np.ndarray, ...]:
    """The population record ``(X, f, U, F, CR, class1)``: the population ``X[:NP]`` and its
    costs, the trials ``U`` with their ``F`` and ``CR``, and ``class1`` (ELSHADE-SPACMA: the
    trial came from mutation, not from a CMA-ES sample; empty for L-SHADE)."""
    return (X, f, U, F, CR, class1)


def shade(*, st: np.ndarray, A: np.ndarray, hA: np.ndarray, M_F: np.ndarray, M_CR: np.ndarray,
          fcp: np.ndarray) -> tuple[np.ndarray, ...]:
    """The SHADE record ``(st, A, hA, M_F, M_CR, fcp)``: the integer state ``st`` (indices
    ``ST_*``), the archive rows ``A`` and their hashes ``hA``, the success memories and
    (ELSHADE-SPACMA; empty for L-SHADE) the FCP memory."""
    return (st, A, hA, M_F, M_CR, fcp)
