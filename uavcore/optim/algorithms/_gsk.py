"""Gaining-sharing knowledge (GSK) steps shared by AGSK and APGSK-IMODE.

Behaviour follows Kůdela's ``alg_AGSK.m`` / ``alg_APGSK_IMODE.m`` (Mohamed, Hadi &
Mohamed, CEC2020/2021): the junior and senior trial vectors, the coordinate mask and
the adaptation of the (KF, KR) pair probabilities ``KW``.
"""

from __future__ import annotations

import numpy as np

from uavcore.optim.common import midpoint_repair

__all__ = ["KF_POOL", "KR_POOL", "KW_INIT", "junior_partners", "senior_partners", "gsk_trial", "update_kw", "draw_pairs"]

KF_POOL = np.array([0.1, 1.0, 0.5, 1.0])
KR_POOL = np.array([0.2, 0.1, 0.9, 0.9])
KW_INIT = np.array([0.85, 0.05, 0.05, 0.05])


def junior_partners(rng: np.random.Generator, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Junior-phase partners: nearest better ``R1`` and nearest worse ``R2`` in the ranking
    (ranks 2 and 3 for the best; the two before it for the worst) and a random ``R3``
    distinct from ``i``, ``R1`` and ``R2``. Needs at least 4 individuals."""
    n = f.size
    order = np.argsort(f, kind="stable")
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    r1r = rank - 1
    r2r = rank + 1
    r1r[rank == 0], r2r[rank == 0] = 1, 2
    r1r[rank == n - 1], r2r[rank == n - 1] = n - 3, n - 2
    R1, R2 = order[r1r], order[r2r]
    R3 = rng.integers(0, n, n)
    rows = np.arange(n)
    for _ in range(10_000):
        bad = (R3 == rows) | (R3 == R1) | (R3 == R2)
        if not bad.any():
            break
        R3[bad] = rng.integers(0, n, int(bad.sum()))
    return R1, R2, R3


def senior_partners(rng: np.random.Generator, f: np.ndarray, p_top: float, p_bottom: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Senior-phase partners: ``R1`` from the best ``round(p_top·NP)`` ranks, ``R2`` from the
    ranks up to ``round((1 - p_bottom)·NP)``, ``R3`` from the rest (each group at least 1)."""
    n = f.size
    order = np.argsort(f, kind="stable")
    # group boundaries with MATLAB rounding (halves away from zero), as in the reference
    nt = min(max(int(np.floor(p_top * n + 0.5)), 1), n - 2)
    mid_end = min(max(int(np.floor((1.0 - p_bottom) * n + 0.5)), nt + 1), n - 1)
    R1 = order[rng.integers(0, nt, n)]
    R2 = order[nt + rng.integers(0, mid_end - nt, n)]
    R3 = order[mid_end + rng.integers(0, n - mid_end, n)]
    return R1, R2, R3


def gsk_trial(rng: np.random.Generator, X: np.ndarray, f: np.ndarray, KF: np.ndarray, KR: np.ndarray,
              d_junior: np.ndarray, lower: np.ndarray, upper: np.ndarray, *,
              senior_split: tuple[float, float] = (0.05, 0.05)) -> np.ndarray:
    """The GSK trial vectors of the whole population.

    Args:
        rng: random generator.
        X, f: population and costs.
        KF, KR: knowledge factor and ratio per individual.
        d_junior: number of junior dimensions per individual (scalar or ``[NP]``).
        lower, upper: bounds used by the midpoint repair.
        senior_split: fractions of the best and worst groups of the senior phase.
    """
    n, d = X.shape
    kf = KF[:, None]
    R1, R2, R3 = junior_partners(rng, f)
    worse = (f > f[R3])[:, None]
    Vj = np.where(worse, X + kf * (X[R1] - X[R2] + X[R3] - X), X + kf * (X[R1] - X[R2] + X - X[R3]))
    S1, S2, S3 = senior_partners(rng, f, *senior_split)
    worse = (f > f[S2])[:, None]
    Vs = np.where(worse, X + kf * (X[S1] - X + X[S2] - X[S3]), X + kf * (X[S1] - X[S2] + X - X[S3]))
    Vj = midpoint_repair(Vj, X, lower, upper)
    Vs = midpoint_repair(Vs, X, lower, upper)
    dj = np.broadcast_to(np.asarray(d_junior, dtype=np.float64), (n,))
    jmask = rng.random((n, d)) <= (dj / d)[:, None]
    smask = ~jmask
    jmask &= rng.random((n, d)) <= KR[:, None]
    smask &= rng.random((n, d)) <= KR[:, None]
    U = X.copy()
    U[jmask] = Vj[jmask]
    U[smask] = Vs[smask]
    return U


def draw_pairs(rng: np.random.Generator, kw: np.ndarray, n: int) -> np.ndarray:
    """Index of the (KF, KR) pair per individual, by roulette on ``kw``."""
    c = np.cumsum(kw / kw.sum())
    return np.minimum(np.searchsorted(c, rng.random(n), side="right"), kw.size - 1)


def update_kw(kw: np.ndarray, pair: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """``KW = 0.95·KW + 0.05·Imp`` (normalised), with ``Imp`` each pair's share of the
    total improvement, all but the largest floored at 0.05 and the largest getting the
    rest; equal shares when nothing improved (as the reference)."""
    imp = np.array([gain[pair == k].sum() for k in range(kw.size)])
    tot = imp.sum()
    if not (tot > 0):
        imp = np.full(kw.size, 1.0 / kw.size)  # the reference's equal shares
    else:
        imp = imp / tot
        top = int(kw.size - 1 - np.argmax(imp[::-1]))  # MATLAB's stable sort: the last maximum
        imp = np.maximum(imp, 0.05)
        imp[top] = 0.0
        imp[top] = 1.0 - imp.sum()
    kw = 0.95 * kw + 0.05 * imp
    return kw / kw.sum()
