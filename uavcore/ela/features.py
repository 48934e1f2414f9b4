"""The six classical ELA feature sets, vectorised in NumPy/SciPy (plus two Numba kernels).

Sets and names follow R ``flacco`` / Python ``pflacco`` (46 features)::

    ela_distr (3)  skewness, kurtosis, number_of_peaks
    ela_meta  (9)  lin_simple.{adj_r2, intercept, coef.min, coef.max, coef.max_by_min},
                   lin_w_interact.adj_r2, quad_simple.{adj_r2, cond}, quad_w_interact.adj_r2
    disp     (16)  {ratio,diff}_{mean,median}_{02,05,10,25}
    nbc       (5)  nn_nb.{sd_ratio, mean_ratio, cor}, dist_ratio.coeff_var, nb_fitness.cor
    pca       (8)  expl_var.{cov,cor}_{x,init}, expl_var_PC1.{cov,cor}_{x,init}
    ic        (5)  h_max, eps_s, eps_max, eps_ratio, m0

Definitions are those of pflacco 1.2.2 with these documented differences (all suites in
this project are computed with this module, so they are comparable with each other; do not
mix them with published feature tables):

* ``ela_meta.lin_simple.coef.*`` are of the absolute coefficients (as flacco and pflacco).
* ``ela_meta.*.adj_r2``: ``adj_r2="flacco"`` (default) uses R flacco's
  ``calculateAdjustedR2`` (``n = df.residual``, ``p = rank``); ``"pflacco"`` uses
  ``1 - (1 - R²)(N - 1)/(N - k - 1)`` as pflacco does. The least-squares fits are the same.
* ``ela_distr.number_of_peaks``: as pflacco (SciPy Gaussian KDE with Scott's rule on 512
  points; a "mode mass" of mean density + width above 0.1), which counts the KDE's modes;
  R flacco uses a Sheather-Jones bandwidth, so counts can differ from R.
* ``nbc``: ties between equally distant better neighbours go to the lowest index (pflacco
  draws from the global NumPy RNG); the best point's missing nearest-better distance is its
  nearest-neighbour distance (as flacco); ``ic``: the tour start is drawn from the given seed.
* ``ic.eps_max`` / ``ic.eps_ratio`` are pflacco's ``ic_eps.max`` / ``ic.eps_ration``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import linalg
from scipy.spatial.distance import pdist
from scipy.stats import gaussian_kde

from uavcore.ela import _kernels as K
from uavcore.errors import InvalidOptionError
from uavcore.rng import SeedLike, as_generator

__all__ = [
    "FEATURE_NAMES",
    "FEATURE_SETS",
    "FEATURE_VERSION",
    "IC_EPSILON",
    "compute_features",
    "dispersion",
    "ela_distr",
    "ela_meta",
    "information_content",
    "nbc",
    "pca",
]

FEATURE_VERSION = "ela-v1"
"""Bumped whenever a feature definition changes (part of every cache key)."""

DISP_QUANTILES = (0.02, 0.05, 0.10, 0.25)
IC_EPSILON = np.insert(10.0 ** np.linspace(-5, 15, 1000), 0, 0.0)
"""flacco's default ``ic.epsilon`` grid: 0 and 1000 log-spaced values in [1e-5, 1e15]."""

_BLOCK = 512  # rows per block of the distance computations (512 x 7500 doubles = 30 MB)


def _check_xy(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    X = np.ascontiguousarray(X, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64).ravel()
    if X.ndim != 2:
        msg = f"X must be a 2-D sample (n, dim), got shape {X.shape}"
        raise InvalidOptionError(msg)
    if y.shape[0] != X.shape[0]:
        msg = f"y has {y.shape[0]} values but X has {X.shape[0]} rows"
        raise InvalidOptionError(msg)
    if X.shape[0] < 4:
        msg = f"ELA features need at least 4 observations, got {X.shape[0]}"
        raise InvalidOptionError(msg)
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
        msg = "X and y must be finite (normalise or drop infinite objective values first)"
        raise InvalidOptionError(msg)
    return X, y


# --------------------------------------------------------------------------- ela_distr
def ela_distr(X: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Distribution of the objective values: skewness and kurtosis (type 3, as e1071/flacco)
    and the number of peaks of a kernel density estimate.

    Args:
        X: ``(n, d)`` sample (only its size is used).
        y: ``(n,)`` objective values.
    """
    X, y = _check_xy(X, y)
    n = y.size
    c = y - y.mean()
    m2 = float(c @ c)
    if m2 == 0.0:
        return {"ela_distr.skewness": math.nan, "ela_distr.kurtosis": math.nan,
                "ela_distr.number_of_peaks": math.nan}
    skew = math.sqrt(n) * float(np.sum(c**3)) / m2**1.5 * (1 - 1 / n) ** 1.5
    kurt = n * float(np.sum(c**4)) / m2**2 * (1 - 1 / n) ** 2 - 3
    kde = gaussian_kde(y)
    cf = float(kde.covariance_factor())
    pos = np.linspace(y.min() - 3 * cf, y.max() + 3 * cf, 512)
    d = kde(pos)
    inner = np.arange(1, d.size - 2)
    mins = inner[(d[inner] < d[inner - 1]) & (d[inner] < d[inner + 1])]
    bounds = np.concatenate([[0], mins, [d.size]])
    peaks = 0
    for a, b1 in zip(bounds[:-1], bounds[1:]):
        b = int(b1) - 1
        # pflacco's "mode mass" (mean density + width, kept for comparability): with the 0.1
        # threshold this counts the modes of the kernel density estimate
        mass = float(d[a:b].mean()) + abs(pos[a] - pos[b]) if b > a else 0.0
        peaks += mass > 0.1
    return {"ela_distr.skewness": skew, "ela_distr.kurtosis": kurt, "ela_distr.number_of_peaks": float(peaks)}


# --------------------------------------------------------------------------- ela_meta
def _solve_ls(Z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, int]:
    """Least squares via the Cholesky factor of the (standardised) normal equations - 5-10x
    faster than a pivoted QR for the 1,831-column interaction model - falling back to the
    rank-revealing pivoted QR when the Gram matrix is numerically singular."""
    G = Z.T @ Z
    try:
        c, low = linalg.cho_factor(G, check_finite=False)
        d = np.diag(c)
        if d.min() > 1e-7 * d.max():
            return linalg.cho_solve((c, low), Z.T @ y, check_finite=False), Z.shape[1]
    except linalg.LinAlgError:
        pass
    coef, _, rank, _ = linalg.lstsq(Z, y, lapack_driver="gelsy", check_finite=False)
    return coef, int(rank)


def _lstsq_r2(A: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float, int]:
    """OLS of ``y`` on ``[1, A]``; returns (coefficients incl. intercept, R², rank).

    Columns are centred and scaled before the (pivoted QR) solve, then mapped back.
    """
    mu = A.mean(axis=0)
    sd = A.std(axis=0)
    sd[sd == 0] = 1.0
    Z = np.empty((A.shape[0], A.shape[1] + 1))
    Z[:, 0] = 1.0
    np.subtract(A, mu, out=Z[:, 1:])
    Z[:, 1:] /= sd
    coef, rank = _solve_ls(Z, y)
    resid = y - Z @ coef
    yc = y - y.mean()
    ss_tot = float(yc @ yc)
    r2 = 1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else math.nan
    b = coef[1:] / sd
    b0 = coef[0] - float(b @ mu)
    return np.concatenate([[b0], b]), r2, int(rank)


def _adj_r2(r2: float, n: int, k: int, rank: int, formula: str) -> float:
    if formula == "flacco":  # R flacco calculateAdjustedR2: n = df.residual, p = rank
        nr = n - rank
        den = nr - rank - 1
    else:  # pflacco / textbook with k regressors
        nr = n
        den = n - k - 1
    return 1.0 - (1.0 - r2) * (nr - 1) / den if den > 0 else math.nan


def _pairwise(A: np.ndarray) -> np.ndarray:
    iu, ju = np.triu_indices(A.shape[1], 1)
    return A[:, iu] * A[:, ju]


def ela_meta(X: np.ndarray, y: np.ndarray, *, adj_r2: str = "flacco") -> dict[str, float]:
    """Linear and quadratic regression meta-models (adjusted R², coefficients, condition).

    Args:
        X: ``(n, d)`` sample.
        y: ``(n,)`` objective values.
        adj_r2: ``"flacco"`` (R flacco's formula, default) or ``"pflacco"``.
    """
    if adj_r2 not in ("flacco", "pflacco"):
        msg = f"adj_r2 must be 'flacco' or 'pflacco', got {adj_r2!r}"
        raise InvalidOptionError(msg)
    X, y = _check_xy(X, y)
    n, d = X.shape
    out: dict[str, float] = {}
    coef, r2, rank = _lstsq_r2(X, y)
    lc = np.abs(coef[1:])
    out["ela_meta.lin_simple.adj_r2"] = _adj_r2(r2, n, d, rank, adj_r2)
    out["ela_meta.lin_simple.intercept"] = float(coef[0])
    out["ela_meta.lin_simple.coef.min"] = float(lc.min())
    out["ela_meta.lin_simple.coef.max"] = float(lc.max())
    out["ela_meta.lin_simple.coef.max_by_min"] = float(lc.max() / lc.min()) if lc.min() != 0 else math.nan
    A = np.hstack([X, _pairwise(X)])
    _, r2, rank = _lstsq_r2(A, y)
    out["ela_meta.lin_w_interact.adj_r2"] = _adj_r2(r2, n, A.shape[1], rank, adj_r2)
    Q = np.hstack([X, X * X])
    coef, r2, rank = _lstsq_r2(Q, y)
    out["ela_meta.quad_simple.adj_r2"] = _adj_r2(r2, n, Q.shape[1], rank, adj_r2)
    qa = np.abs(coef[1 + d:])
    out["ela_meta.quad_simple.cond"] = float(qa.max() / qa.min()) if qa.min() > 0 else math.nan
    A = np.hstack([Q, _pairwise(Q)])
    _, r2, rank = _lstsq_r2(A, y)
    out["ela_meta.quad_w_interact.adj_r2"] = _adj_r2(r2, n, A.shape[1], rank, adj_r2)
    return out


# --------------------------------------------------------------------------- disp
def dispersion(X: np.ndarray, y: np.ndarray, *, quantiles: tuple[float, ...] = DISP_QUANTILES,
               full_stats: tuple[float, float] | None = None) -> dict[str, float]:
    """Dispersion of the best samples: mean/median pairwise distance among the points with
    ``y`` below the ``q``-quantile, as ratio to and difference from the whole sample's.

    Args:
        X: ``(n, d)`` sample.
        y: ``(n,)`` objective values (minimised).
        quantiles: the fractions q.
        full_stats: precomputed (mean, median) of the whole sample's non-zero distances
            (they depend on X only; reuse them for many objectives on one sample).
    """
    X, y = _check_xy(X, y)
    if full_stats is None:
        full_stats = sample_distance_stats(X)
    mean_all, med_all = full_stats
    qv = np.quantile(y, quantiles)
    means, meds = [], []
    for q in qv:
        dq = pdist(X[y < q])
        dq = dq[dq != 0]
        means.append(float(dq.mean()) if dq.size else math.nan)
        meds.append(float(np.median(dq)) if dq.size else math.nan)
    out: dict[str, float] = {}
    tags = [f"{round(q * 100):02d}" for q in quantiles]
    for t, m in zip(tags, means):
        out[f"disp.ratio_mean_{t}"] = m / mean_all
    for t, m in zip(tags, meds):
        out[f"disp.ratio_median_{t}"] = m / med_all
    for t, m in zip(tags, means):
        out[f"disp.diff_mean_{t}"] = m - mean_all
    for t, m in zip(tags, meds):
        out[f"disp.diff_median_{t}"] = m - med_all
    return out


def sample_distance_stats(X: np.ndarray) -> tuple[float, float]:
    """(mean, median) of all non-zero pairwise Euclidean distances of the rows of X."""
    dall = pdist(np.asarray(X, dtype=np.float64))
    dall = dall[dall != 0]
    return float(dall.mean()), float(np.median(dall))


# --------------------------------------------------------------------------- neighbours
def _neighbours(X: np.ndarray, y: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Blocked exact search: ``(knn[n, k], near_dist[n], nb_idx[n], nb_dist[n])``.

    ``knn`` lists the k nearest points (self first), ``near_dist`` the distance to the
    nearest other point, ``nb_idx``/``nb_dist`` the nearest strictly better point (or, if
    none is better, the nearest other point with equal y; -1 / NaN when none).
    """
    n = X.shape[0]
    k = min(k, n)
    sq = np.einsum("ij,ij->i", X, X)
    knn = np.empty((n, k), dtype=np.int64)
    near = np.empty(n)
    nb_idx = np.full(n, -1, dtype=np.int64)
    nb_dist = np.full(n, np.nan)
    cols = np.arange(n)
    for a in range(0, n, _BLOCK):
        b = min(n, a + _BLOCK)
        rows = np.arange(a, b)
        D2 = sq[a:b, None] + sq[None, :] - 2.0 * (X[a:b] @ X.T)
        np.maximum(D2, 0.0, out=D2)
        D2[rows - a, rows] = -1.0  # self first in the k-NN list
        part = np.argpartition(D2, k - 1, axis=1)[:, :k] if k < n else np.tile(cols, (b - a, 1))
        pd_ = np.take_along_axis(D2, part, axis=1)
        knn[a:b] = np.take_along_axis(part, np.argsort(pd_, axis=1, kind="stable"), axis=1)
        D2[rows - a, rows] = np.inf
        near[a:b] = np.sqrt(D2.min(axis=1))
        yb = y[a:b, None]
        better = np.where(y[None, :] < yb, D2, np.inf)
        j = np.argmin(better, axis=1)
        ok = np.isfinite(better[rows - a, j])
        equal = np.where((y[None, :] == yb), D2, np.inf)
        je = np.argmin(equal, axis=1)
        oke = ~ok & np.isfinite(equal[rows - a, je])
        sel = np.where(ok, j, je)
        have = ok | oke
        nb_idx[a:b][have] = sel[have]
    have = nb_idx >= 0
    nb_dist[have] = np.sqrt(np.sum((X[have] - X[nb_idx[have]]) ** 2, axis=1))
    # exact nearest distances for the reported values (the blocked expansion is only used to rank)
    near = np.sqrt(np.sum((X - X[knn[:, 1]]) ** 2, axis=1)) if k > 1 else near
    return knn, near, nb_idx, nb_dist


def _nan_std(v: np.ndarray) -> float:
    v = v[np.isfinite(v)]
    return float(v.std(ddof=1)) if v.size > 1 else math.nan


def _nan_corr(a: np.ndarray, b: np.ndarray) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 2:
        return math.nan
    a, b = a[ok] - a[ok].mean(), b[ok] - b[ok].mean()
    den = math.sqrt(float(a @ a) * float(b @ b))
    return float(a @ b) / den if den > 0 else math.nan


def nbc(X: np.ndarray, y: np.ndarray, *, _nb: tuple[np.ndarray, ...] | None = None) -> dict[str, float]:
    """Nearest-better clustering features (Kerschke et al. 2015).

    Args:
        X: ``(n, d)`` sample.
        y: ``(n,)`` objective values (minimised).
    """
    X, y = _check_xy(X, y)
    _, near, nb_idx, nb_dist = _nb if _nb is not None else _neighbours(X, y, 2)
    to_me = np.bincount(nb_idx[nb_idx >= 0], minlength=X.shape[0]).astype(np.float64)
    nb_dist = np.where(np.isnan(nb_dist), near, nb_dist)  # the best point: its nearest neighbour (as flacco)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = near / nb_dist
    rm = float(np.mean(ratio[np.isfinite(ratio)]))
    return {
        "nbc.nn_nb.sd_ratio": _nan_std(near) / _nan_std(nb_dist),
        "nbc.nn_nb.mean_ratio": float(near.mean()) / float(nb_dist.mean()),
        "nbc.nn_nb.cor": _nan_corr(near, nb_dist),
        "nbc.dist_ratio.coeff_var": _nan_std(ratio) / rm,
        "nbc.nb_fitness.cor": _nan_corr(to_me, y),
    }


# --------------------------------------------------------------------------- pca
def pca(X: np.ndarray, y: np.ndarray, *, prop: float = 0.9) -> dict[str, float]:
    """Principal-component features of the sample (``x``) and of ``[X, y]`` (``init``),
    on the covariance and the correlation matrix.

    Args:
        X: ``(n, d)`` sample.
        y: ``(n,)`` objective values.
        prop: explained-variance proportion for ``expl_var.*`` (fraction of components needed).
    """
    X, y = _check_xy(X, y)
    out: dict[str, float] = {}
    for tag, M in (("x", X), ("init", np.column_stack([X, y]))):
        for kind in ("cov", "cor"):
            A = M
            if kind == "cor":
                sd = M.std(axis=0, ddof=1)
                sd[sd == 0] = 1.0
                A = (M - M.mean(axis=0)) / sd
            ev = np.sort(np.linalg.eigvalsh(np.cov(A, rowvar=False)))[::-1]
            ev = np.maximum(ev, 0.0)
            cum = np.cumsum(ev) / ev.sum()
            out[f"pca.expl_var.{kind}_{tag}"] = float(np.argmax(cum >= prop - 1e-12) + 1) / A.shape[1]
            out[f"pca.expl_var_PC1.{kind}_{tag}"] = float(ev[0] / ev.sum())
    order = ["pca.expl_var.cov_x", "pca.expl_var.cor_x", "pca.expl_var.cov_init", "pca.expl_var.cor_init",
             "pca.expl_var_PC1.cov_x", "pca.expl_var_PC1.cor_x", "pca.expl_var_PC1.cov_init",
             "pca.expl_var_PC1.cor_init"]
    return {k: out[k] for k in order}


# --------------------------------------------------------------------------- ic
def information_content(X: np.ndarray, y: np.ndarray, *, seed: SeedLike = 0, start: int | None = None,
                        epsilon: np.ndarray = IC_EPSILON, settling: float = 0.05, info: float = 0.5,
                        neighbourhood: int = 20,
                        _knn: np.ndarray | None = None) -> dict[str, float]:
    """Information-content features (Muñoz et al. 2015) along a nearest-neighbour tour.

    Args:
        X: ``(n, d)`` sample.
        y: ``(n,)`` objective values.
        seed: draws the tour's start point (ignored when ``start`` is given).
        start: index of the tour's first point.
        epsilon: the ``eps`` grid (must contain 0).
        settling: threshold of ``H`` for ``eps_s``; ``info``: fraction of ``M0`` for ``eps_ratio``.
        neighbourhood: size of the candidate lists of the tour (does not change the tour).
    """
    X, y = _check_xy(X, y)
    eps = np.unique(np.asarray(epsilon, dtype=np.float64))
    if eps[0] != 0.0 or eps[0] < 0:
        msg = "epsilon must contain 0 and no negative values"
        raise InvalidOptionError(msg)
    n = X.shape[0]
    if start is None:
        start = int(as_generator(seed).integers(n))
    if not 0 <= start < n:
        msg = f"start must be an index 0..{n - 1}, got {start}"
        raise InvalidOptionError(msg)
    knn = _knn if _knn is not None else _neighbours(X, y, neighbourhood)[0]
    order = np.empty(n, dtype=np.int64)
    steps = np.empty(n - 1)
    K.nn_tour(X, np.ascontiguousarray(knn), int(start), order, steps)
    dy = np.diff(y[order])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(steps > 0, dy / np.where(steps > 0, steps, 1.0), np.sign(dy) * np.inf)
    H = np.empty(eps.size)
    M = np.empty(eps.size)
    K.ic_entropy(ratio, eps, H, M)
    hs = eps[H < settling]
    m0 = float(M[0])
    er = eps[M > info * m0]
    with np.errstate(divide="ignore"):
        return {
            "ic.h_max": float(H.max()),
            "ic.eps_s": float(np.log10(hs.min())) if hs.size else math.nan,
            "ic.eps_max": float(np.median(eps[H == H.max()])),
            "ic.eps_ratio": float(np.log10(er.max())) if er.size else math.nan,
            "ic.m0": m0,
        }


# --------------------------------------------------------------------------- all sets
FEATURE_SETS: dict[str, Callable[..., dict[str, float]]] = {
    "ela_distr": ela_distr, "ela_meta": ela_meta, "disp": dispersion, "nbc": nbc, "pca": pca,
    "ic": information_content,
}
"""The six feature sets by name."""


def compute_features(X: np.ndarray, y: np.ndarray, *, sets: tuple[str, ...] = tuple(FEATURE_SETS),
                     seed: SeedLike = 0, adj_r2: str = "flacco",
                     full_stats: tuple[float, float] | None = None) -> dict[str, float]:
    """All requested feature sets of one sample, sharing the neighbour search.

    Args:
        X: ``(n, d)`` sample.
        y: ``(n,)`` objective values (normalise them first for cross-problem comparisons).
        sets: names from :data:`FEATURE_SETS`.
        seed: seed of the information-content tour start.
        adj_r2: ``ela_meta`` adjusted-R² formula (``"flacco"`` or ``"pflacco"``).
        full_stats: see :func:`dispersion`.

    Returns:
        ``{feature name: value}`` in the canonical order of the sets (NaN where undefined).
    """
    unknown = [s for s in sets if s not in FEATURE_SETS]
    if unknown:
        msg = f"unknown feature set(s) {', '.join(unknown)}; valid: {', '.join(FEATURE_SETS)}"
        raise InvalidOptionError(msg)
    X, y = _check_xy(X, y)
    nb = _neighbours(X, y, 20) if ("nbc" in sets or "ic" in sets) else None
    out: dict[str, float] = {}
    for s in FEATURE_SETS:
        if s not in sets:
            continue
        if s == "ela_meta":
            out.update(ela_meta(X, y, adj_r2=adj_r2))
        elif s == "disp":
            out.update(dispersion(X, y, full_stats=full_stats))
        elif s == "nbc":
            out.update(nbc(X, y, _nb=nb))
        elif s == "ic":
            out.update(information_content(X, y, seed=seed, _knn=nb[0] if nb else None))
        else:
            out.update(FEATURE_SETS[s](X, y))
    return out


FEATURE_NAMES: tuple[str, ...] = (
    "ela_distr.skewness", "ela_distr.kurtosis", "ela_distr.number_of_peaks",
    "ela_meta.lin_simple.adj_r2", "ela_meta.lin_simple.intercept", "ela_meta.lin_simple.coef.min",
    "ela_meta.lin_simple.coef.max", "ela_meta.lin_simple.coef.max_by_min", "ela_meta.lin_w_interact.adj_r2",
    "ela_meta.quad_simple.adj_r2", "ela_meta.quad_simple.cond", "ela_meta.quad_w_interact.adj_r2",
    *[f"disp.{a}_{b}_{q}" for a in ("ratio", "diff") for b in ("mean", "median") for q in ("02", "05", "10", "25")],
    "nbc.nn_nb.sd_ratio", "nbc.nn_nb.mean_ratio", "nbc.nn_nb.cor", "nbc.dist_ratio.coeff_var", "nbc.nb_fitness.cor",
    "pca.expl_var.cov_x", "pca.expl_var.cor_x", "pca.expl_var.cov_init", "pca.expl_var.cor_init",
    "pca.expl_var_PC1.cov_x", "pca.expl_var_PC1.cor_x", "pca.expl_var_PC1.cov_init", "pca.expl_var_PC1.cor_init",
    "ic.h_max", "ic.eps_s", "ic.eps_max", "ic.eps_ratio", "ic.m0",
)
"""All 46 feature names in canonical order."""
