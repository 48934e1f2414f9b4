"""DE operators of the IMODE / EBOwithCMAR reference codes (``han_boun``, exponential
crossover, operator-probability update), shared by APGSK-IMODE and EBOwithCMAR."""

from __future__ import annotations

import numpy as np

__all__ = ["han_boun", "exponential_crossover", "update_op_probs", "assign_ops"]


def han_boun(rng: np.random.Generator, V: np.ndarray, parents: np.ndarray, lower: np.ndarray,
             upper: np.ndarray, method: int | None = None, *, upper_bug: bool = False) -> np.ndarray:
    """IMODE's ``han_boun`` bound handling of mutants ``V`` (a new array).

    Args:
        rng: random generator (draws the method when ``method`` is None, and method 3).
        V: mutants; parents: their parents (method 1).
        lower, upper: the bounds the reference passes (true bounds, or ±100 with the
            ``cec_box`` bug of the wrappers).
        method: 1 midpoint with the parent, 2 the parent reflected at the violated bound
            and clipped into the box (``2·x_L - parent``), 3 reset to ``x_L + u·(x_U - x_L)``
            with one ``u`` per call; ``None`` draws one of the three per call, as IMODE does.
        upper_bug: reproduce the reference's method-2 upper branch ``2·x_L - parent`` (which
            sends every upper violation to the lower bound) instead of ``2·x_U - parent``.
    """
    if method is None:
        method = int(rng.integers(1, 4))
    V = np.array(V, dtype=np.float64, copy=True)
    lo = np.broadcast_to(lower, V.shape)
    hi = np.broadcast_to(upper, V.shape)
    below = V < lo
    above = V > hi
    if method == 1:
        V[below] = ((parents + lo) / 2.0)[below]
        V[above] = ((parents + hi) / 2.0)[above]
    elif method == 2:
        Pb = np.broadcast_to(parents, V.shape)
        V[below] = np.minimum(hi, np.maximum(lo, 2.0 * lo - Pb))[below]
        refl = (2.0 * lo - Pb) if upper_bug else (2.0 * hi - Pb)
        V[above] = np.maximum(lo, np.minimum(hi, refl))[above]
    elif method == 3:
        u = rng.random()  # one scalar for the whole call, as the reference's ``rand``
        R = lo + u * (hi - lo)
        out = below | above
        V[out] = R[out]
    else:
        msg = f"han_boun: method must be 1, 2 or 3, got {method}"
        raise ValueError(msg)
    return V


def exponential_crossover(rng: np.random.Generator, X: np.ndarray, V: np.ndarray, CR: np.ndarray) -> np.ndarray:
    """IMODE's exponential crossover: from a random start ``l``, copy ``V[l..m]`` where the
    run grows while ``U < CR`` and ``m < D`` (not cyclic: it stops at the last coordinate),
    the rest from ``X``."""
    n, d = X.shape
    cont = rng.random((n, d - 1)) < np.asarray(CR, dtype=np.float64)[:, None]
    length = 1 + np.cumprod(cont, axis=1).sum(axis=1) if d > 1 else np.ones(n, dtype=np.int64)
    start = rng.integers(0, d, n)
    pos = np.arange(d)[None, :] - start[:, None]
    mask = (pos >= 0) & (pos < length[:, None])
    return np.where(mask, V, X)


def assign_ops(rng: np.random.Generator, probs: np.ndarray, n: int) -> np.ndarray:
    """Operator index per individual as in IMODE: ``u <= p1`` -> 0, ``<= p1 + p2`` -> 1, ...,
    the last operator gets the rest of ``[0, 1]`` (probabilities are not renormalised)."""
    u = rng.random(n)
    c = np.cumsum(probs[:-1])
    return np.searchsorted(c, u, side="left").astype(np.int64)


def update_op_probs(probs: np.ndarray, ops: np.ndarray, f_old: np.ndarray, f_new: np.ndarray) -> np.ndarray:
    """IMODE's operator-probability update: each operator's mean relative improvement
    ``max(0, f - f') / |f|``, shares clipped to ``[0.1, 0.9]``; with the reference's
    ``if count_S ~= 0`` guard (true only if *every* operator improved something), the
    probabilities reset to equal shares otherwise."""
    k = probs.size
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.maximum(0.0, f_old - f_new) / np.abs(f_old)
    rel[~np.isfinite(rel)] = 0.0
    s = np.array([rel[ops == j].mean() if np.any(ops == j) else 0.0 for j in range(k)])
    if not np.all(s > 0):
        return np.full(k, 1.0 / k)
    return np.clip(s / s.sum(), 0.1, 0.9)
