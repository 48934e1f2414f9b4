"""ELA features (uavcore.ela): known answers, stability under a fixed seed, cache, pool,
feature selection, the CLI, and agreement with pflacco when it is installed."""

from __future__ import annotations

import importlib.util
import json
import math

import numpy as np
import pytest

from uavcore.cli import main
from uavcore.ela import features as F
from uavcore.ela import study as S
from uavcore.ela.problems import ProblemRef, parse_selection
from uavcore.errors import InvalidOptionError

HAVE_PFLACCO = importlib.util.find_spec("pflacco") is not None


def _sample(n: int, d: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-5, 5, (n, d))


# --------------------------------------------------------------------------- known answers
def test_known_answers_on_simple_functions():
    X = _sample(600, 4)
    lin = X @ np.array([1.0, -2.0, 0.5, 3.0]) + 7.0
    f = F.ela_meta(X, lin)
    assert f["ela_meta.lin_simple.adj_r2"] == pytest.approx(1.0)
    assert f["ela_meta.lin_simple.intercept"] == pytest.approx(7.0)
    assert f["ela_meta.lin_simple.coef.min"] == pytest.approx(0.5)  # absolute coefficients
    assert f["ela_meta.lin_simple.coef.max"] == pytest.approx(3.0)
    sph = np.sum((X - 1.0) ** 2, axis=1)
    f = F.ela_meta(X, sph)
    assert f["ela_meta.quad_simple.adj_r2"] == pytest.approx(1.0)
    assert f["ela_meta.quad_simple.cond"] == pytest.approx(1.0)
    assert f["ela_meta.lin_simple.adj_r2"] < 0.5
    # symmetric y: skewness ~ 0; a uniform y has excess kurtosis -1.2
    u = np.random.default_rng(2).random(20000)
    d = F.ela_distr(X[:4], u[:4])  # shape checks pass through for tiny n
    assert set(d) == {"ela_distr.skewness", "ela_distr.kurtosis", "ela_distr.number_of_peaks"}
    d = F.ela_distr(np.zeros((u.size, 1)), u)
    assert abs(d["ela_distr.skewness"]) < 0.05
    assert d["ela_distr.kurtosis"] == pytest.approx(-1.2, abs=0.05)
    from scipy.stats import norm

    g = norm.ppf((np.arange(4000) + 0.5) / 4000)  # a noise-free normal sample: one smooth mode
    assert F.ela_distr(np.zeros((4000, 1)), g)["ela_distr.number_of_peaks"] == 1.0
    two = np.concatenate([g[:2000], g[2000:] + 8.0])
    assert F.ela_distr(np.zeros((4000, 1)), two)["ela_distr.number_of_peaks"] == 2.0
    # the best 2 % of a sphere sample lie close together
    disp = F.dispersion(X, sph)
    assert disp["disp.ratio_mean_02"] < disp["disp.ratio_mean_25"] < 1.0


def test_pca_and_ic_definitions():
    rng = np.random.default_rng(3)
    X = rng.random((2000, 3)) * np.array([1.0, 1.0, 100.0])
    p = F.pca(X, X[:, 0])
    assert p["pca.expl_var_PC1.cov_x"] > 0.99  # one coordinate dominates the covariance
    assert p["pca.expl_var.cor_x"] == 1.0  # correlation: all 3 components needed for 90 %
    # information content of a constant function: no information, M0 = 0
    ic = F.information_content(X, np.zeros(2000), seed=1)
    assert ic["ic.h_max"] == 0.0 and ic["ic.m0"] == 0.0
    # the nn tour visits every point once
    order = np.empty(2000, dtype=np.int64)
    steps = np.empty(1999)
    knn = F._neighbours(X, np.zeros(2000), 5)[0]
    from uavcore.ela._kernels import nn_tour

    nn_tour(X, knn, 0, order, steps)
    assert np.array_equal(np.sort(order), np.arange(2000))
    assert np.allclose(steps, np.linalg.norm(np.diff(X[order], axis=0), axis=1))


def test_adjusted_r2_formulas_differ_as_documented():
    X = _sample(400, 3)
    y = np.sin(X).sum(axis=1) + 0.1 * X[:, 0] ** 2
    a = F.ela_meta(X, y, adj_r2="flacco")["ela_meta.quad_w_interact.adj_r2"]
    b = F.ela_meta(X, y, adj_r2="pflacco")["ela_meta.quad_w_interact.adj_r2"]
    n, k = 400, 6 + 15  # [X, X^2] and their 15 pairwise products
    rank = k + 1
    r2 = 1 - (1 - b) * (n - k - 1) / (n - 1)
    nr = n - rank
    assert a == pytest.approx(1 - (1 - r2) * (nr - 1) / (nr - rank - 1))
    assert a < b
    with pytest.raises(InvalidOptionError, match="adj_r2"):
        F.ela_meta(X, y, adj_r2="R")


def test_input_validation_names_the_problem():
    with pytest.raises(InvalidOptionError, match="rows"):
        F.compute_features(np.zeros((10, 2)), np.zeros(9))
    with pytest.raises(InvalidOptionError, match="finite"):
        F.compute_features(np.zeros((10, 2)), np.full(10, np.inf))
    with pytest.raises(InvalidOptionError, match="unknown feature set"):
        F.compute_features(np.zeros((10, 2)), np.zeros(10), sets=("ela_level",))
    with pytest.raises(InvalidOptionError, match="CEC 2022"):
        ProblemRef("cec2022", 1, 1, 30)
    with pytest.raises(InvalidOptionError, match="hybrid"):
        ProblemRef("cec2022", 7, 1, 2)
    with pytest.raises(InvalidOptionError, match="x_scaling"):
        S.ELAConfig(x_scaling="log")
    assert parse_selection("0-3,7, 10-11") == [0, 1, 2, 3, 7, 10, 11]
    with pytest.raises(InvalidOptionError, match="selection"):
        parse_selection("a-b")


# --------------------------------------------------------------------------- one UAV + one BBOB
CFG = S.ELAConfig(samples_per_dim=70, seed=11)  # dim 15 -> 1050 samples (> 2 x 466 model columns)


@pytest.mark.parametrize("ref", [ProblemRef("uav", 7, 1, 15), ProblemRef("bbob", 21, 1, 15)], ids=lambda r: r.key)
def test_features_finite_and_stable_under_fixed_seed(ref, tmp_path):
    a = S.problem_features(ref, CFG, use_cache=False)
    assert list(a.features) == list(F.FEATURE_NAMES)
    bad = {k: v for k, v in a.features.items() if not math.isfinite(v)}
    assert not bad, bad
    b = S.problem_features(ref, CFG, use_cache=False)
    assert a.features == b.features  # bit-identical with the same seed
    c = S.problem_features(ref, S.ELAConfig(samples_per_dim=70, seed=12), use_cache=False)
    assert c.features != a.features
    # objective normalisation: raw range recorded, features computed on [0, 1]
    assert a.y_max > a.y_min
    # cache round trip, keyed by config
    first = S.problem_features(ref, CFG, cache=tmp_path)
    again = S.problem_features(ref, CFG, cache=tmp_path)
    assert not first.cached and again.cached
    assert again.features == pytest.approx(first.features, rel=0, abs=0)
    assert (tmp_path / CFG.tag / f"{ref.key}.json").exists()
    assert CFG.tag != S.ELAConfig(samples_per_dim=70, seed=11, adj_r2="pflacco").tag


def test_pool_matches_serial(tmp_path):
    cfg = S.ELAConfig(samples_per_dim=30, seed=5)
    refs = [ProblemRef("bbob", f, 1, 3) for f in (1, 8, 22)] + [ProblemRef("cec2022", 4, 1, 2)]
    serial = S.compute_all(refs, cfg, workers=1, use_cache=False)
    pooled = S.compute_all(refs, cfg, workers=2, cache=tmp_path)
    assert [r.ref for r in pooled] == refs
    for a, b in zip(serial, pooled):
        assert a.features == b.features
    cached = S.compute_all(refs, cfg, workers=2, cache=tmp_path)
    assert all(r.cached for r in cached)


def test_feature_selection_and_standardisation():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(30, 3))
    names = ["a", "b", "pca.expl_var.cov_x", "dup", "const", "nan"]
    M = np.column_stack([base[:, 0], base[:, 1], base[:, 2], 2 * base[:, 0] + 1e-9, np.ones(30),
                         np.where(np.arange(30) == 4, np.nan, 1.0)])
    kept, dropped = S.select_features(M, names, max_corr=0.95)
    assert [names[j] for j in kept] == ["a", "b"]
    assert "with a" in dropped["dup"] and dropped["const"] == "constant"
    assert "non-finite" in dropped["nan"] and "sample X only" in dropped["pca.expl_var.cov_x"]
    Z = S.standardise(M[:, kept])
    assert np.allclose(Z.mean(axis=0), 0) and np.allclose(Z.std(axis=0), 1)
    emb = S.embed(Z, methods=("pca",))
    assert emb["pca"][0].shape == (30, 2)


def test_cli_ela_end_to_end(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["ela", "--waypoints", "2", "--instances", "0-1", "--bbob-dims", "6", "--bbob-instances", "1",
               "--bbob-functions", "1-5", "--cec-dims", "2", "--samples-per-dim", "40", "--workers", "1",
               "--embeddings", "pca,tsne", "--cache-dir", str(tmp_path / "cache"), "--out", str(out),
               "--no-progress"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["problems"] == {"UAV D6": 2, "BBOB D6": 5, "CEC2022 D2": 9}
    assert 0 < len(summary["features_kept"]) < 46
    assert (out / "ela_embedding.png").stat().st_size > 10_000
    lines = (out / "features.csv").read_text().splitlines()
    assert len(lines) == 17 and lines[0].startswith("key,suite,fid")
    assert len((out / "nearest.csv").read_text().splitlines()) == 3
    assert "features kept" in capsys.readouterr().out


# --------------------------------------------------------------------------- vs pflacco
@pytest.mark.skipif(not HAVE_PFLACCO, reason="pflacco not installed (make ela-setup)")
def test_matches_pflacco_on_a_bbob_function():
    import warnings

    warnings.filterwarnings("ignore")
    import pflacco.classical_ela_features as pf

    from uavcore.rng import as_generator

    ref = ProblemRef("bbob", 10, 1, 5)
    X, _, y = S.sample_problem(ref, S.ELAConfig(samples_per_dim=100, seed=4, x_scaling="box"))
    y = (y - y.min()) / (y.max() - y.min())
    ours = F.compute_features(X, y, seed=9, adj_r2="pflacco")
    start = int(as_generator(9).integers(X.shape[0]))
    theirs: dict[str, float] = {}
    for fn in (pf.calculate_ela_distribution, pf.calculate_ela_meta, pf.calculate_dispersion, pf.calculate_nbc,
               pf.calculate_pca):
        theirs.update(fn(X, y))
    theirs.update(pf.calculate_information_content(X, y, ic_nn_start=start))
    theirs = {k.replace("ic_eps.max", "ic.eps_max").replace("ic.eps_ration", "ic.eps_ratio"): v
              for k, v in theirs.items()}
    diff = {n: (ours[n], theirs[n]) for n in F.FEATURE_NAMES
            if not np.isclose(ours[n], theirs[n], rtol=1e-6, atol=1e-9)}
    assert not diff, diff


def test_umap_embedding_when_installed() -> None:
    pytest.importorskip("umap")
    Z = np.random.default_rng(0).standard_normal((40, 6))
    Z[:20] += 4.0  # two clusters
    emb = S.embed(Z, methods=("umap",), seed=1)
    Y, note = emb["umap"]
    assert Y.shape == (40, 2) and np.all(np.isfinite(Y)) and note == "15 neighbours, min_dist 0.1"
    # the two clusters stay apart in the embedding
    assert np.linalg.norm(Y[:20].mean(0) - Y[20:].mean(0)) > Y[:20].std(0).max()
