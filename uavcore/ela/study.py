"""The landscape study: features of many problems (cached, in parallel), feature selection,
normalisation, embeddings (PCA, t-SNE, UMAP) and the comparison figure.

Protocol (one :class:`ELAConfig` for every suite, so all are computed by the same code):

1. sample ``n = samples_per_dim x dim`` points uniformly in the unit cube with
   ``Generator(seed)`` - the same design for every problem of a dimension (common random
   numbers) - and map them affinely to the problem's box (pflacco's
   ``create_initial_sample(sample_type="random")`` equivalent);
2. evaluate the problem; normalise ``y`` per problem by min-max over the sample,
   ``y' = (y - min y) / (max y - min y)`` (the study's objective normalisation);
3. compute the features on ``(X', y')`` where ``X'`` is the sample in the unit cube
   (``x_scaling="unit"``, default: makes the UAV box - metres and radians - comparable
   with BBOB's [-5, 5] and CEC's [-100, 100]) or in the problem's own box (``"box"``).
"""

from __future__ import annotations

import contextlib
import csv
import functools
import hashlib
import json
import math
import os
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.ela.features import FEATURE_NAMES, FEATURE_SETS, FEATURE_VERSION, compute_features, sample_distance_stats
from uavcore.ela.problems import ProblemRef
from uavcore.errors import InvalidOptionError
from uavcore.rng import as_generator

__all__ = [
    "ELAConfig",
    "FeatureRow",
    "compute_all",
    "ela_cache_dir",
    "embed",
    "feature_matrix",
    "nearest_reference",
    "plot_embeddings",
    "problem_features",
    "sample_problem",
    "select_features",
    "standardise",
    "write_features_csv",
]


@dataclass(frozen=True)
class ELAConfig:
    """Settings shared by every problem of a study (all part of the cache key).

    Attributes:
        samples_per_dim: sample size per dimension (the study: 250).
        seed: seed of the sample design and of the information-content tour start.
        x_scaling: ``"unit"`` (features on the sample mapped to [0, 1]^d) or ``"box"``.
        adj_r2: ``ela_meta`` adjusted-R² formula, ``"flacco"`` or ``"pflacco"``.
        sets: feature sets to compute.
    """

    samples_per_dim: int = 250
    seed: int = 2501
    x_scaling: str = "unit"
    adj_r2: str = "flacco"
    sets: tuple[str, ...] = tuple(FEATURE_SETS)

    def __post_init__(self) -> None:
        if self.samples_per_dim < 2:
            msg = f"samples_per_dim must be >= 2, got {self.samples_per_dim}"
            raise InvalidOptionError(msg)
        if self.x_scaling not in ("unit", "box"):
            msg = f"x_scaling must be 'unit' or 'box', got {self.x_scaling!r}"
            raise InvalidOptionError(msg)
        if self.adj_r2 not in ("flacco", "pflacco"):
            msg = f"adj_r2 must be 'flacco' or 'pflacco', got {self.adj_r2!r}"
            raise InvalidOptionError(msg)
        bad = [s for s in self.sets if s not in FEATURE_SETS]
        if bad:
            msg = f"unknown feature set(s) {', '.join(bad)}; valid: {', '.join(FEATURE_SETS)}"
            raise InvalidOptionError(msg)

    @property
    def tag(self) -> str:
        """Cache folder name: feature version plus a hash of the settings."""
        blob = json.dumps(asdict(self), sort_keys=True).encode()
        return f"{FEATURE_VERSION}-n{self.samples_per_dim}-s{self.seed}-{hashlib.sha1(blob).hexdigest()[:8]}"


@dataclass
class FeatureRow:
    """Features of one problem plus what is needed to interpret them.

    Attributes:
        ref: the problem.
        features: ``{name: value}`` (NaN where undefined).
        y_min, y_max: raw objective range of the sample (the min-max normalisation).
        seconds: feature computation time (cached rows keep the original time).
        cached: whether the row came from the cache.
    """

    ref: ProblemRef
    features: dict[str, float]
    y_min: float
    y_max: float
    seconds: float
    cached: bool = field(default=False)

    def to_json(self) -> dict[str, Any]:
        """JSON-friendly dict (NaN/inf as strings)."""
        return {"ref": asdict(self.ref), "features": {k: _num(v) for k, v in self.features.items()},
                "y_min": _num(self.y_min), "y_max": _num(self.y_max), "seconds": self.seconds}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> FeatureRow:
        """Inverse of :meth:`to_json`."""
        return cls(ProblemRef(**d["ref"]), {k: float(v) for k, v in d["features"].items()},
                   float(d["y_min"]), float(d["y_max"]), float(d["seconds"]), cached=True)


def _num(v: float) -> float | str:
    v = float(v)
    return v if math.isfinite(v) else str(v)


def ela_cache_dir(root: str | os.PathLike[str] | None = None) -> Path:
    """Feature cache root: ``root``, ``$UAVCORE_CACHE_DIR/ela`` or ``~/.cache/uavcore/ela``."""
    if root is not None:
        return Path(root)
    from uavcore.suite import cache_dir

    return cache_dir().parent / "ela"


# --------------------------------------------------------------------------- one problem
def _unit_design(n: int, dim: int, seed: int) -> np.ndarray:
    return as_generator(np.random.SeedSequence([seed, dim])).random((n, dim))


@functools.lru_cache(maxsize=4)
def _unit_stats(n: int, dim: int, seed: int) -> tuple[float, float]:
    return sample_distance_stats(_unit_design(n, dim, seed))


def sample_problem(ref: ProblemRef, cfg: ELAConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(X_features, X_box, y_raw)`` of ``ref`` under ``cfg`` (see the module docstring)."""
    prob = ref.build()
    n = cfg.samples_per_dim * ref.dim
    U = _unit_design(n, ref.dim, cfg.seed)
    Xb = prob.lower + U * (prob.upper - prob.lower)
    y = np.asarray(prob.evaluate(Xb), dtype=np.float64)
    return (U if cfg.x_scaling == "unit" else Xb), Xb, y


def problem_features(ref: ProblemRef, cfg: ELAConfig, cache: str | os.PathLike[str] | None = None,
                     use_cache: bool = True) -> FeatureRow:
    """Features of one problem, read from / written to the per-problem cache file
    ``<cache>/<cfg.tag>/<ref.key>.json``.

    Args:
        ref: the problem.
        cfg: the study settings.
        cache: cache root (default :func:`ela_cache_dir`).
        use_cache: read and write the cache.
    """
    path = ela_cache_dir(cache) / cfg.tag / f"{ref.key}.json"
    if use_cache and path.exists():
        try:
            return FeatureRow.from_json(json.loads(path.read_text()))
        except (OSError, ValueError, KeyError, TypeError):
            pass  # corrupted entry: recompute
    t0 = time.perf_counter()
    X, _, y = sample_problem(ref, cfg)
    finite = np.isfinite(y)
    if not finite.all():
        msg = f"{ref.key}: {int((~finite).sum())} non-finite objective values in the sample"
        raise InvalidOptionError(msg)
    lo, hi = float(y.min()), float(y.max())
    yn = (y - lo) / (hi - lo) if hi > lo else np.zeros_like(y)
    stats = _unit_stats(X.shape[0], ref.dim, cfg.seed) if cfg.x_scaling == "unit" and "disp" in cfg.sets else None
    feats = compute_features(X, yn, sets=cfg.sets, seed=cfg.seed, adj_r2=cfg.adj_r2, full_stats=stats)
    row = FeatureRow(ref, feats, lo, hi, time.perf_counter() - t0)
    if use_cache:
        from uavcore.suite import _atomic_write_bytes

        data = json.dumps(row.to_json(), indent=1).encode()
        _atomic_write_bytes(path, lambda fh: fh.write(data))
    return row


# --------------------------------------------------------------------------- many problems
@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """Spawned workers inherit the environment: one BLAS/Numba thread each."""
    keys = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
    old = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: "1" for k in keys})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def compute_all(refs: Sequence[ProblemRef], cfg: ELAConfig, *, workers: int = 1,
                cache: str | os.PathLike[str] | None = None, use_cache: bool = True,
                progress: bool = False) -> list[FeatureRow]:
    """Features of every problem (cached ones are read, the others computed in a process pool).

    Args:
        refs: the problems.
        cfg: the study settings.
        workers: processes (1: in this process).
        cache: cache root; ``use_cache``: read/write it.
        progress: show a tqdm progress bar.

    Returns:
        One row per problem, in the order of ``refs``.
    """
    refs = list(dict.fromkeys(refs))
    done: dict[ProblemRef, FeatureRow] = {}
    todo = []
    for r in refs:
        path = ela_cache_dir(cache) / cfg.tag / f"{r.key}.json"
        if use_cache and path.exists():
            try:
                done[r] = FeatureRow.from_json(json.loads(path.read_text()))
                continue
            except (OSError, ValueError, KeyError, TypeError):
                pass
        todo.append(r)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(refs), initial=len(done), desc="ELA features", unit="problem")
    try:
        if workers <= 1 or len(todo) <= 1:
            for r in todo:
                done[r] = problem_features(r, cfg, cache, use_cache)
                if bar:
                    bar.set_postfix_str(r.key)
                    bar.update()
        else:
            from uavcore.pools import process_pool

            with _single_threaded_blas():
                ex = process_pool(min(workers, len(todo)))
                futs = {ex.submit(problem_features, r, cfg, cache, use_cache): r for r in todo}
            with ex:
                for fut in as_completed(futs):
                    done[futs[fut]] = fut.result()
                    if bar:
                        bar.set_postfix_str(futs[fut].key)
                        bar.update()
    finally:
        if bar:
            bar.close()
    return [done[r] for r in refs]


# --------------------------------------------------------------------------- analysis
def feature_matrix(rows: Sequence[FeatureRow]) -> tuple[np.ndarray, list[str]]:
    """``(M[problems, features], names)`` in the canonical feature order."""
    names = [n for n in FEATURE_NAMES if all(n in r.features for r in rows)]
    M = np.array([[r.features[n] for n in names] for r in rows], dtype=np.float64)
    return M, names


X_ONLY_FEATURES = ("pca.expl_var.cov_x", "pca.expl_var.cor_x", "pca.expl_var_PC1.cov_x", "pca.expl_var_PC1.cor_x")
"""Features of the sample X alone: with one design per dimension they only encode the dimension."""


def select_features(M: np.ndarray, names: Sequence[str], *, max_corr: float = 0.95,
                    drop_x_only: bool = True) -> tuple[list[int], dict[str, str]]:
    """Drop X-only, invalid (non-finite on any problem), constant and highly correlated features.

    Correlation is Pearson's on the kept columns; of a pair with ``|r| > max_corr`` the later
    one in canonical order is dropped (greedy).

    Returns:
        ``(kept column indices, {dropped name: reason})``.
    """
    dropped: dict[str, str] = {}
    cand = []
    for j, n in enumerate(names):
        col = M[:, j]
        if drop_x_only and n in X_ONLY_FEATURES:
            dropped[n] = "depends on the sample X only (one design per dimension)"
        elif not np.all(np.isfinite(col)):
            dropped[n] = f"non-finite on {int((~np.isfinite(col)).sum())} problem(s)"
        elif np.ptp(col) <= 1e-12 * max(1.0, float(np.abs(col).max())):
            dropped[n] = "constant"
        else:
            cand.append(j)
    kept: list[int] = []
    if cand:
        C = np.corrcoef(M[:, cand], rowvar=False)
        C = np.atleast_2d(C)
        for a, j in enumerate(cand):
            hit = [b for b, k in enumerate(cand[:a]) if k in kept and abs(C[a, b]) > max_corr]
            if hit:
                dropped[names[j]] = f"|r| = {abs(C[a, hit[0]]):.3f} with {names[cand[hit[0]]]}"
            else:
                kept.append(j)
    return kept, dropped


def standardise(M: np.ndarray) -> np.ndarray:
    """Column z-scores (population std); constant columns become 0."""
    sd = M.std(axis=0)
    sd[sd == 0] = 1.0
    return (M - M.mean(axis=0)) / sd


def _pca2(Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    Zc = Z - Z.mean(axis=0)
    U, s, Vt = np.linalg.svd(Zc, full_matrices=False)
    sign = np.sign(Vt[:, np.argmax(np.abs(Vt), axis=1)].diagonal())  # deterministic orientation
    sign[sign == 0] = 1.0
    return (U[:, :2] * s[:2]) * sign[:2], (s**2 / np.sum(s**2))[:2]


def embed(Z: np.ndarray, *, methods: Sequence[str] = ("pca", "tsne", "umap"), seed: int = 0
          ) -> dict[str, tuple[np.ndarray, str]]:
    """2-D embeddings of the standardised feature matrix.

    ``pca`` is always available; ``tsne`` needs scikit-learn and ``umap`` needs umap-learn
    (the ``ela`` extra / optional): methods whose package is missing are skipped.

    Returns:
        ``{method: (coords[n, 2], axis note)}``.
    """
    out: dict[str, tuple[np.ndarray, str]] = {}
    for m in methods:
        if m == "pca":
            Y, ev = _pca2(Z)
            out[m] = (Y, f"PC1 {100 * ev[0]:.0f} %, PC2 {100 * ev[1]:.0f} % of variance")
        elif m == "tsne":
            try:
                from sklearn.manifold import TSNE
            except ImportError:
                continue
            perp = float(min(30.0, max(2.0, (Z.shape[0] - 1) / 3.0)))
            Y = TSNE(2, perplexity=perp, init="pca", random_state=seed).fit_transform(Z)
            out[m] = (Y, f"t-SNE, perplexity {perp:g}")
        elif m == "umap":
            try:
                import umap
            except ImportError:
                continue
            nn = int(min(15, max(2, Z.shape[0] - 1)))
            Y = umap.UMAP(n_components=2, n_neighbors=nn, min_dist=0.1, random_state=seed).fit_transform(Z)
            out[m] = (np.asarray(Y), f"{nn} neighbours, min_dist 0.1")
        else:
            msg = f"unknown embedding {m!r}; valid: pca, tsne, umap"
            raise InvalidOptionError(msg)
    return out


def group_of(ref: ProblemRef) -> str:
    """Legend group: suite and dimension (``"UAV D30"``, ``"BBOB D20"``, ``"CEC2022 D20"``)."""
    return {"uav": "UAV", "bbob": "BBOB", "cec2022": "CEC2022"}[ref.suite] + f" D{ref.dim}"


def nearest_reference(rows: Sequence[FeatureRow], Z: np.ndarray) -> list[tuple[FeatureRow, FeatureRow, float]]:
    """For every UAV row, its nearest non-UAV problem in standardised feature space.

    Returns:
        ``[(uav row, nearest row, euclidean distance)]``.
    """
    ref_idx = [i for i, r in enumerate(rows) if r.ref.suite != "uav"]
    out = []
    if not ref_idx:
        return out
    for i, r in enumerate(rows):
        if r.ref.suite != "uav":
            continue
        d = np.linalg.norm(Z[ref_idx] - Z[i], axis=1)
        j = int(np.argmin(d))
        out.append((r, rows[ref_idx[j]], float(d[j])))
    return out


_STYLE = {"UAV": ("#d62728", "o"), "BBOB": ("#1f77b4", "s"), "CEC2022": ("#2ca02c", "^")}


def plot_embeddings(rows: Sequence[FeatureRow], embeddings: dict[str, tuple[np.ndarray, str]],
                    path: str | os.PathLike[str], *, title: str = "", dpi: int = 100) -> Path:
    """One scatter panel per embedding, coloured by suite, lighter for the other dimension;
    BBOB points of instance 1 are labelled with their function id."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    groups = sorted({group_of(r.ref) for r in rows}, key=lambda g: (g.split()[0] != "UAV", g))
    dims = sorted({r.ref.dim for r in rows}, reverse=True)
    k = max(1, len(embeddings))
    fig, axes = plt.subplots(1, k, figsize=(6.2 * k, 5.4), squeeze=False)
    for ax, (name, (Y, note)) in zip(axes[0], embeddings.items()):
        for g in groups:
            idx = [i for i, r in enumerate(rows) if group_of(r.ref) == g]
            suite, dtag = g.split()
            color, marker = _STYLE[suite]
            faded = int(dtag[1:]) != dims[0]
            ax.scatter(Y[idx, 0], Y[idx, 1], s=22 if suite == "UAV" else 26, c=color, marker=marker,
                       alpha=0.35 if faded else 0.85, edgecolors="none" if faded else "k", linewidths=0.3,
                       label=f"{g} ({len(idx)})")
        for i, r in enumerate(rows):
            if r.ref.suite in ("bbob", "cec2022") and r.ref.instance == 1:
                ax.annotate(r.ref.label, Y[i], fontsize=6, alpha=0.8, xytext=(2, 2), textcoords="offset points")
        ax.set_title(f"{name.upper()}  ({note})", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0][0].legend(fontsize=7, loc="best", framealpha=0.8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def write_features_csv(rows: Sequence[FeatureRow], path: str | os.PathLike[str],
                       names: Sequence[str] | None = None) -> Path:
    """All features of all rows as CSV (one problem per line)."""
    M, all_names = feature_matrix(rows)
    names = list(names) if names is not None else all_names
    cols = [all_names.index(n) for n in names]
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["key", "suite", "fid", "instance", "dim", "y_min", "y_max", "seconds", *names])
        for r, m in zip(rows, M):
            w.writerow([r.ref.key, r.ref.suite, r.ref.fid, r.ref.instance, r.ref.dim, repr(r.y_min),
                        repr(r.y_max), f"{r.seconds:.3f}", *(repr(float(m[c])) for c in cols)])
    return out
