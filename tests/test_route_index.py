"""The route oracle's per-scene disc index: the indexed, chunked kernels give the reference kernels'
answers bit for bit (random scenes, edge cases, tiny work budgets that force many resumptions); the
scene cache is keyed on content; and the oracle's answers on suite instances are the ones it gave
before the index (a subset in full here, every instance and DV 5/10/15/20 in the slow test)."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from uavcore.model.instance import Instance
from uavcore.route import _geom as G
from uavcore.route import _index as X
from uavcore.route.index import clear_scene_cache, scene_index
from uavcore.route.oracle import _shortcut, planar_route

GOLDEN = Path(__file__).parent / "data" / "route_oracle_before_index.json"


def discs(rng: np.random.Generator, k: int, size: float = 100.0, r: tuple[float, float] = (1.0, 9.0)):
    """Random discs, some centred off the map, a few huge."""
    cx = rng.uniform(-10, size + 10, k)
    cy = rng.uniform(-10, size + 10, k)
    rr = rng.uniform(*r, k)
    rr[: max(1, k // 50)] *= 6.0
    return cx, cy, rr


LIMITS = (1.0, 100.0, 1.0, 100.0)


@pytest.mark.parametrize("k", [0, 1, 7, 300])
def test_seg_clear_matches_the_reference(k: int) -> None:
    rng = np.random.default_rng(k)
    cx, cy, rr = discs(rng, k)
    ix = scene_index(cx, cy, rr, LIMITS, cache=False)
    segs = [rng.uniform(-5, 105, 4) for _ in range(3000)]
    # edge cases: points, axis-parallel segments, segments tangent to a disc, on the map border
    for c in range(min(k, 50)):
        x, y, r = cx[c], cy[c], rr[c]
        segs += [np.array([x - 2 * r, y + r, x + 2 * r, y + r]), np.array([x + r, y - 3, x + r, y + 3]),
                 np.array([x, y + r, x, y + r]), np.array([x - r, y, x - r, y]),
                 np.array([x + r * math.cos(0.3), 0.0, x + r * math.cos(0.3), 100.0])]
    segs += [np.array([1.0, 1.0, 100.0, 1.0]), np.array([100.0, 1.0, 100.0, 100.0]), np.array([50.0, 50.0] * 2)]
    wk = np.zeros(1, dtype=np.int64)
    for s in segs:
        ref = G.seg_clear(s[0], s[1], s[2], s[3], cx, cy, rr)
        assert X.seg_clear_ix(s[0], s[1], s[2], s[3], *ix.args, wk) == ref, s
        assert ix.seg_clear(*s) == ref


@pytest.mark.parametrize("k", [0, 5, 400])
def test_free_nodes_and_blocked_cells_match_the_reference(k: int) -> None:
    rng = np.random.default_rng(100 + k)
    cx, cy, rr = discs(rng, k)
    ix = scene_index(cx, cy, rr, LIMITS, cache=False)
    for n in (2, 37, 100):
        xs, ys = np.linspace(1.0, 100.0, n), np.linspace(1.0, 100.0, n + 3)
        assert np.array_equal(ix.free_nodes(xs, ys), G.free_nodes(xs, ys, cx, cy, rr))
        assert np.array_equal(ix.blocked_cells(xs, ys), G.blocked_cells(xs, ys, cx, cy, rr))
    # a node exactly on a disc's boundary (distance == radius: free) and a cell exactly inside
    cx1, cy1, rr1 = np.array([50.0]), np.array([50.0]), np.array([10.0])
    ix1 = scene_index(cx1, cy1, rr1, LIMITS, cache=False)
    xs = np.linspace(1.0, 100.0, 100)  # nodes at integers: (60, 50) lies on the circle
    assert np.array_equal(ix1.free_nodes(xs, xs), G.free_nodes(xs, xs, cx1, cy1, rr1))
    assert np.array_equal(ix1.blocked_cells(xs, xs), G.blocked_cells(xs, xs, cx1, cy1, rr1))


def test_chunked_free_and_cover_with_tiny_budgets() -> None:
    rng = np.random.default_rng(3)
    cx, cy, rr = discs(rng, 200)
    ix = scene_index(cx, cy, rr, LIMITS, cache=False)
    xs, ys = np.linspace(1.0, 100.0, 51), np.linspace(1.0, 100.0, 51)
    free = np.ones((51, 51), dtype=np.bool_)
    k = 0
    calls = 0
    while k < len(cx):
        k = X.free_nodes_chunk(xs, ys, cx, cy, rr, free, k, 7)
        calls += 1
    assert calls > 10 and np.array_equal(free, G.free_nodes(xs, ys, cx, cy, rr))
    out = np.zeros((50, 50), dtype=np.bool_)
    near, stamp = np.empty(len(cx), dtype=np.int64), np.zeros(len(cx), dtype=np.int64)
    j = 0
    while j < 50:
        j = X.blocked_cells_chunk(xs, ys, *ix.args, out, near, stamp, j, 1)
    assert np.array_equal(out, G.blocked_cells(xs, ys, cx, cy, rr))


@pytest.mark.parametrize("budget", [1, 50, 1 << 30])
def test_chunked_dijkstra_matches_heapq_reference(budget: int) -> None:
    rng = np.random.default_rng(11)
    cx, cy, rr = discs(rng, 60, r=(2.0, 8.0))
    ix = scene_index(cx, cy, rr, LIMITS, cache=False)
    xs, ys = np.linspace(1.0, 100.0, 50), np.linspace(1.0, 100.0, 45)
    free = G.free_nodes(xs, ys, cx, cy, rr)
    src = np.flatnonzero(free.ravel())[:3]
    src_d = np.array([0.5, 0.0, 0.25])[: src.size]
    d0, p0 = G.grid_dijkstra(xs, ys, free, src, src_d, cx, cy, rr)
    state = X.dijkstra_state(free.size, src, src_d)
    calls = 1
    while not X.dijkstra_chunk(xs, ys, free, *state, *ix.args, budget):
        calls += 1
    assert budget > 1000 or calls > 20
    assert np.array_equal(state[0], d0) and np.array_equal(state[1], p0)


@pytest.mark.parametrize(("n_steps", "phi"), [(3, (-math.pi / 4, math.pi / 4)), (5, (-math.pi, math.pi)),
                                              (1, (0.2, 1.4))])
def test_chunked_layered_search_matches_the_reference(n_steps: int, phi: tuple[float, float]) -> None:
    rng = np.random.default_rng(n_steps)
    cx, cy, rr = discs(rng, 80, r=(2.0, 7.0))
    ix = scene_index(cx, cy, rr, LIMITS, cache=False)
    xs, ys = np.linspace(1.0, 100.0, 34), np.linspace(1.0, 100.0, 34)
    free = G.free_nodes(xs, ys, cx, cy, rr)
    hz = rng.uniform(0, 30, free.shape)
    sx, sy, gx, gy, r_max = 5.0, 7.0, 93.0, 88.0, 45.0
    ref = G.layered_search(xs, ys, free, sx, sy, gx, gy, n_steps, r_max, phi[0], phi[1], cx, cy, rr, hz, 3.0, 4.0)
    nn = free.size
    offs = X.layered_offsets(xs[1] - xs[0], ys[1] - ys[0], r_max, phi[0], phi[1])
    cost = np.full((n_steps + 1, nn), np.inf)
    par = [np.full((n_steps + 1, nn), -3, dtype=np.int64), np.zeros((n_steps + 1, nn), dtype=np.int64),
           np.zeros((n_steps + 1, nn), dtype=np.int64)]
    ok = X.layered_first(xs, ys, free, sx, sy, r_max, phi[0], phi[1], *ix.args, hz, 3.0, cost, *par)
    edge = np.zeros((nn, offs.shape[0]), dtype=np.uint8)
    st = np.array([1, 0], dtype=np.int64)
    while not X.layered_chunk(xs, ys, free, n_steps, offs, *ix.args, hz, cost, *par, edge, st, 100):
        pass
    st = np.zeros(1, dtype=np.int64)
    best, best_c = np.array([-1]), np.array([np.inf])
    while not X.layered_last(xs, ys, free, n_steps, sx, sy, gx, gy, ok, *ix.args, hz, 3.0, 4.0, cost, st, best,
                             best_c, 3):
        pass
    assert int(best[0]) == ref[0] and best_c[0] == ref[1]
    for a, b in zip(par, ref[2:], strict=True):
        assert np.array_equal(a, b)


def test_shortcut_matches_the_reference_greedy() -> None:
    rng = np.random.default_rng(5)
    cx, cy, rr = discs(rng, 40, r=(2.0, 6.0))
    ix = scene_index(cx, cy, rr, LIMITS, cache=False)
    pts = np.cumsum(rng.uniform(-3, 6, (120, 2)), axis=0) + 5.0
    out, i = [pts[0]], 0  # the reference greedy (the oracle's before the index)
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not G.seg_clear(pts[i][0], pts[i][1], pts[j][0], pts[j][1], cx, cy, rr):
            j -= 1
        out.append(pts[j])
        i = j
    assert np.array_equal(_shortcut(pts, ix), np.array(out))


def test_scene_cache_is_keyed_on_content() -> None:
    clear_scene_cache()
    rng = np.random.default_rng(9)
    cx, cy, rr = discs(rng, 30)
    a = scene_index(cx, cy, rr, LIMITS)
    assert scene_index(cx.copy(), cy.copy(), rr.copy(), LIMITS) is a  # same content, another request
    moved = cx.copy()
    moved[3] += 1e-9
    assert scene_index(moved, cy, rr, LIMITS) is not a  # a threat moved
    assert scene_index(cx, cy, rr + 1.0, LIMITS) is not a  # another clearance / drone size
    assert scene_index(cx, cy, rr, (1.0, 200.0, 1.0, 100.0)) is not a  # another map
    xs = np.linspace(1.0, 100.0, 20)
    assert a.free_nodes(xs, xs) is a.free_nodes(xs, xs)  # memoised per lattice
    clear_scene_cache()
    assert scene_index(cx, cy, rr, LIMITS) is not a


def test_oracle_scene_cache_follows_the_instance() -> None:
    H = np.zeros((100, 100))
    wall = np.array([[50.0, float(y), 0.0, 6.0] for y in range(1, 101, 8) if abs(y - 49) > 8])
    inst = Instance(H=H, threats=wall, start=np.array([10.0, 20.0, 150.0]), goal=np.array([90.0, 80.0, 150.0]))
    first = planar_route(inst)
    assert first.exists and first.seconds["index"] >= 0
    assert planar_route(inst).route.tolist() == first.route.tolist()
    closed = inst.with_changes(threats=np.vstack([wall, [[50.0, y, 0.0, 6.0] for y in (41.0, 49.0, 57.0)]]),
                               threat_heights=None)
    assert planar_route(closed).status == "none"  # the changed scene is not answered from the old index
    assert planar_route(inst).exists


def _answers(rep: dict, fields: list[str], parts: list[str]) -> dict:
    return {p: {k: rep[p][k] for k in fields if k in rep[p]} for p in parts}


def _golden() -> dict:
    return json.loads(GOLDEN.read_text())


def test_suite_answers_unchanged_subset() -> None:
    import uavcore
    from uavcore.route.seed import oracle_report

    g = _golden()
    for case in g["subset"]:
        rep = oracle_report(uavcore.Problem(uavcore.load_instance(case["instance"]), case["dv"]), cache=False,
                            memo=False)
        assert _answers(rep, g["fields"], g["parts"]) == case["answers"], (case["instance"], case["dv"])


@pytest.mark.slow
def test_suite_answers_unchanged_every_instance_and_dv() -> None:
    import uavcore
    from uavcore.route.seed import oracle_report

    g = _golden()
    bad = []
    for key, want in g["digests"].items():
        i, dv = (int(v) for v in key.split("/"))
        rep = oracle_report(uavcore.Problem(uavcore.load_instance(i), dv), cache=False, memo=False)
        got = hashlib.sha256(json.dumps(_answers(rep, g["fields"], g["parts"]), sort_keys=True).encode()).hexdigest()
        if got != want:
            bad.append(key)
    assert not bad, bad
