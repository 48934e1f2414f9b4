"""Parameter sampling: Cauchy scale factors, SHADE's (F, CR) from the success memories,
EBO's arcsine draws, and the operator-probability update of IMODE / EBOwithCMAR."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavcore.fpmath import tan as fp_tan
from uavcore.optim.ops.indices import uniform_index

__all__ = ["asin_unit", "cauchy", "cauchy_f", "cauchy_f_from", "cauchy_rows", "op_probs", "shade_parameters"]


@nb.njit(cache=True, inline="always")
def cauchy(u, loc):
    """``Cauchy(loc, 0.1)`` from the uniform ``u``: ``loc + 0.1 tan(pi (u - 1/2))``."""
    return loc + 0.1 * math.tan(math.pi * (u - 0.5))


@nb.njit(cache=True, inline="always")
def cauchy_f_from(u, rng, mu, keep_zero):
    """The scale factor of the L-SHADE family: ``Cauchy(mu, 0.1)`` from the uniform ``u``,
    redrawn from ``rng`` while ``<= 0``, capped at 1.

    ``keep_zero`` redraws only while ``< 0`` (EA4eig's CoBiDE reference code accepts
    ``F = 0``); the two rules differ only on an exact zero.
    """
    v = cauchy(u, mu)
    while v < 0.0 or (v == 0.0 and not keep_zero):
        v = cauchy(rng.random(), mu)
    return min(v, 1.0)


@nb.njit(cache=True, inline="always")
def cauchy_f(rng, mu, keep_zero):
    """:func:`cauchy_f_from` with a fresh uniform from ``rng``."""
    return cauchy_f_from(rng.random(), rng, mu, keep_zero)


def cauchy_rows(rng: np.random.Generator, loc: np.ndarray) -> np.ndarray:
    """Vectorised ``Cauchy(loc, 0.1)`` per row, redrawn while ``< 0`` (not capped): EA4eig's
    initial CoBiDE scale factors, drawn in NumPy before the first generation."""
    out = loc + 0.1 * fp_tan(np.pi * (rng.random(loc.size) - 0.5))
    for _ in range(10_000):
        bad = out < 0
        if not bad.any():
            break
        out[bad] = loc[bad] + 0.1 * fp_tan(np.pi * (rng.random(int(bad.sum())) - 0.5))
    return out


@nb.njit(cache=True)
def shade_parameters(rng, M_F, M_CR, NP, f_uniform_lo, f_uniform_hi):
    """SHADE parameters for ``NP`` individuals from the memories.

    Per individual: a uniform slot ``s``; ``CR ~ N(M_CR[s], 0.1)`` clipped to [0, 1] (0 when
    ``M_CR[s] == -1``); ``F ~ Cauchy(M_F[s], 0.1)`` resampled while ``<= 0`` and truncated at
    1 - or, when ``f_uniform_hi > f_uniform_lo``, ``F ~ U(f_uniform_lo, f_uniform_hi)``
    (ELSHADE-SPACMA's first half). Returns ``(slots, F, CR)``.
    """
    H = M_F.shape[0]
    slots = np.empty(NP, dtype=np.int64)
    F = np.empty(NP)
    CR = np.empty(NP)
    Us = rng.random(NP)
    Zc = rng.standard_normal(NP)
    Uf = rng.random(NP)
    for i in range(NP):
        s = uniform_index(Us[i], H)
        slots[i] = s
        mcr = M_CR[s]
        if mcr == -1.0:
            CR[i] = 0.0
        else:
            CR[i] = min(max(mcr + 0.1 * Zc[i], 0.0), 1.0)
        if f_uniform_hi > f_uniform_lo:
            F[i] = f_uniform_lo + (f_uniform_hi - f_uniform_lo) * Uf[i]
        else:
            F[i] = cauchy_f_from(Uf[i], rng, M_F[s], False)
    return slots, F, CR


@nb.njit(cache=True, inline="always")
def asin_unit(rng):
    """One draw of EBOwithCMAR's noise ``√π (asin(-U) + asin(U'))``."""
    return math.sqrt(math.pi) * (math.asin(-rng.random()) + math.asin(rng.random()))


@nb.njit(cache=True)
def op_probs(probs, ops, f_old, f_new):
    """IMODE's operator-probability update (NumPy oracle ``update_op_probs`` in ``tests/optim_oracles.py``): each
    operator's mean relative improvement ``max(0, f - f') / |f|`` (non-finite -> 0),
    shares clipped to [0.1, 0.9]; equal shares unless every operator improved something."""
    k = probs.shape[0]
    s = np.zeros(k)
    cnt = np.zeros(k)
    for i in range(ops.shape[0]):
        gain = f_old[i] - f_new[i]
        den = abs(f_old[i])
        rel = gain / den if (gain > 0.0 and den > 0.0) else 0.0
        if not math.isfinite(rel):
            rel = 0.0
        s[ops[i]] += rel
        cnt[ops[i]] += 1.0
    tot = 0.0
    for j in range(k):
        s[j] = s[j] / cnt[j] if cnt[j] > 0 else 0.0
        if not s[j] > 0:
            return np.full(k, 1.0 / k)
        tot += s[j]
    out = np.empty(k)
    for j in range(k):
        out[j] = min(max(s[j] / tot, 0.1), 0.9)
    return out
