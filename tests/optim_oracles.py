"""Plain NumPy versions of the optimizer operators, used only as test oracles.

The optimizers run the compiled operators of :mod:`uavcore.optim.ops` and the generation
kernels of :mod:`uavcore.optim.algorithms`; the functions here are written independently, in
the vectorised NumPy style of the reference MATLAB codes, so that the tests can compare the two
(exactly where the draws allow it, in distribution otherwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from uavcore.optim.ops.cma import CMAState as _CMAState


def midpoint_repair(V: np.ndarray, parents: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Midpoint bound repair of mutants: a coordinate below ``lower`` becomes
    ``(parent + lower) / 2``, one above ``upper`` becomes ``(parent + upper) / 2``.

    This is the rule of the L-SHADE family codes (``boundConstraint``), applied to the
    mutant before crossover. The result lies in the box whenever the parents do.

    Args:
        V: mutants ``[pop, dim]``.
        parents: the parents ``[pop, dim]`` (same shape as ``V``).
        lower: lower bounds ``[dim]``.
        upper: upper bounds ``[dim]``.

    Returns:
        A new repaired array (``V`` is not modified).
    """
    V = np.array(V, dtype=np.float64, copy=True)
    if V.shape != np.shape(parents):
        msg = f"midpoint_repair: mutants {V.shape} and parents {np.shape(parents)} differ in shape"
        raise ValueError(msg)
    lo = V < lower
    V[lo] = ((parents + lower) / 2.0)[lo]
    hi = V > upper
    V[hi] = ((parents + upper) / 2.0)[hi]
    return V


def distinct_indices(rng: np.random.Generator, n: int, pool_sizes: tuple[int, ...] | list[int],
                     exclude_self: bool = True) -> np.ndarray:
    """For each of ``n`` individuals, indices that differ from each other and from ``i``.

    Column ``j`` is uniform on ``range(pool_sizes[j])`` minus ``{i}`` (when
    ``exclude_self``) and minus the earlier columns of the same row - the distribution of
    Hadi's ``Gen_R`` / L-SHADE's ``gnR1R2`` rejection loops, drawn without rejection: a
    uniform rank among the allowed indices is shifted past the (sorted) excluded ones.

    Args:
        rng: random generator.
        n: number of individuals (rows); individual ``i`` is row ``i``.
        pool_sizes: for each column the size of the pool it is drawn from (e.g.
            ``(NP, NP + len(archive))`` for r1 from P and r2 from P ∪ A).
        exclude_self: also require ``r_j != i``.

    Returns:
        ``int64`` array ``[n, k]``.

    Raises:
        ValueError: if a pool is too small for distinct draws.
    """
    k = len(pool_sizes)
    R = np.empty((n, k), dtype=np.int64)
    rows = np.arange(n, dtype=np.int64)
    for j, size in enumerate(pool_sizes):
        size = int(size)
        excl = ([rows] if exclude_self else []) + [R[:, q] for q in range(j)]
        m = len(excl)
        if m == 0:
            if size < 1:
                msg = f"distinct_indices: column {j} needs a pool of at least 1 index, got {size}"
                raise ValueError(msg)
            R[:, j] = rng.integers(0, size, n)
            continue
        E = np.sort(np.stack(excl, axis=1), axis=1)
        inside = E < size
        free = size - inside.sum(axis=1)
        if n and int(free.min()) < 1:
            msg = (f"distinct_indices: column {j} needs a pool of at least {m + 1} indices "
                   f"(distinct from i and the earlier columns), got {size}")
            raise ValueError(msg)
        u = (rng.random(n) * free).astype(np.int64)
        for c in range(m):
            u += (u >= E[:, c]) & inside[:, c]
        R[:, j] = u
    return R


def draw_r1r2(rng: np.random.Generator, n: int, n_archive: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``r1 != i`` from P (size ``n``) and ``r2 != i, r1`` from P ∪ A (size ``n + n_archive``)."""
    R = distinct_indices(rng, n, (n, n + n_archive))
    return R[:, 0], R[:, 1]


def pbest_indices(rng: np.random.Generator, order: np.ndarray, p: float | np.ndarray,
                  n: int | None = None) -> np.ndarray:
    """Indices of p-best individuals: each chosen uniformly among the ``max(round(p NP), 2)`` best.

    Args:
        rng: random generator.
        order: population indices sorted by increasing fitness (``argsort(f)``).
        p: the p-best rate (scalar, or one value per individual).
        n: how many draws (default ``len(order)``).
    """
    NP = len(order)
    n = NP if n is None else n
    p_arr = np.broadcast_to(np.asarray(p, dtype=np.float64), (n,))
    pnp = np.maximum(np.round(p_arr * NP).astype(np.int64), 2)
    pnp = np.minimum(pnp, NP)
    return order[np.floor(rng.random(n) * pnp).astype(np.int64)]


def binomial_crossover(rng: np.random.Generator, X: np.ndarray, V: np.ndarray,
                       CR: float | np.ndarray) -> np.ndarray:
    """Binomial crossover: take ``V[i, j]`` where ``U < CR_i`` or ``j == jrand_i``, else ``X[i, j]``."""
    n, d = X.shape
    cr = np.broadcast_to(np.asarray(CR, dtype=np.float64), (n,))
    mask = rng.random((n, d)) < cr[:, None]
    jrand = rng.integers(0, d, n)
    mask[np.arange(n), jrand] = True
    return np.where(mask, V, X)


class Archive:
    """The external archive of L-SHADE-type methods (replaced parents).

    :meth:`add` appends the parents that were replaced by better children, removes
    duplicate rows and truncates at random to the capacity; :meth:`resize` applies a new
    capacity after population reduction (random removal), as in the MATLAB codes.

    Args:
        dim: dimension of the stored points.
        capacity: maximum number of rows (e.g. ``round(1.4 NP)``).
    """

    def __init__(self, dim: int, capacity: int) -> None:
        if capacity < 0:
            msg = f"archive capacity must be >= 0, got {capacity}"
            raise ValueError(msg)
        self.dim = int(dim)
        self.capacity = int(capacity)
        self.X = np.empty((0, self.dim))
        self.f = np.empty(0)
        self._h = np.empty(0, dtype=np.uint64)  # a hash per row, to find duplicates cheaply
        self._mult = (np.arange(1, self.dim + 1, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)) | np.uint64(1)

    def __len__(self) -> int:
        return int(self.X.shape[0])

    def _hash(self, X: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore"):
            return (np.ascontiguousarray(X).view(np.uint64) * self._mult).sum(axis=1, dtype=np.uint64)

    def add(self, X: np.ndarray, f: np.ndarray | None, rng: np.random.Generator, *, unique: bool = True) -> None:
        """Add replaced parents ``X`` (and their costs), drop duplicate rows, truncate at random.

        Duplicates are exact (bitwise) duplicate rows; the first occurrence is kept and the
        insertion order is kept. (MATLAB's ``unique(..., 'rows')`` also sorts the rows; the
        order only relabels the uniform index draws and the random truncation, so it is not
        reproduced.)

        Args:
            X: rows to add ``[k, dim]``.
            f: their costs (``None``: NaN).
            rng: random generator used for the truncation.
            unique: remove duplicate rows (MATLAB ``unique(..., 'rows')``).
        """
        X = np.atleast_2d(np.asarray(X, dtype=np.float64)).reshape(-1, self.dim)
        f = np.full(X.shape[0], np.nan) if f is None else np.asarray(f, dtype=np.float64).ravel()
        if X.shape[0] == 0:
            return
        hn = self._hash(X)
        allX = np.vstack([self.X, X])
        allf = np.concatenate([self.f, f])
        allh = np.concatenate([self._h, hn])
        # equal rows have equal hashes: only when some hash repeats does the exact check run
        if unique and np.unique(allh).size < allh.size:
            keys = np.ascontiguousarray(allX).view(np.dtype((np.void, allX.shape[1] * allX.itemsize))).ravel()
            _, idx = np.unique(keys, return_index=True)
            if idx.size < allX.shape[0]:
                idx.sort()
                allX, allf, allh = allX[idx], allf[idx], allh[idx]
        self.X, self.f, self._h = allX, allf, allh
        self._truncate(rng)

    def resize(self, capacity: int, rng: np.random.Generator) -> None:
        """Set a new capacity (after population reduction) and drop random rows to fit."""
        self.capacity = max(int(capacity), 0)
        self._truncate(rng)

    def _truncate(self, rng: np.random.Generator) -> None:
        if len(self) > self.capacity:
            keep = np.sort(rng.permutation(len(self))[: self.capacity])
            self.X, self.f, self._h = self.X[keep], self.f[keep], self._h[keep]


def _finite_weights(weights: np.ndarray) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    inf = np.isinf(w)
    return inf.astype(np.float64) if inf.any() else w


def weighted_lehmer_mean(values: np.ndarray, weights: np.ndarray) -> float:
    """Weighted Lehmer mean ``sum(w v^2) / sum(w v)`` with ``w`` normalised to sum 1.

    With all-zero weights (e.g. ELSHADE-SPACMA ties of Δf = 0) the weights are taken
    equal; infinite weights (an infinite parent improved) share all the weight; with
    ``sum(w v) == 0`` the result is 0.
    """
    v = np.asarray(values, dtype=np.float64)
    w = _finite_weights(weights)
    if v.size == 0:
        msg = "weighted_lehmer_mean of an empty set"
        raise ValueError(msg)
    s = w.sum()
    w = np.full(v.size, 1.0 / v.size) if not (s > 0) else w / s
    den = float(np.sum(w * v))
    return 0.0 if den == 0.0 else float(np.sum(w * v * v) / den)


def weighted_mean(values: np.ndarray, weights: np.ndarray) -> float:
    """Weighted arithmetic mean (equal weights when they sum to 0)."""
    v = np.asarray(values, dtype=np.float64)
    w = _finite_weights(weights)
    s = w.sum()
    return float(np.mean(v)) if not (s > 0) else float(np.sum(w * v) / s)


def sample_cauchy_f(rng: np.random.Generator, mu: np.ndarray | float, scale: float = 0.1,
                    n: int | None = None, cap: float = 1.0) -> np.ndarray:
    """Scale factors ``F ~ Cauchy(mu, scale)``, resampled while ``<= 0``, truncated at ``cap``.

    As in the L-SHADE codes: ``F = mu + scale * tan(pi * (U - 0.5))``.

    Args:
        rng: random generator.
        mu: location (scalar or one per individual).
        scale: Cauchy scale.
        n: number of draws (default ``len(mu)``).
        cap: upper truncation (1 in L-SHADE).
    """
    mu_arr = np.atleast_1d(np.asarray(mu, dtype=np.float64))
    n = mu_arr.size if n is None else n
    mu_arr = np.broadcast_to(mu_arr, (n,))
    F = mu_arr + scale * np.tan(np.pi * (rng.random(n) - 0.5))
    for _ in range(100_000):
        bad = F <= 0
        nb = int(bad.sum())
        if nb == 0:
            break
        F[bad] = mu_arr[bad] + scale * np.tan(np.pi * (rng.random(nb) - 0.5))
    return np.minimum(F, cap)


def sample_normal_cr(rng: np.random.Generator, mu: np.ndarray | float, scale: float = 0.1,
                     n: int | None = None, terminal: float = -1.0) -> np.ndarray:
    """Crossover rates ``CR ~ N(mu, scale)`` clipped to ``[0, 1]``; ``CR = 0`` where ``mu`` is terminal (-1)."""
    mu_arr = np.atleast_1d(np.asarray(mu, dtype=np.float64))
    n = mu_arr.size if n is None else n
    mu_arr = np.broadcast_to(mu_arr, (n,))
    CR = np.clip(mu_arr + scale * rng.standard_normal(n), 0.0, 1.0)
    CR[mu_arr == terminal] = 0.0
    return CR


@dataclass
class SuccessMemory:
    """SHADE success-history memory of ``M_F`` and ``M_CR`` with ``H`` slots.

    Args:
        H: number of slots.
        init_f: initial ``M_F``.
        init_cr: initial ``M_CR``.
        terminal_cr: use L-SHADE's terminal value: once ``max(S_CR) == 0`` (or the slot is
            already terminal) the slot's ``M_CR`` becomes -1, meaning ``CR = 0``.
        cr_mean: ``"lehmer"`` (L-SHADE MATLAB: weighted Lehmer for both) or ``"arithmetic"``
            (SHADE 1.1 / jSO style weighted arithmetic mean for CR).
        n_cycled: the pointer cycles over the first ``n_cycled`` slots (default all ``H``;
            jSO keeps the last slot fixed with ``n_cycled = H - 1``).
        blend_with_old: new slot value = (old + mean) / 2 (jSO).

    Attributes:
        M_F, M_CR: the memories; ``k``: the slot written next.
    """

    H: int
    init_f: float = 0.5
    init_cr: float = 0.5
    terminal_cr: bool = True
    cr_mean: str = "lehmer"
    n_cycled: int | None = None
    blend_with_old: bool = False
    M_F: np.ndarray = field(init=False)
    M_CR: np.ndarray = field(init=False)
    k: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        if self.H < 1:
            msg = f"SuccessMemory: H must be >= 1, got {self.H}"
            raise ValueError(msg)
        if self.cr_mean not in ("lehmer", "arithmetic"):
            msg = f"SuccessMemory: cr_mean must be 'lehmer' or 'arithmetic', got {self.cr_mean!r}"
            raise ValueError(msg)
        self.M_F = np.full(self.H, float(self.init_f))
        self.M_CR = np.full(self.H, float(self.init_cr))
        self.k = 0

    def sample_slots(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` slot indices drawn uniformly from ``range(H)``."""
        return rng.integers(0, self.H, n)

    def update(self, S_F: np.ndarray, S_CR: np.ndarray, delta_f: np.ndarray) -> bool:
        """Write the successful parameters into the current slot and advance the pointer.

        Args:
            S_F, S_CR: the F and CR of the successful children.
            delta_f: their improvements ``|f_parent - f_child|`` (weights).

        Returns:
            False (and nothing changes) when there were no successes.
        """
        S_F = np.asarray(S_F, dtype=np.float64)
        if S_F.size == 0:
            return False
        S_CR = np.asarray(S_CR, dtype=np.float64)
        w = np.asarray(delta_f, dtype=np.float64)
        k = self.k
        new_f = weighted_lehmer_mean(S_F, w)
        if self.blend_with_old:
            new_f = 0.5 * (self.M_F[k] + new_f)
        self.M_F[k] = new_f
        if self.terminal_cr and (self.M_CR[k] == -1.0 or float(np.max(S_CR)) == 0.0):
            self.M_CR[k] = -1.0
        else:
            cr = weighted_lehmer_mean(S_CR, w) if self.cr_mean == "lehmer" else weighted_mean(S_CR, w)
            if self.blend_with_old and self.M_CR[k] != -1.0:
                cr = 0.5 * (self.M_CR[k] + cr)
            self.M_CR[k] = cr
        cyc = self.H if self.n_cycled is None else max(1, min(self.n_cycled, self.H))
        self.k = (k + 1) % cyc
        return True


class CMAState(_CMAState):
    """:class:`uavcore.optim.ops.cma.CMAState` with Hansen's ``purecmaes`` update written in
    NumPy / LAPACK: the oracle of the compiled updates."""

    def update(self, X_best: np.ndarray, n_evals: int | None = None, *, counteval: int | None = None) -> bool:
        """One ``purecmaes`` update from the ``μ`` best points (sorted, best first).

        Args:
            X_best: at least ``μ`` rows sorted by increasing fitness; the first ``μ`` are used.
            n_evals: evaluations to add to ``counteval`` (default λ).
            counteval: set the evaluation counter instead (hybrids that pass the run's nfes).

        Returns:
            ``self.ok``: False when the new covariance is not finite / positive definite (the
            eigensystem is then left unchanged).
        """
        X_best = np.asarray(X_best, dtype=np.float64)
        if X_best.shape[0] < self.mu:
            msg = f"CMAState.update needs at least mu = {self.mu} points, got {X_best.shape[0]}"
            raise ValueError(msg)
        N = self.N
        if counteval is not None:
            self.counteval = int(counteval)
        else:
            self.counteval += self.lam if n_evals is None else int(n_evals)
        sel = X_best[: self.mu]
        xold = self.mean
        self.mean = self.weights @ sel
        y = (self.mean - xold) / self.sigma
        self.ps = (1.0 - self.cs) * self.ps + math.sqrt(self.cs * (2.0 - self.cs) * self.mueff) * (self.invsqrtC @ y)
        den2 = max(1.0 - (1.0 - self.cs) ** (2.0 * self.counteval / self.lam), 1e-300)
        if self.hsig_rule == "legacy":
            hsig = float(np.sum(self.ps ** 2) / den2 / N < 2.0 + 4.0 / (N + 1.0))
        else:
            hsig = float(np.linalg.norm(self.ps) / math.sqrt(den2) / self.chiN < 1.4 + 2.0 / (N + 1.0))
        self.pc = (1.0 - self.cc) * self.pc + hsig * math.sqrt(self.cc * (2.0 - self.cc) * self.mueff) * y
        artmp = (sel - xold) / self.sigma
        self.C = ((1.0 - self.c1 - self.cmu) * self.C
                  + self.c1 * (np.outer(self.pc, self.pc) + (1.0 - hsig) * self.cc * (2.0 - self.cc) * self.C)
                  + self.cmu * (artmp.T * self.weights) @ artmp)
        self.sigma *= math.exp((self.cs / self.damps) * (np.linalg.norm(self.ps) / self.chiN - 1.0))
        if self.counteval - self.eigeneval > self.lam / (self.c1 + self.cmu) / N / 10.0:
            self.eigeneval = self.counteval
            self.decompose()
        return self.ok

    def decompose(self) -> bool:
        """Refresh ``B``, ``D`` and ``invsqrtC`` from ``C`` (symmetrised); sets :attr:`ok`."""
        C = np.triu(self.C) + np.triu(self.C, 1).T
        if not np.all(np.isfinite(C)) or not math.isfinite(self.sigma):
            self.ok = False
            return False
        # scipy's LAPACK: for these small matrices numpy's multithreaded OpenBLAS eigh is
        # up to 30x slower on a loaded machine (thread start-up), measured 6 ms vs 0.2 ms at N = 30
        evals, B = scipy.linalg.eigh(C, check_finite=False)
        if not np.all(evals > 0):
            self.ok = False
            return False
        self.C = C
        self.B = B
        self.D = np.sqrt(evals)
        self.invsqrtC = (B / self.D) @ B.T
        self.ok = True
        return True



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


def mirror(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Repeated reflection into the box (the original ``zrcad``, computed in closed form)."""
    w = upper - lower
    t = np.mod(X - lower, 2.0 * w)
    return lower + np.where(t <= w, t, 2.0 * w - t)


def zrcad_kudela(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Kůdela's modulo ``zrcad`` (the ``zrcad_modulo`` bug): a coordinate above ``b`` first
    becomes ``mod(y, 1.5 b) + 1.5 b`` (below ``a``: ``mod(y, 1.5 a) + 1.5 a``), then it is
    reflected repeatedly at bounds in which a zero bound is replaced by ``-1`` (lower) or
    ``1`` (upper), so on a box with a 0 bound (the UAV r) it can return values outside."""
    Y = np.array(X, dtype=np.float64, copy=True)
    a = np.broadcast_to(lower, Y.shape)
    b = np.broadcast_to(upper, Y.shape)
    a2 = np.where(a == 0, -1.0, a)
    b2 = np.where(b == 0, 1.0, b)
    hi, lo = Y > b, Y < a
    with np.errstate(invalid="ignore", divide="ignore"):
        mb = np.where(b != 0, np.mod(Y, 1.5 * b) + 1.5 * b, Y)
        ma = np.where(a != 0, np.mod(Y, 1.5 * a) + 1.5 * a, Y)
    Y[hi] = mb[hi]
    Y[lo] = ma[lo]
    touched = hi | lo
    for _ in range(1000):
        up = touched & (Y > b2)
        dn = touched & (Y < a2)
        if not (up.any() or dn.any()):
            break
        Y[up] = (2 * b2 - Y)[up]
        Y[dn] = (2 * a2 - Y)[dn]
    return Y
