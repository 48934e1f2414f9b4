"""BIRMIN's group minima kept in heaps select exactly what the full rescan selects."""

from __future__ import annotations

import numpy as np
import pytest

import uavcore
import uavcore.optim.algorithms.birmin as birmin_mod
from uavcore.optim.algorithms._birmin_select import GroupMinima, find_po
from uavcore.optim.problems import FunctionProblem, sphere


def _run(problem, budget: int, heap_from: int | None, monkeypatch: pytest.MonkeyPatch):
    if heap_from is not None:
        monkeypatch.setattr(birmin_mod, "GroupMinima", lambda: GroupMinima(heap_from=heap_from))
    try:
        return uavcore.minimize(problem, "BIRMIN", budget=budget, seed=1)
    finally:
        monkeypatch.undo()


@pytest.mark.parametrize("make", [lambda: uavcore.Problem(uavcore.load_instance(1), 5), lambda: sphere(6)])
def test_heaps_from_the_start_give_the_same_run(make, monkeypatch: pytest.MonkeyPatch) -> None:
    problem = make()
    scan = _run(problem, 6000, 10**9, monkeypatch)  # never switches: the full rescan every iteration
    heap = _run(problem, 6000, 0, monkeypatch)  # heaps from the first iteration
    default = _run(problem, 6000, None, monkeypatch)
    for r in (heap, default):
        assert r.f == scan.f and r.nfev == scan.nfev and r.nit == scan.nit
        assert np.array_equal(r.x, scan.x) and np.array_equal(r.history, scan.history)


def test_nan_values_fall_back_to_the_scan(monkeypatch: pytest.MonkeyPatch) -> None:
    """A NaN cost (no heap order) switches to the full scan: the run still matches it."""

    def f(X: np.ndarray) -> np.ndarray:
        v = np.sum((X - 0.3) ** 2, axis=1)
        return np.where(X[:, 0] > 0.8, np.nan, v)

    problem = FunctionProblem(f, np.zeros(4), np.ones(4), "nan-corner")
    scan = _run(problem, 3000, 10**9, monkeypatch)
    heap = _run(problem, 3000, 0, monkeypatch)
    assert heap.nit == scan.nit and np.array_equal(heap.x, scan.x) and heap.nfev == scan.nfev


@pytest.mark.parametrize("pick", ["selected", "random"])
def test_select_matches_find_po_step_by_step(pick: str) -> None:
    """Random divisions of a synthetic partition: every selection equals find_po's. BIRMIN divides
    selected rectangles (group minima); dividing random ones as well checks that the minima kept
    for the groups no division touched stay right."""
    rng = np.random.default_rng(5)
    cap = 4000
    FM = np.empty(cap)
    G = np.zeros(cap, dtype=np.int64)
    FM[0] = 1.0
    n, n_groups, d = 1, 1, 3
    gm = GroupMinima(heap_from=0)
    changed = np.zeros(0, dtype=np.int64)
    diam = 2.0 ** -np.arange(64.0)
    for _ in range(600):
        got = gm.select(FM, G, n, changed, n_groups, diam[:n_groups], 0.0, 0, d, 1e-4)
        want = find_po(FM, G, n, n_groups, diam[:n_groups], 0.0, 0, d, 1e-4)
        assert np.array_equal(got, want)
        rows = got[: 3]
        if pick == "random":
            rows = np.unique(np.concatenate([rows, rng.integers(0, n, 4)]))
        m = rows.size
        if n + m > cap:
            break
        G[rows] += 1
        FM[rows] = np.round(rng.random(m), 2)  # ties are common: the lowest index must win
        right = np.arange(n, n + m)
        G[right] = G[rows]
        FM[right] = np.round(rng.random(m), 2)
        n += m
        n_groups = max(n_groups, int(G[:n].max()) + 1)
        changed = np.concatenate([rows, right])


def test_flat_heaps_pop_in_value_then_index_order() -> None:
    """The per-group heaps give their entries back smallest value first, lowest index on ties (as
    ``heapq`` on ``(value, index)`` tuples), across their growth from 16 entries."""
    from uavcore.optim.algorithms._birmin_select import _build_heaps, _pop, _push

    rng = np.random.default_rng(3)
    n = 700
    FM = np.round(rng.random(n), 2)
    FM[::50] = np.inf
    G = rng.integers(0, 3, n).astype(np.int64)
    hs = np.zeros(4, dtype=np.int64)
    hv, hi = _build_heaps(FM, G, n, np.zeros(1, dtype=np.bool_), hs)
    _push(hv, hi, hs, 3, 0.5, n)  # a new group
    for g in range(4):
        want = sorted((FM[i], i) for i in range(n) if G[i] == g) + ([(0.5, n)] if g == 3 else [])
        got = []
        while hs[g] > 0:
            got.append((hv[g][0], hi[g][0]))
            _pop(hv[g], hi[g], hs, g)
        assert got == want
