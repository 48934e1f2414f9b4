"""McClure terrain: the fast generator against the naive reference, exactness machinery, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import LinearNDInterpolator
from scipy.spatial import Delaunay

from uavcore.terrain import _kernels as K
from uavcore.terrain import mcclure
from uavcore.terrain.mcclure import generate_terrain, grow_cloud, mesh_cloud

RTOL = 1e-9


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    assert a.shape == b.shape
    assert not np.isnan(a).any() and not np.isnan(b).any()
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


@pytest.mark.parametrize(("seed", "n", "mesh", "r0", "rr"), [
    (0, 3, 48, 100.0, 300.0),
    (1, 4, 64, -60.0, 300.0),
    (5, 5, 101, 250.0, 800.0),
    (11, 6, 128, 100.0, 10.0),
])
def test_fast_equals_reference_small(seed, n, mesh, r0, rr):
    fast = generate_terrain(n, mesh, 130.0, r0, rr, rng=seed)
    ref = generate_terrain(n, mesh, 130.0, r0, rr, rng=seed, method="reference")
    assert fast.shape == (mesh, mesh) and fast.dtype == np.float64
    assert _rel(fast, ref) < RTOL


def test_cloud_fast_equals_reference():
    a = grow_cloud(5, 130.0, 100.0, 300.0, rng=3)
    b = grow_cloud(5, 130.0, 100.0, 300.0, rng=3, method="reference")
    # positions never go through interpolation: identical; values to rounding
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.y, b.y)
    assert _rel(a.r, b.r) < RTOL and _rel(a.h, b.h) < RTOL


def test_cloud_size_and_normalisation():
    for seed in range(6):
        c = grow_cloud(3, 130.0, 100.0, 300.0, rng=seed)
        n0, rem = divmod(c.x.size, 4**3)
        assert rem == 0 and 1 <= n0 <= 5  # n0 = randi(5)
        for v in (c.x, c.y):
            assert abs(np.median(v)) < 1e-12
            assert np.std(v, ddof=1) == pytest.approx(1.0, rel=1e-12)


def test_regeneration_is_bit_identical():
    a = generate_terrain(6, 150, 130.0, 50.0, 400.0, rng=np.random.SeedSequence(42))
    b = generate_terrain(6, 150, 130.0, 50.0, 400.0, rng=np.random.SeedSequence(42))
    np.testing.assert_array_equal(a, b)
    c = generate_terrain(6, 150, 130.0, 50.0, 400.0, rng=43)
    assert not np.array_equal(a, c)


def test_zero_iterations_is_the_initial_points():
    c = grow_cloud(0, 130.0, 100.0, 300.0, rng=2)
    assert 1 <= c.x.size <= 5
    H = mesh_cloud(c, 20)  # the four anchors keep even one point triangulable
    assert _rel(H, mesh_cloud(c, 20, method="reference")) < RTOL


def test_box_and_full_triangulation_agree_and_box_is_verified():
    cloud = grow_cloud(6, 130.0, 100.0, 300.0, rng=8)
    boxed = mesh_cloud(cloud, 200)
    full = mesh_cloud(cloud, 200, boxes=())
    assert _rel(boxed, full) < 1e-12
    keep = (np.abs(cloud.x) < 1.3) & (np.abs(cloud.y) < 1.3)
    t = mcclure._Tri.build(cloud.x[keep], cloud.y[keep])
    qx, qy, _ = K.serpentine_grid(np.linspace(-1.0, 1.0, 200))
    idx, _ = t.locate(qx, qy, np.zeros(1, dtype=np.int64), chain=True)
    dropped = np.column_stack([cloud.x[~keep], cloud.y[~keep]])
    assert mcclure._verified(t, idx, 1.3, dropped)


def test_unverifiable_box_falls_back_to_full_cloud():
    # A sparse cloud: the box triangulation uses the far anchors, whose circumcircles hold
    # dropped points, so the check must refuse it and the full cloud must be used.
    cloud = grow_cloud(2, 130.0, 100.0, 300.0, rng=4)
    box = 1.05
    keep = (np.abs(cloud.x) < box) & (np.abs(cloud.y) < box)
    assert 0 < keep.sum() < keep.size
    t = mcclure._Tri.build(cloud.x[keep], cloud.y[keep])
    qx, qy, _ = K.serpentine_grid(np.linspace(-1.0, 1.0, 40))
    idx, _ = t.locate(qx, qy, np.zeros(1, dtype=np.int64), chain=True)
    dropped = np.column_stack([cloud.x[~keep], cloud.y[~keep]])
    assert not mcclure._verified(t, idx, box, dropped)
    H = mesh_cloud(cloud, 40, boxes=(box,))
    assert _rel(H, mesh_cloud(cloud, 40, method="reference")) < RTOL


def test_walk_failure_falls_back_to_qhull():
    rng = np.random.default_rng(0)
    pts = rng.standard_normal((500, 2))
    t = mcclure._Tri.build(pts[:, 0], pts[:, 1])
    q = rng.uniform(-2, 2, (300, 2))
    start = np.zeros(300, dtype=np.int64)
    idx1, _ = K.locate(t.px, t.py, t.simplices, t.neighbors, q[:, 0], q[:, 1], start, False, 1)
    assert (idx1 < 0).any()  # one step is not enough for most queries
    idx, bary = t.locate(q[:, 0], q[:, 1], start, chain=False)
    assert (idx >= 0).all()
    assert (bary >= -K.EPS).all()
    np.testing.assert_allclose(bary.sum(axis=1), 1.0)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 300), chain=st.booleans())
def test_walk_interpolation_matches_scipy(seed, n, chain):
    rng = np.random.default_rng(seed)
    pts = rng.standard_normal((n, 2)) * rng.uniform(0.1, 10.0)
    vals = rng.standard_normal(n) * 100
    q = rng.uniform(-20, 20, (200, 2))
    if chain:
        q = q[np.lexsort((q[:, 0], q[:, 1]))]
    t = mcclure._Tri.build(pts[:, 0], pts[:, 1])
    start = rng.integers(0, t.simplices.shape[0], 200)
    idx, bary = t.locate(q[:, 0], q[:, 1], start, chain=chain)
    got = t.interpolate(vals, idx, bary)
    allp = np.vstack([mcclure._ANCHORS, pts])
    want = LinearNDInterpolator(allp, np.concatenate([np.zeros(4), vals]))(q)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    # the located triangle really contains the query
    assert (bary >= -K.EPS).all()


def test_same_triangulation_as_linear_nd_interpolator():
    rng = np.random.default_rng(7)
    pts = rng.standard_normal((400, 2))
    t = mcclure._Tri.build(pts[:, 0], pts[:, 1])
    ref = Delaunay(np.vstack([mcclure._ANCHORS, pts]))
    np.testing.assert_array_equal(t.simplices, ref.simplices)


def test_serpentine_grid_covers_the_mesh_once():
    lin = np.linspace(-1.0, 1.0, 7)
    qx, qy, flat = K.serpentine_grid(lin)
    assert sorted(flat.tolist()) == list(range(49))
    xm, ym = np.meshgrid(lin, lin)
    np.testing.assert_array_equal(xm.ravel()[flat], qx)
    np.testing.assert_array_equal(ym.ravel()[flat], qy)
    steps = np.hypot(np.diff(qx), np.diff(qy))
    assert steps.max() == pytest.approx(lin[1] - lin[0])  # consecutive queries are neighbours


@pytest.mark.parametrize(("kwargs", "word"), [
    ({"n": -1}, "n (iterations)"),
    ({"mesh_size": 1}, "mesh_size"),
    ({"method": "qhull"}, "method"),
])
def test_bad_arguments(kwargs, word):
    args = {"n": 2, "mesh_size": 16, "rng": 0, **kwargs}
    with pytest.raises(ValueError, match=word.replace("(", r"\(").replace(")", r"\)")):
        generate_terrain(**args)


def test_bad_boxes():
    cloud = grow_cloud(2, 130.0, 100.0, 300.0, rng=0)
    with pytest.raises(ValueError, match="boxes"):
        mesh_cloud(cloud, 16, boxes=(0.9,))


@pytest.mark.slow
def test_full_size_worst_case_equals_reference():
    from uavcore.suite import _terrain_params

    g, r0, rr = _terrain_params(7)  # suite terrain 7 has n0 = 5: 327 680 points
    fast = generate_terrain(8, 900, 130.0, r0, rr, rng=g)
    g, r0, rr = _terrain_params(7)
    ref = generate_terrain(8, 900, 130.0, r0, rr, rng=g, method="reference")
    assert _rel(fast, ref) < RTOL
    g, r0, rr = _terrain_params(7)
    np.testing.assert_array_equal(fast, generate_terrain(8, 900, 130.0, r0, rr, rng=g))
