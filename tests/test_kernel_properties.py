"""Property tests: the Numba cost kernel equals the plain-Python reference.

Every path through the kernel is checked against :mod:`uavcore.model._reference` (an
independent, shortcut-free coding of docs/cost-model.md) to a relative difference of 1e-9, term by
term and in total: the serial batch, the parallel batch and ``cost_one``.

The inputs are random *and* adversarial: tiny maps, paths clipped against the map edges
and the altitude band, zero-length projected segments (r = 0, vertical steps, repeated
points, the start equal to the first waypoint), moves that land exactly on integer and
half-integer cells (MATLAB rounding), threats centred on the path and threats placed at
exactly ``R + D`` and ``R + D + S`` from a segment, no threats at all, and the extended
mode (terrain clearance, finite-height threats, a ``j_pen`` override including inf,
other weights and angle thresholds).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavcore.model import _kernels as K
from uavcore.model import _reference as R
from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.model.problem import Problem

REL = 1e-9


def assert_close(got: np.ndarray, want: np.ndarray, what: str) -> None:
    """Relative difference <= REL elementwise; inf must match inf and NaN must match NaN."""
    got = np.asarray(got, dtype=float)
    want = np.asarray(want, dtype=float)
    assert got.shape == want.shape, what
    same_nan = np.isnan(got) == np.isnan(want)
    assert same_nan.all(), f"{what}: NaN mismatch\n got={got}\nwant={want}"
    fin = np.isfinite(want) & np.isfinite(got)
    assert (np.isinf(got) == np.isinf(want)).all(), f"{what}: inf mismatch\n got={got}\nwant={want}"
    assert (got[np.isinf(got)] == want[np.isinf(want)]).all(), f"{what}: inf sign mismatch"
    diff = np.abs(got[fin] - want[fin])
    scale = np.maximum(np.abs(want[fin]), np.abs(got[fin]))
    bad = diff > REL * scale
    assert not bad.any(), f"{what}: relative difference {np.max(diff / np.where(scale > 0, scale, 1))}\n" \
                          f" got={got}\nwant={want}"


# ------------------------------------------------------------------ strategies
MOVES = ("uniform", "uniform", "uniform", "zero", "vertical", "lattice", "lattice", "huge", "wild")
AXES = (0.0, math.pi / 2, math.pi, -math.pi / 2)


def _coordinate(draw: st.DrawFn, rng: np.random.Generator, hi: int) -> float:
    kind = draw(st.sampled_from(["int", "float", "edge"]))
    if kind == "int":
        return float(rng.integers(1, hi + 1))
    if kind == "edge":
        return float(draw(st.sampled_from([1, hi])))
    return float(rng.uniform(1.0, hi))


def _move(draw: st.DrawFn, rng: np.random.Generator, r_max: float, phi0: float, size: int) -> list[float]:
    kind = draw(st.sampled_from(MOVES))
    if kind == "uniform":
        return [rng.uniform(0, r_max), rng.uniform(-math.pi / 4, math.pi / 4),
                rng.uniform(phi0 - math.pi / 4, phi0 + math.pi / 4)]
    if kind == "zero":  # repeated point (the start equal to the first waypoint when first)
        return [0.0, rng.uniform(-math.pi / 4, math.pi / 4), rng.uniform(-math.pi, math.pi)]
    if kind == "vertical":  # (almost) zero-length projection, z moves and is clipped
        return [rng.uniform(0, 3 * r_max), draw(st.sampled_from([math.pi / 2, -math.pi / 2])), phi0]
    if kind == "lattice":  # axis-aligned move of an integer or half-integer length: exact coordinates
        r = float(rng.integers(0, size + 1)) + draw(st.sampled_from([0.0, 0.0, 0.5]))
        return [r, 0.0, draw(st.sampled_from(AXES))]
    if kind == "huge":  # clipped against the map edges
        return [10.0 * size + r_max, rng.uniform(-math.pi / 4, math.pi / 4), rng.uniform(-math.pi, math.pi)]
    # out-of-bounds values (negative r, angles beyond the box)
    return [rng.uniform(-r_max, 2 * r_max), rng.uniform(-2 * math.pi, 2 * math.pi),
            rng.uniform(-2 * math.pi, 2 * math.pi)]


def _threat(draw: st.DrawFn, rng: np.random.Generator, path: list[list[float]], rows: int, cols: int,
            D: float, S: float) -> list[float]:
    kind = draw(st.sampled_from(["random", "centre_on_path", "boundary", "boundary"]))
    R_ = float(rng.integers(1, max(2, min(rows, cols) // 3) + 1)) if draw(st.booleans()) else \
        float(rng.uniform(0.05, max(rows, cols) / 3))
    if kind == "random":
        return [float(rng.uniform(1, cols)), float(rng.uniform(1, rows)), 0.0, R_]
    j = int(rng.integers(0, len(path) - 1))
    a, b = path[j], path[j + 1]
    if kind == "centre_on_path":
        t = draw(st.sampled_from([0.0, 0.5, 1.0]))
        return [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), 0.0, R_]
    # exactly R + D or R + D + S from an end point or the middle of a segment, along an axis
    t = draw(st.sampled_from([0.0, 0.5, 1.0]))
    qx, qy = a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
    off = (R_ + D + S) if draw(st.booleans()) else (R_ + D)
    dx, dy = draw(st.sampled_from([(1, 0), (-1, 0), (0, 1), (0, -1)]))
    return [qx + dx * off, qy + dy * off, 0.0, R_]


@st.composite
def scenarios(draw: st.DrawFn) -> tuple[Instance, int, ModelOptions, np.ndarray]:
    """A small instance, a number of waypoints, model options and a batch of vectors."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    rows = draw(st.sampled_from([2, 3, 5, 17, 40, 64]))
    cols = draw(st.sampled_from([2, 4, 9, 31, 64]))
    hkind = draw(st.sampled_from(["flat", "int", "float", "steep"]))
    if hkind == "flat":
        H = np.full((rows, cols), float(rng.uniform(-50, 50)))
    elif hkind == "int":
        H = rng.integers(-20, 300, (rows, cols)).astype(float)
    elif hkind == "float":
        H = rng.normal(100, 60, (rows, cols))
    else:
        H = np.cumsum(rng.normal(0, 40, (rows, cols)), axis=1)
    zmin, zmax = draw(st.sampled_from([(100.0, 200.0), (100.0, 200.0), (0.0, 10.0), (5.0, 500.0)]))
    D = draw(st.sampled_from([1.0, 1.0, 0.5, 3.0]))
    S = draw(st.sampled_from([10.0, 10.0, 0.0, 2.5]))

    def endpoint() -> list[float]:
        z = draw(st.sampled_from([150.0, 0.0, float(rng.uniform(0, 300))]))
        return [_coordinate(draw, rng, cols), _coordinate(draw, rng, rows), z]

    start = endpoint()
    goal = endpoint()
    if start[:2] == goal[:2]:
        goal[0] = 1.0 if start[0] != 1.0 else float(cols)
    base = Instance(H=H, threats=None, start=start, goal=goal, zmin=zmin, zmax=zmax,
                    drone_size=D, danger_dist=S, j_pen=draw(st.sampled_from([1e4, 1e4, 50.0])))
    n = draw(st.integers(1, 7))
    prob0 = Problem(base, n)
    r_max, phi0 = float(prob0.upper[0]), float(prob0.lower[2] + math.pi / 4)
    pop = draw(st.integers(1, 5))
    X = np.array([[v for _ in range(n) for v in _move(draw, rng, r_max, phi0, max(rows, cols))]
                  for _ in range(pop)])

    # threats are placed against the decoded paths (the decoding does not depend on them)
    paths = [R.decode(x, base.start, base.goal, base.limits, zmin, zmax) for x in X]
    threats = []
    for _ in range(draw(st.integers(0, 6))):
        t = _threat(draw, rng, paths[int(rng.integers(0, pop))], rows, cols, D, S)
        inside = 1 <= t[0] <= cols and 1 <= t[1] <= rows
        clear = all(math.hypot(p[0] - t[0], p[1] - t[1]) >= t[3] + D for p in (start, goal))
        if inside and clear:
            threats.append(t)
    k = len(threats)
    heights = None
    opts = ModelOptions()
    if draw(st.booleans()):  # non-faithful / extended options
        finite = draw(st.booleans())
        if finite and k:
            heights = []
            path = paths[0]  # threats of the first vector's path get their tops against it
            for t in threats:
                kind = draw(st.sampled_from(["unbounded", "random", "top_at_path_point"]))
                t[2] = float(rng.uniform(H.min() - 50, H.max() + 50))
                heights.append(math.inf if kind == "unbounded" else float(rng.uniform(1, 400)))
                if kind == "top_at_path_point":  # the top exactly at the nearest segment's lower end
                    j = min(range(len(path) - 1), key=lambda j: R.dist_p2s(t[:2], path[j][:2], path[j + 1][:2]))
                    z_abs = min(q[2] + base.terrain_at(q[0], q[1]) for q in path[j:j + 2])
                    if z_abs > 0:
                        t[2], heights[-1] = 0.0, z_abs
        opts = ModelOptions(
            weights=tuple(draw(st.sampled_from([0.0, 1.0, 5.0, 10.0, 0.3])) for _ in range(4)),
            turning_max=draw(st.sampled_from([45.0, 0.0, 90.0, 180.0, 12.5])),
            climb_max=draw(st.sampled_from([45.0, 0.0, 90.0, 180.0, 30.0])),
            j_pen=draw(st.sampled_from([None, 1.0, 1e4, math.inf])),
            terrain_clearance=draw(st.booleans()),
            clearance_margin=draw(st.sampled_from([0.0, 5.0, 80.0])),
            clearance_samples=draw(st.integers(1, 15)),
            finite_height_threats=finite,
        )
    inst = base.with_changes(threats=np.array(threats, dtype=float).reshape(-1, 4), threat_heights=heights)
    return inst, n, opts, X


def _kernel_everything(prob: Problem, X: np.ndarray) -> tuple[np.ndarray, ...]:
    args = prob.kernel_args
    pop = X.shape[0]
    f_s, t_s = np.empty(pop), np.empty((pop, 4))
    K.cost_batch_serial(X, *args, f_s, t_s)
    f_p, t_p = np.empty(pop), np.empty((pop, 4))
    K.cost_batch_parallel(X, *args, f_p, t_p)
    f_only = np.empty(pop)
    K.cost_batch_serial(X, *args, f_only, np.empty((0, 4)))
    f_one = np.array([K.cost_one(np.ascontiguousarray(x), *args) for x in X])
    return f_s, t_s, f_p, t_p, f_only, f_one


def _check(inst: Instance, n: int, opts: ModelOptions, X: np.ndarray) -> None:
    prob = Problem(inst, n, opts)
    f_s, t_s, f_p, t_p, f_only, f_one = _kernel_everything(prob, X)
    t_ref = np.array([R.terms(x, inst, opts) for x in X])
    f_ref = np.array([R.cost(x, inst, opts) for x in X])
    assert_close(t_s, t_ref, "serial terms")
    assert_close(f_s, f_ref, "serial total")
    assert_close(t_p, t_ref, "parallel terms")
    assert_close(f_p, f_ref, "parallel total")
    assert_close(f_only, f_ref, "serial total without terms")
    assert_close(f_one, f_ref, "cost_one")


# at least 400 examples; more under a profile that asks for more (HYPOTHESIS_PROFILE=thorough)
@settings(max_examples=max(400, settings.default.max_examples))
@given(scenarios())
def test_kernel_matches_reference(case: tuple[Instance, int, ModelOptions, np.ndarray]) -> None:
    _check(*case)


# ------------------------------------------------------------------ suite-sized instances
@pytest.fixture(scope="module")
def suite_instance() -> Instance:
    import uavcore

    return uavcore.load_instance(1)  # 30 threats, 900 x 900


@settings(max_examples=max(25, settings.default.max_examples // 10))
@given(seed=st.integers(0, 2**32 - 1), n=st.sampled_from([5, 10, 20]),
       moves=st.lists(st.sampled_from(MOVES), min_size=1, max_size=4))
def test_kernel_matches_reference_on_suite_instance(suite_instance: Instance, seed: int, n: int,
                                                    moves: list[str]) -> None:
    rng = np.random.default_rng(seed)
    prob = Problem(suite_instance, n)
    X = prob.random(4, rng)
    # splice adversarial moves into the random vectors
    for row, kind in enumerate(moves):
        i = int(rng.integers(0, n))
        if kind == "zero":
            X[row, 3 * i] = 0.0
        elif kind == "vertical":
            X[row, 3 * i + 1] = math.pi / 2
        elif kind == "huge":
            X[row, 3 * i] = 1e4
        elif kind == "lattice":
            X[row, 3 * i: 3 * i + 3] = [float(rng.integers(0, 300)) + 0.5, 0.0, AXES[int(rng.integers(0, 4))]]
    _check(suite_instance, n, ModelOptions(), X)


def test_no_threats_and_two_by_two_map() -> None:
    inst = Instance(H=np.array([[0.0, 10.0], [20.0, 30.0]]), threats=None, start=[1, 1, 150], goal=[2, 2, 150])
    rng = np.random.default_rng(0)
    for n in (1, 3):
        prob = Problem(inst, n)
        X = np.vstack([prob.random(6, rng), np.zeros((1, prob.dim))])
        _check(inst, n, ModelOptions(), X)
        assert (prob.breakdown(X)[:, 1] == 0).all()
