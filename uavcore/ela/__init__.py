"""Exploratory landscape analysis (ELA) of the UAV suite versus BBOB and CEC (docs/requirements.md: Benchmark).

* :mod:`uavcore.ela.features` - the six classical feature sets (ela_distr, ela_meta, disp,
  nbc, pca, ic; 46 features), our own vectorised NumPy/Numba implementation validated
  against pflacco 1.2.2;
* :mod:`uavcore.ela.problems` - picklable references to UAV, BBOB and CEC 2022 problems;
* :mod:`uavcore.ela.study` - sampling and objective normalisation, the per-problem cache,
  the process pool, feature selection, standardisation, PCA / t-SNE / UMAP and the figure.

Example:
    >>> from uavcore.ela import ELAConfig, ProblemRef, problem_features
    >>> row = problem_features(ProblemRef("bbob", 1, 1, 2), ELAConfig(samples_per_dim=50), use_cache=False)
    >>> round(row.features["ela_meta.quad_simple.adj_r2"], 3)
    1.0
"""

from uavcore.ela.features import FEATURE_NAMES, FEATURE_SETS, FEATURE_VERSION, compute_features
from uavcore.ela.problems import ProblemRef, bbob_refs, cec2022_refs, uav_refs
from uavcore.ela.study import (
    ELAConfig,
    FeatureRow,
    compute_all,
    embed,
    feature_matrix,
    nearest_reference,
    plot_embeddings,
    problem_features,
    select_features,
    standardise,
)

__all__ = [
    "FEATURE_NAMES",
    "FEATURE_SETS",
    "FEATURE_VERSION",
    "ELAConfig",
    "FeatureRow",
    "ProblemRef",
    "bbob_refs",
    "cec2022_refs",
    "compute_all",
    "compute_features",
    "embed",
    "feature_matrix",
    "nearest_reference",
    "plot_embeddings",
    "problem_features",
    "select_features",
    "standardise",
    "uav_refs",
]
