"""BIRMIN and I-DTC-GL: partition invariants, batching, budget exactness, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from uavcore.errors import InvalidOptionError
from uavcore.optim import Evaluator, FunctionProblem, make_optimizer, minimize
from uavcore.optim.algorithms.birmin import hull_points
from uavcore.optim.algorithms.idtcgl import pareto_front_groups
from uavcore.optim.problems import rotated_ellipsoid


class Recorder(FunctionProblem):
    """A function problem that records every batch it evaluates."""

    def __init__(self, dim: int = 4, lo: float = -3.0, hi: float = 7.0) -> None:
        self.batches: list[np.ndarray] = []
        Q = np.linalg.qr(np.random.default_rng(5).standard_normal((dim, dim)))[0]

        def fun(X: np.ndarray) -> np.ndarray:
            self.batches.append(np.array(X))
            Z = (X - 1.3) @ Q
            return np.sum(Z * Z * (1 + np.arange(dim)), axis=1) + np.sin(3 * X).sum(axis=1)

        super().__init__(fun, np.full(dim, lo), np.full(dim, hi), "recorder")

    @property
    def points(self) -> np.ndarray:
        return np.vstack(self.batches)


@pytest.mark.parametrize("tie_break", ["least_divided", "first"])
def test_idtcgl_partition_invariants(tie_break: str) -> None:
    prob = Recorder()
    ev = Evaluator(prob, 3001)
    it, part = make_optimizer("I-DTC-GL", tie_break=tie_break).partition(prob, ev)
    C, L, F, G = part["C"], part["L"].astype(np.int64), part["F"], part["G"]
    sizes = [len(b) for b in prob.batches]
    assert ev.nfev == 3001 == np.count_nonzero(np.isfinite(F))  # one rectangle per evaluated point
    assert np.all(np.isinf(F[3001:]))  # the truncated tail of the last batch
    half = 0.5 * 3.0 ** -L
    assert np.all(C - half >= -1e-15) and np.all(C + half <= 1 + 1e-15)  # rectangles inside the cube
    assert np.isclose(np.sum(np.prod(3.0 ** -L, axis=1)), 1.0)  # they tile the cube
    assert np.array_equal(G, L.sum(axis=1))
    assert np.all(L.max(axis=1) - L.min(axis=1) <= 1)  # always a longest side is divided
    assert len(np.unique(np.round(C, 14), axis=0)) == len(C)  # centres are distinct
    finite = np.isfinite(F)
    assert np.allclose(F[finite], prob.fun(prob.lower + C[finite] * (prob.upper - prob.lower)))
    # batches: the first point alone, then two points per selected rectangle per iteration
    assert sizes[0] == 1 and all(s % 2 == 0 for s in sizes[1:-1]) and len(sizes) == it + 1


def test_idtcgl_tie_break_variants_differ_and_are_deterministic() -> None:
    prob = rotated_ellipsoid(6)
    a = minimize(prob, "I-DTC-GL", budget=4000, seed=1)
    b = minimize(prob, "I-DTC-GL", budget=4000, seed=99)
    c = minimize(prob, "I-DTC-GL", budget=4000, seed=1, tie_break="first")
    assert a.f == b.f and np.array_equal(a.x, b.x)
    assert not np.array_equal(a.history, c.history)


def test_pareto_front_groups_strict_and_from_large_to_small() -> None:
    idx = np.array([10, 11, -1, 13, 14])
    val = np.array([5.0, 5.0, np.inf, 2.0, 3.0])
    assert pareto_front_groups(idx, val) == [10, 13]


def test_birmin_partition_invariants() -> None:
    prob = Recorder(dim=3)
    ev = Evaluator(prob, 2001)
    _it, part = make_optimizer("BIRMIN", local_search=False).partition(prob, ev)
    P1, P2, G = part["P1"], part["P2"], part["G"]
    d = P1.shape[1]
    k, m = np.divmod(G, d)
    side = 2.0 ** -(k[:, None] + (np.arange(d)[None, :] < m[:, None]))
    assert np.isclose(np.sum(2.0 ** -G), 1.0)  # bisections tile the cube
    assert np.allclose(np.abs(P2 - P1), side / 3)  # two points on a diagonal, a third apart
    lo_c = np.minimum(P1, P2) - side / 3
    hi_c = np.maximum(P1, P2) + side / 3
    assert np.all(lo_c >= -1e-15) and np.all(hi_c <= 1 + 1e-15)
    assert np.all((P1 > 0) & (P1 < 1) & (P2 > 0) & (P2 < 1))
    assert ev.nfev == 2001 <= 2 * len(G)  # the last batch is truncated at the budget
    f1, f2 = part["F1"], part["F2"]
    fin = np.isfinite(f1)
    assert np.allclose(f1[fin], prob.fun(prob.lower + P1[fin] * (prob.upper - prob.lower)))
    assert np.count_nonzero(~np.isfinite(np.concatenate([f1, f2]))) == 2 * len(G) - 2001


def test_birmin_local_search_counts_in_budget() -> None:
    prob = Recorder(dim=4)
    ev = Evaluator(prob, 5000)
    _, part = make_optimizer("BIRMIN").partition(prob, ev)
    n_rect = len(part["G"])
    assert int(part["n_local"]) >= 1
    assert ev.nfev == 5000 == len(prob.points)
    assert ev.nfev <= 2 * n_rect + int(part["local_evals"])
    assert np.all(prob.points >= prob.lower) and np.all(prob.points <= prob.upper)


def test_birmin_deterministic_and_beats_its_start() -> None:
    prob = rotated_ellipsoid(5)
    a = minimize(prob, "BIRMIN", budget=3000, seed=0)
    b = minimize(prob, "BIRMIN", budget=3000, seed=7)
    assert a.f == b.f and a.nfev == 3000
    assert a.f < 1e-3 < a.history[0, 1]


def test_birmin_presets_and_overrides() -> None:
    study = make_optimizer("BIRMIN").local_settings(15)
    assert study["method"] == "SLSQP" and study["max_evals"] == 15_000 and study["fd"] == "central"
    assert study["max_iter"] == 400 and study["step_tol"] == 1e-20
    dgo = make_optimizer("BIRMIN", preset="directgo").local_settings(15)
    assert dgo["method"] == "trust-constr" and dgo["max_evals"] == 3000 and dgo["fd"] == "forward"
    over = make_optimizer("BIRMIN", ls_max_evals=77, ls_fd="forward", ls_method="trust-constr").local_settings(15)
    assert over["max_evals"] == 77 and over["fd"] == "forward" and over["method"] == "trust-constr"


@pytest.mark.parametrize("preset", ["study", "directgo"])
def test_birmin_presets_count_their_local_evaluations(preset: str) -> None:
    prob = Recorder(dim=4)
    ev = Evaluator(prob, 6000)
    _, part = make_optimizer("BIRMIN", preset=preset).partition(prob, ev)
    assert int(part["n_local"]) >= 1 and int(part["local_evals"]) > 0
    assert ev.nfev == 6000 == len(prob.points)
    assert np.all(prob.points >= prob.lower) and np.all(prob.points <= prob.upper)


def test_hull_points_keeps_collinear_and_lower_hull() -> None:
    x = np.array([0.0, 1.0, 2.0, 3.0, 1.5])
    y = np.array([0.0, 1.0, 2.0, 0.0, 5.0])
    h = set(hull_points(x, y).tolist())
    assert h == {0, 3, 4}  # interior points dropped
    x2 = np.array([0.0, 1.0, 2.0, 1.0])
    y2 = np.array([0.0, 0.0, 0.0, -1.0])
    assert set(hull_points(x2, y2).tolist()) == {0, 1, 2, 3}  # collinear (1, 0) kept


@pytest.mark.parametrize(("name", "opts", "frag"), [
    ("I-DTC-GL", {"tie_break": "last"}, "tie_break"),
    ("I-DTC-GL", {"max_level": 0}, "max_level"),
    ("BIRMIN", {"ls_method": "BFGS"}, "ls_method"),
    ("BIRMIN", {"ep": -1.0}, "ep"),
    ("BIRMIN", {"ls_max_evals": 0}, "ls_max_evals"),
    ("BIRMIN", {"preset": "matlab"}, "preset"),
    ("BIRMIN", {"ls_fd": "backward"}, "ls_fd"),
])
def test_direct_bad_options(name: str, opts: dict, frag: str) -> None:
    with pytest.raises(InvalidOptionError, match=frag):
        make_optimizer(name, **opts)


def test_direct_time_limit_and_cancel_stop_early() -> None:
    prob = rotated_ellipsoid(4)
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 20

    for name in ("BIRMIN", "I-DTC-GL"):
        calls["n"] = 0
        r = minimize(prob, name, budget=10**6, should_stop=stop)
        assert r.stop_reason.value == "cancelled" and r.nfev < 10**6


def test_two_step_selection_is_the_python_composition() -> None:
    """The compiled selection equals group_argmin + pareto_front_groups + the level filter."""
    from uavcore.optim.algorithms._direct import group_argmin
    from uavcore.optim.algorithms.idtcgl import two_step_selection

    rng = np.random.default_rng(3)
    for trial in range(200):
        n, n_groups, d = int(rng.integers(1, 300)), int(rng.integers(1, 12)), 4
        G = rng.integers(0, n_groups, n)
        F = np.round(rng.random(n), 1)  # many ties: the newest rectangle must win
        dist = np.round(rng.random(n), 1)
        if trial % 7 == 0:
            F[rng.integers(0, n)] = np.nan
        L = rng.integers(0, 5, (n, d)).astype(np.uint8)
        s1 = pareto_front_groups(*group_argmin(F, G, n, n_groups, True))
        seen = set(s1)
        s2 = [i for i in pareto_front_groups(*group_argmin(dist, G, n, n_groups, True)) if i not in seen]
        want = np.asarray(s1[::-1] + s2[::-1], dtype=np.int64)
        want = want[L[want].min(axis=1) < 3] if want.size else want
        got = two_step_selection(F, dist, G, L, n, n_groups, 3)
        assert np.array_equal(got, want), trial


def test_birmin_record_is_the_numpy_bookkeeping() -> None:
    """BIRMIN's compiled bookkeeping equals the NumPy composition it replaced: F1 of the right
    children, F2 of the divided rows, FM = np.minimum, the deepest group, the changed rows and
    the new best as np.argmin over [ib, rows, right] -- with ties, infinities and NaN."""
    from uavcore.optim.algorithms._direct import birmin_record

    rng = np.random.default_rng(5)
    for trial in range(300):
        n = int(rng.integers(3, 40))
        cap = n + 20
        F1, F2 = rng.choice([1.0, 2.0, 3.0, np.inf], size=cap), rng.choice([1.0, 2.0, 3.0, np.inf], size=cap)
        FM = np.minimum(F1, F2)
        G = rng.integers(0, 6, size=cap)
        rows = rng.choice(n, size=int(rng.integers(1, min(n, 8) + 1)), replace=False).astype(np.int64)
        m = rows.size
        fn = rng.choice([0.5, 1.0, 2.0, np.inf, np.nan] if trial % 3 == 0 else [0.5, 1.0, 2.0, np.inf], size=2 * m)
        ib = int(rng.integers(0, n))
        if trial % 7 == 0:
            FM[ib] = np.nan
        want = [a.copy() for a in (F1, F2, FM)]
        right = np.arange(n, n + m)
        want[0][right] = fn[0::2]
        want[1][rows] = fn[1::2]
        want[2][rows] = np.minimum(want[0][rows], want[1][rows])
        want[2][right] = np.minimum(want[0][right], want[1][right])
        cand = np.concatenate([[ib], rows, right])
        want_ib = int(cand[np.argmin(want[2][cand])])
        gmax, changed, new_ib = birmin_record(F1, F2, FM, G, rows, n, fn, ib)
        for got, w in zip((F1, F2, FM), want):
            np.testing.assert_array_equal(got, w)
        assert gmax == G[rows].max() and new_ib == want_ib
        np.testing.assert_array_equal(changed, np.concatenate([rows, right]))


def test_idtcgl_record_is_the_numpy_bookkeeping() -> None:
    """I-DTC-GL's compiled bookkeeping equals the NumPy composition it replaced: the new costs,
    the deepest group, the new best (np.argmin, taken only when strictly better) and the
    squared distances (all rows when the best moved, else the new rows)."""
    from uavcore.optim.algorithms._direct import sq_dist_rows
    from uavcore.optim.algorithms.idtcgl import record_trisection

    rng = np.random.default_rng(9)
    for trial in range(300):
        n, m, d = int(rng.integers(2, 30)), int(rng.integers(1, 5)), 4
        cap = n + 2 * m
        C = rng.random((cap, d))
        F = rng.choice([1.0, 2.0, np.inf], size=cap)
        G = rng.integers(0, 5, size=cap)
        dist = rng.random(cap)
        sel = rng.choice(n, size=min(m, n), replace=False).astype(np.int64)
        fn = rng.choice([0.5, 1.0, 2.0, np.inf, np.nan] if trial % 4 == 0 else [0.5, 1.0, 2.0, np.inf], size=2 * m)
        best, n_groups = int(rng.integers(0, n)), int(rng.integers(1, 6))
        F2, dist2 = F.copy(), dist.copy()
        new = slice(n, n + 2 * m)
        F2[new] = fn
        want_groups = max(n_groups, int(G[n + 2 * m - 1]) + 1, int(G[sel].max()) + 1)
        nb_ = n + int(np.argmin(F2[new]))
        want_best = nb_ if F2[nb_] < F2[best] else best
        sq_dist_rows(C, 0 if want_best != best else n, n + 2 * m, C[want_best], dist2)
        got = record_trisection(C, F, G, dist, sel, n, fn, best, n_groups)
        assert got == (want_best, want_groups)
        np.testing.assert_array_equal(F, F2)
        np.testing.assert_array_equal(dist, dist2)


def test_partition_reserve_and_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    """The DIRECT-type methods reserve their whole partition when it fits (no copies while it
    grows) and start small when the system refuses the reservation; growing from a small start
    gives the same results."""
    from uavcore.optim.algorithms import _direct

    assert _direct.initial_rows(30_001, 30) == 30_001 + 1024
    assert _direct.initial_rows(10, 30) == 10 + 1024  # a short run reserves only what it can use
    assert _direct.initial_rows(10**9, 60) == _direct.RESERVE_BYTES // (8 * 60)
    prob = rotated_ellipsoid(6)
    want = {n: minimize(prob, n, budget=3000, seed=1) for n in ("BIRMIN", "I-DTC-GL")}

    real_empty = np.empty

    def refuse(shape, dtype=float):  # noqa: ANN001, ANN202 - np.empty under strict overcommit
        if isinstance(shape, tuple) and shape[0] > 100:
            raise MemoryError("refused")
        return real_empty(shape, dtype=dtype)

    with monkeypatch.context() as m:
        m.setattr(_direct, "INITIAL_ROWS", 64)
        m.setattr(_direct.np, "empty", refuse)
        assert _direct.empty_rows(500, (3,)).shape == (64, 3)
    with monkeypatch.context() as m:  # a small start: the partitions grow many times
        m.setattr(_direct, "INITIAL_ROWS", 16)
        m.setattr(_direct, "RESERVE_BYTES", 8)
        assert _direct.initial_rows(3001, 6) == 16
        for n, r in want.items():
            again = minimize(prob, n, budget=3000, seed=1)
            assert again.f == r.f and again.nfev == r.nfev and np.array_equal(again.x, r.x)


def test_partitions_in_memory_maps_and_their_refusal(monkeypatch: pytest.MonkeyPatch) -> None:
    """Large partition arrays are anonymous memory maps (writable, the requested shape and type);
    runs with every array mapped give the same results; a refused map is a MemoryError, and a
    refused reservation starts small."""
    import mmap

    from uavcore.optim.algorithms import _direct

    def mapped(x: np.ndarray) -> bool:
        while isinstance(x, np.ndarray):
            x = x.base
        return isinstance(getattr(x, "obj", x), mmap.mmap)  # through NumPy's memoryview of the map

    a = _direct.rows_like(_direct.MAP_FROM // 8, (), np.float64)
    assert mapped(a) and a.flags.writeable and a.shape == (_direct.MAP_FROM // 8,)
    b = _direct.rows_like(10, (3,), np.uint8)
    assert b.shape == (10, 3) and b.dtype == np.uint8 and not mapped(b)
    prob = rotated_ellipsoid(6)
    want = {n: minimize(prob, n, budget=3000, seed=1) for n in ("BIRMIN", "I-DTC-GL")}
    with monkeypatch.context() as m:
        m.setattr(_direct, "MAP_FROM", 0)
        c = _direct.grow(_direct.rows_like(4, (2,)), 9, 100)
        assert mapped(c) and c.shape == (9, 2)
        for n, r in want.items():
            again = minimize(prob, n, budget=3000, seed=1)
            assert again.f == r.f and again.nfev == r.nfev and np.array_equal(again.x, r.x)

    def refuse(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202 - mmap under strict overcommit
        raise OSError(12, "Cannot allocate memory")

    with monkeypatch.context() as m:
        m.setattr(_direct, "MAP_FROM", 4096)
        m.setattr(_direct, "INITIAL_ROWS", 64)
        m.setattr(_direct.mmap, "mmap", refuse)
        with pytest.raises(MemoryError, match="cannot map"):
            _direct.rows_like(500, (3,))
        assert _direct.empty_rows(500, (3,)).shape == (64, 3)  # 64 rows: 1 536 bytes, below the map size


@pytest.mark.parametrize("lazy_from", [0, 3000, 2**62])
def test_idtcgl_lazy_distances_select_what_recomputing_selects(lazy_from: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """I-DTC-GL's lazy distances (bounds from stale distances, exact recomputation only where a
    rectangle may be its group's nearest) give the very partition and result of recomputing
    every distance when the best moves: lazy from the start, switched on mid-run, or never --
    on a smooth function and on UAV instances at DV 5 and 20."""
    import uavcore
    from uavcore.optim.algorithms import idtcgl
    from uavcore.optim.algorithms.idtcgl import IDTCGL

    problems = [(rotated_ellipsoid(8), 6000), (uavcore.Problem(uavcore.load_instance(3), 5, parallel=False), 9000),
                (uavcore.Problem(uavcore.load_instance(40), 20, parallel=False), 6000)]
    for prob, budget in problems:
        ref_it, ref = IDTCGL().partition(prob, Evaluator(prob, budget))  # the default: recomputing here
        with monkeypatch.context() as m:
            m.setattr(idtcgl, "LAZY_FROM", lazy_from)
            ev = Evaluator(prob, budget)
            it, part = IDTCGL().partition(prob, ev)
        assert it == ref_it
        for k in ("C", "L", "F", "G"):
            assert np.array_equal(part[k], ref[k]), k
        assert ev.nfev == budget
