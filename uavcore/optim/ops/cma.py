"""CMA-ES (Hansen's ``purecmaes``) as embedded in the hybrids: the state, the update kernels
and the eigendecomposition schedule.

:class:`CMAState` holds the state and the constants; the updates run compiled
(:func:`cma_update` with the legacy ``hsig`` rule of LSHADE-SPACMA, :func:`purecmaes_update`
with the current rule for EA4eig). EBOwithCMAR's own CMA variant (different weights, damping
and schedule) is in :mod:`uavcore.optim.algorithms._ebo_kernels`. Products and the
eigendecomposition use :mod:`uavcore.optim.ops.linalg` (fixed summation order, the same bits on
every machine).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavcore.fpmath import log as fp_log
from uavcore.optim.ops.bounds import midpoint
from uavcore.optim.ops.linalg import matmul_nt, matmul_tn, matvec, sym_eig
from uavcore.optim.ops.rng import generator_from_handle

__all__ = [
    "CM_COUNTEVAL", "CM_EIGENEVAL", "CM_SIGMA", "CMAState",
    "cma_arrays", "cma_consts", "cma_paths", "cma_sample_midpoint", "cma_update", "eigen_due",
    "purecmaes_update",
]

CM_SIGMA = 0
"""``counters[CM_SIGMA]``: the step size."""
CM_COUNTEVAL = 1
"""``counters[CM_COUNTEVAL]``: evaluations counted by the CMA-ES."""
CM_EIGENEVAL = 2
"""``counters[CM_EIGENEVAL]``: ``counteval`` at the last eigendecomposition."""

# The kernels take the CMA-ES state as plain tuples (records built by cma_arrays, cma_paths and
# cma_consts, unpacked by name in each kernel): Numba passes them as cheaply as separate arrays.


@nb.njit(cache=True)
def cma_update(X_sorted, lam, counteval, cma):
    """Hansen's ``purecmaes`` update with LSHADE-SPACMA's legacy ``hsig`` rule, in place on
    ``cma`` (:func:`cma_arrays`), after ``set_population_size(lam)``: ``μ = ⌊λ/2⌋`` log
    weights from ``X_sorted`` (best first); ``counteval`` is the run's evaluation count.

    Returns ``ok`` (False when the new covariance is not finite / positive definite; the
    eigensystem is then left unchanged).
    """
    mean, pc, ps, C, B, Dv, invsqrtC, cm, consts = cma
    N = mean.shape[0]
    cc, cs, c1, cmu, damps, chiN = consts[0], consts[1], consts[2], consts[3], consts[4], consts[5]
    mu_real = lam / 2.0
    mu = int(math.floor(mu_real))
    w = np.empty(mu)
    for i in range(mu):
        w[i] = math.log(mu_real + 0.5) - math.log(i + 1.0)
    w /= w.sum()
    mueff = w.sum() ** 2 / np.sum(w * w)
    sigma = cm[CM_SIGMA]
    cm[CM_COUNTEVAL] = counteval
    xold = mean.copy()
    for j in range(N):
        s = 0.0
        for i in range(mu):
            s += w[i] * X_sorted[i, j]
        mean[j] = s
    y = (mean - xold) / sigma
    a = math.sqrt(cs * (2.0 - cs) * mueff)
    ps[:] = (1.0 - cs) * ps + a * matvec(invsqrtC, y)
    den2 = max(1.0 - (1.0 - cs) ** (2.0 * counteval / lam), 1e-300)
    hsig = 1.0 if np.sum(ps * ps) / den2 / N < 2.0 + 4.0 / (N + 1.0) else 0.0
    pc[:] = (1.0 - cc) * pc + hsig * math.sqrt(cc * (2.0 - cc) * mueff) * y
    art = np.empty((mu, N))
    for i in range(mu):
        for j in range(N):
            art[i, j] = (X_sorted[i, j] - xold[j]) / sigma
    wart = art * w.reshape(mu, 1)
    rank_mu = matmul_tn(wart, art)
    old = (1.0 - c1 - cmu) + c1 * (1.0 - hsig) * cc * (2.0 - cc)
    for i in range(N):
        for j in range(N):
            C[i, j] = old * C[i, j] + c1 * pc[i] * pc[j] + cmu * rank_mu[i, j]
    sigma *= math.exp((cs / damps) * (math.sqrt(np.sum(ps * ps)) / chiN - 1.0))
    cm[CM_SIGMA] = sigma
    ok = True
    if eigen_due(counteval, cm[CM_EIGENEVAL], lam, c1, cmu, N):
        cm[CM_EIGENEVAL] = counteval
        Cs = np.empty((N, N))
        finite = math.isfinite(sigma)
        for i in range(N):
            for j in range(N):
                Cs[i, j] = C[i, j] if j >= i else C[j, i]
                if not math.isfinite(Cs[i, j]):
                    finite = False
        if not finite:
            return False
        ev, Bn = sym_eig(Cs)
        for i in range(N):
            if not (ev[i] > 0.0):
                return False
        C[:] = Cs
        B[:] = Bn
        for i in range(N):
            Dv[i] = math.sqrt(ev[i])
        invsqrtC[:] = matmul_nt(Bn / Dv.reshape(1, N), Bn)
    return ok


@nb.njit(cache=True)
def purecmaes_update(mean, sigma, paths, consts, X_best, weights, mueff, counteval, lam, decompose):
    """Hansen's ``purecmaes`` update (current ``hsig`` rule) as one kernel, for EA4eig's
    per-generation CMA-ES step (``paths``: :func:`cma_paths`, updated in place; ``consts``:
    :func:`cma_consts`): the new mean from the ``mu = len(weights)``
    best rows, ``ps`` via ``C^{-1/2}``, ``hsig``, ``pc``, the rank-one and rank-μ update of
    ``C`` and the step size; when ``decompose`` the eigendecomposition of the symmetrised
    ``C`` (refused, leaving ``B``, ``Dv``, ``invsqrtC`` and the unsymmetrised ``C`` as they
    are, when ``C`` or σ is not finite or ``C`` not positive definite). ``ps``, ``pc``,
    ``C``, ``B``, ``Dv`` and ``invsqrtC`` are updated in place.

    Returns:
        ``(mean, sigma, ok)``; ``ok`` is the outcome of the decomposition (True when none ran).
    """
    ps, pc, C, B, Dv, invsqrtC = paths
    cc, cs, c1, cmu, damps, chi_n = consts
    n = mean.shape[0]
    mu = weights.shape[0]
    xold = mean
    new = np.zeros(n)
    for j in range(mu):
        for k in range(n):
            new[k] += weights[j] * X_best[j, k]
    y = (new - xold) / sigma
    a = math.sqrt(cs * (2.0 - cs) * mueff)
    iy = matvec(invsqrtC, y)
    nps = 0.0
    for k in range(n):
        ps[k] = (1.0 - cs) * ps[k] + a * iy[k]
        nps += ps[k] * ps[k]
    nps = math.sqrt(nps)
    den2 = max(1.0 - (1.0 - cs) ** (2.0 * counteval / lam), 1e-300)
    hsig = 1.0 if nps / math.sqrt(den2) / chi_n < 1.4 + 2.0 / (n + 1.0) else 0.0
    b = hsig * math.sqrt(cc * (2.0 - cc) * mueff)
    for k in range(n):
        pc[k] = (1.0 - cc) * pc[k] + b * y[k]
    art = np.empty((mu, n))
    wa = np.empty((mu, n))
    for j in range(mu):
        for k in range(n):
            art[j, k] = (X_best[j, k] - xold[k]) / sigma
            wa[j, k] = art[j, k] * weights[j]
    R = matmul_tn(wa, art)
    keep = (1.0 - hsig) * cc * (2.0 - cc)
    for r in range(n):
        for q in range(n):
            C[r, q] = ((1.0 - c1 - cmu) * C[r, q] + c1 * (pc[r] * pc[q] + keep * C[r, q]) + cmu * R[r, q])
    sigma *= math.exp((cs / damps) * (nps / chi_n - 1.0))
    if not decompose:
        return new, sigma, True
    S = C.copy()
    for r in range(n):
        for q in range(r):
            S[r, q] = C[q, r]
    for r in range(n):
        for q in range(n):
            if not math.isfinite(S[r, q]):
                return new, sigma, False
    if not math.isfinite(sigma):
        return new, sigma, False
    ev_, V = sym_eig(S)
    if not np.all(ev_ > 0):
        return new, sigma, False
    C[:, :] = S
    B[:, :] = V
    for k in range(n):
        Dv[k] = math.sqrt(ev_[k])
    BV = np.empty((n, n))
    for r in range(n):
        for k in range(n):
            BV[r, k] = V[r, k] / Dv[k]
    invsqrtC[:, :] = matmul_nt(BV, V)
    return new, sigma, True


@nb.njit(cache=True)
def cma_sample_midpoint(h, n, mean, sigma, B, Dv, old, lo, hi):
    """``n`` CMA-ES samples ``mean + sigma B (Dv ∘ z)``, ``z ~ N(0, I)``
    (as :meth:`CMAState.sample`), each coordinate outside the box repaired
    to the midpoint with the same coordinate of ``old[j]`` (EA4eig: the previous CMA
    generation's j-th sample)."""
    rng = generator_from_handle(h)
    d = mean.shape[0]
    Z = np.empty((n, d))
    for j in range(n):
        for k in range(d):
            Z[j, k] = rng.standard_normal() * Dv[k]
    S = matmul_nt(Z, B)
    for j in range(n):
        for k in range(d):
            S[j, k] = midpoint(mean[k] + sigma * S[j, k], old[j, k], lo[k], hi[k])
    return S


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

    The update itself runs compiled (:func:`cma_update`, :func:`purecmaes_update`).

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
        w = math.log(mu_real + 0.5) - fp_log(np.arange(1, self.mu + 1))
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
        return self.mean + self.sigma * matmul_nt(Z * self.D, self.B)


@nb.njit(cache=True)
def eigen_due(counteval, eigeneval, lam, c1, cmu, N):
    """``purecmaes``'s lazy eigendecomposition schedule: refresh ``B, D`` when
    ``counteval - eigeneval > lam / (c1 + cmu) / N / 10``."""
    return counteval - eigeneval > lam / (c1 + cmu) / N / 10.0


def cma_arrays(state: CMAState) -> tuple:
    """The record ``(mean, pc, ps, C, B, D, invsqrtC, counters, consts)`` of ``state`` for
    :func:`cma_update`: the arrays are shared, not copied; ``counters`` (indices ``CM_*``)
    start at ``(sigma, 0, 0)``; ``consts`` is :func:`cma_consts`."""
    return (state.mean, state.pc, state.ps, state.C, state.B, state.D, state.invsqrtC,
            np.array([state.sigma, 0.0, 0.0]), cma_consts(state))


def cma_paths(state: CMAState) -> tuple:
    """The record ``(ps, pc, C, B, D, invsqrtC)`` of ``state`` for :func:`purecmaes_update`
    (shared arrays, updated in place)."""
    return (state.ps, state.pc, state.C, state.B, state.D, state.invsqrtC)


def cma_consts(state: CMAState) -> tuple:
    """The record ``(cc, cs, c1, cmu, damps, chiN)`` of ``state``: learning rates, damping and
    ``E|N(0, I)|``."""
    return (state.cc, state.cs, state.c1, state.cmu, state.damps, state.chiN)
