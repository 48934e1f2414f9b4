"""Building blocks shared by the population-based optimizers (written once, used by all).

Everything here follows the conventions of the reference MATLAB codes the study ran
(Kůdela's wrappers of L-SHADE, ELSHADE-SPACMA, AGSK, EA4eig, EBOwithCMAR, ...); see
``docs/optimizers.md`` and ``/work/shared/reference/optimizers.md`` §2.

* bound handling: :func:`midpoint_repair` (``(parent + bound) / 2``), :func:`clip`;
* index draws: :func:`distinct_indices` (generic k-distinct), :func:`draw_r1r2`
  (``r1 != i`` from P; ``r2 != i, r1`` from P ∪ A), :func:`pbest_indices`;
* crossover: :func:`binomial_crossover` (forced ``jrand``);
* the external archive: :class:`Archive` (add replaced parents, drop duplicates, random
  truncation, resize after population reduction);
* population-size schedules: :func:`lpsr_linear`, :func:`lpsr_agsk`;
* parameter adaptation: :func:`weighted_lehmer_mean`, :func:`sample_cauchy_f`,
  :func:`sample_normal_cr`, :class:`SuccessMemory` (SHADE success-history memory);
* :class:`CMAState`: Hansen's ``purecmaes`` state and update, reusable by
  ELSHADE-SPACMA, EA4eig and EBOwithCMAR.

All random draws take an explicit :class:`numpy.random.Generator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from uavcore.errors import InvalidOptionError
from uavcore.optim.evaluator import Evaluator

__all__ = [
    "midpoint_repair",
    "clip",
    "distinct_indices",
    "draw_r1r2",
    "pbest_indices",
    "binomial_crossover",
    "Archive",
    "lpsr_linear",
    "lpsr_agsk",
    "weighted_lehmer_mean",
    "weighted_mean",
    "sample_cauchy_f",
    "sample_normal_cr",
    "SuccessMemory",
    "CMAState",
    "uniform_population",
    "initial_population",
]


# --------------------------------------------------------------------------- bounds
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


def clip(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``X`` clipped into the box (a new array)."""
    return np.minimum(np.maximum(X, lower), upper)


def uniform_population(rng: np.random.Generator, n: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``n`` points drawn uniformly in the box: ``lower + U(0,1) * (upper - lower)``."""
    return lower + rng.random((n, lower.size)) * (upper - lower)


def initial_population(ev: Evaluator, rng: np.random.Generator, n: int, lower: np.ndarray,
                       upper: np.ndarray) -> np.ndarray:
    """The initial population: uniform in the box, its first rows replaced by the run's ``x0``.

    The uniform draw is made in full either way, so a run without ``x0`` is unchanged and a
    warm-started run consumes the same random stream.

    Raises:
        InvalidOptionError: ``x0`` has more rows than the population.
    """
    X = uniform_population(rng, n, lower, upper)
    x0 = ev.x0
    if x0 is not None:
        if x0.shape[0] > n:
            msg = f"x0 has {x0.shape[0]} points but the initial population has only {n} rows"
            raise InvalidOptionError(msg)
        X[: x0.shape[0]] = x0
    return X


# --------------------------------------------------------------------------- index draws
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


def pbest_indices(rng: np.random.Generator, order: np.ndarray, p: float | np.ndarray, n: int | None = None) -> np.ndarray:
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


# --------------------------------------------------------------------------- archive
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


# --------------------------------------------------------------------------- LPSR
def lpsr_linear(nfes: int, max_nfes: int, n_max: int, n_min: int) -> int:
    """Linear population-size reduction: ``round((n_min - n_max) / max_nfes * nfes + n_max)``."""
    return int(round((n_min - n_max) / max_nfes * nfes + n_max))


def lpsr_agsk(nfes: int, max_nfes: int, n_max: int, n_min: int) -> int:
    """AGSK's nonlinear reduction: ``round((n_min - n_max) * t^(1 - t) + n_max)``, ``t = nfes / max_nfes``."""
    t = min(max(nfes / max_nfes, 0.0), 1.0)
    return int(round((n_min - n_max) * t ** (1.0 - t) + n_max))


# --------------------------------------------------------------------------- parameter adaptation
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


# --------------------------------------------------------------------------- CMA-ES
class CMAState:
    """State and update of Hansen's ``purecmaes`` (the CMA-ES embedded in the hybrids).

    Constants for population size ``lam`` (λ) in dimension ``N``: ``μ = λ/2`` with weights
    ``log(μ + 1/2) - log(1..⌊μ⌋)`` (normalised), ``μ_eff``, ``cc = (4 + μ_eff/N) / (N + 4 +
    2 μ_eff/N)``, ``cs = (μ_eff + 2) / (N + μ_eff + 5)``, ``c1 = 2 / ((N + 1.3)² + μ_eff)``,
    ``cμ = min(1 - c1, 2 (μ_eff - 2 + 1/μ_eff) / ((N + 2)² + μ_eff))``, ``damps = 1 + 2 max(0,
    sqrt((μ_eff - 1)/(N + 1)) - 1) + cs``; the eigendecomposition is refreshed when
    ``counteval - eigeneval > λ / (c1 + cμ) / N / 10``.

    Args:
        mean: initial mean ``[N]``.
        sigma: initial step size.
        lam: population size λ (sets μ, weights and the learning rates).
        hsig_rule: ``"purecmaes"`` (current: ``|ps| / sqrt(1 - (1-cs)^(2 t/λ)) / chiN < 1.4 +
            2/(N+1)``) or ``"legacy"`` (older purecmaes, used by LSHADE-SPACMA:
            ``|ps|² / (1 - (1-cs)^(2 t/λ)) / N < 2 + 4/(N+1)``).

    Attributes:
        mean, sigma, pc, ps, C, B, D, invsqrtC: the CMA state (``D`` holds standard
        deviations, i.e. square roots of the eigenvalues of ``C``).
        counteval, eigeneval: evaluation counters of the eigendecomposition schedule.
        ok: False after an update produced a non-finite or non-positive-definite ``C``.
    """

    def __init__(self, mean: np.ndarray, sigma: float, lam: int, *, hsig_rule: str = "purecmaes") -> None:
        self.N = int(np.size(mean))
        if self.N < 1:
            msg = "CMAState: the mean must have at least one coordinate"
            raise ValueError(msg)
        if lam < 2:
            msg = f"CMAState: population size lam must be >= 2, got {lam}"
            raise ValueError(msg)
        if not (sigma > 0 and math.isfinite(sigma)):
            msg = f"CMAState: sigma must be a positive finite number, got {sigma}"
            raise ValueError(msg)
        if hsig_rule not in ("purecmaes", "legacy"):
            msg = f"CMAState: hsig_rule must be 'purecmaes' or 'legacy', got {hsig_rule!r}"
            raise ValueError(msg)
        self.hsig_rule = hsig_rule
        N = self.N
        self.mean = np.asarray(mean, dtype=np.float64).copy().ravel()
        self.sigma = float(sigma)
        self.set_population_size(lam, learning_rates=True)
        self.pc = np.zeros(N)
        self.ps = np.zeros(N)
        self.B = np.eye(N)
        self.D = np.ones(N)
        self.C = np.eye(N)
        self.invsqrtC = np.eye(N)
        self.eigeneval = 0
        self.counteval = 0
        self.chiN = N ** 0.5 * (1.0 - 1.0 / (4.0 * N) + 1.0 / (21.0 * N * N))
        self.ok = True

    def set_population_size(self, lam: int, learning_rates: bool = False) -> None:
        """Set λ and recompute μ, the weights and μ_eff (and the learning rates when asked).

        EA4eig calls this after each population reduction with ``learning_rates=False``.
        """
        N = self.N
        self.lam = int(lam)
        mu_real = self.lam / 2.0
        self.mu = int(math.floor(mu_real))
        w = math.log(mu_real + 0.5) - np.log(np.arange(1, self.mu + 1))
        self.weights = w / w.sum()
        self.mueff = float(self.weights.sum() ** 2 / np.sum(self.weights ** 2))
        if learning_rates:
            mueff = self.mueff
            self.cc = (4.0 + mueff / N) / (N + 4.0 + 2.0 * mueff / N)
            self.cs = (mueff + 2.0) / (N + mueff + 5.0)
            self.c1 = 2.0 / ((N + 1.3) ** 2 + mueff)
            self.cmu = min(1.0 - self.c1, 2.0 * (mueff - 2.0 + 1.0 / mueff) / ((N + 2.0) ** 2 + mueff))
            self.damps = 1.0 + 2.0 * max(0.0, math.sqrt((mueff - 1.0) / (N + 1.0)) - 1.0) + self.cs

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` samples ``mean + sigma * B (D ∘ z)``, ``z ~ N(0, I)`` -> ``[n, N]``."""
        Z = rng.standard_normal((n, self.N))
        return self.mean + self.sigma * (Z * self.D) @ self.B.T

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
