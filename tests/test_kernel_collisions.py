"""Property tests: the collision count (the feasibility fact) against the plain reference.

``Problem.collisions`` (Numba, :func:`uavcore.model._kernels.collisions_batch`) must equal
:func:`uavcore.model._reference.collisions` exactly, on the adversarial scenarios of the cost's
property tests (threats at exactly ``R + D`` from a segment, zero-length segments, clipped paths,
finite-height threats, terrain clearance) plus threats centred off the map. It must also agree
with the cost: with ``J_pen`` charged once per collision, ``F2 >= count * J_pen``, and a path with
no collision has ``F2 < J_pen`` (each non-colliding pair costs at most ``S``).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_kernel_properties import scenarios

from uavcore.model import _reference as R
from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.model.problem import Problem


@st.composite
def scenarios_off_map(draw: st.DrawFn) -> tuple[Instance, int, ModelOptions, np.ndarray]:
    """The cost's scenarios, plus up to three threats centred beyond the map edges."""
    inst, n, opts, X = draw(scenarios())
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    extra = []
    for _ in range(draw(st.integers(0, 3))):
        side = draw(st.sampled_from(["left", "right", "below", "above"]))
        R_ = float(rng.uniform(0.5, max(inst.rows, inst.cols)))
        off = float(rng.uniform(0.0, 1.5 * R_))
        x = float(rng.uniform(1, inst.cols))
        y = float(rng.uniform(1, inst.rows))
        x, y = {"left": (1 - off, y), "right": (inst.cols + off, y), "below": (x, 1 - off),
                "above": (x, inst.rows + off)}[side]
        if all(math.hypot(p[0] - x, p[1] - y) >= R_ + inst.drone_size for p in (inst.start, inst.goal)):
            extra.append([x, y, 0.0, R_])
    if not extra:
        return inst, n, opts, X
    threats = np.vstack([inst.threats, np.array(extra)])
    heights = np.concatenate([inst.threat_heights, np.full(len(extra), np.inf)])
    return inst.with_changes(threats=threats, threat_heights=heights), n, opts, X


def _check(inst: Instance, n: int, opts: ModelOptions, X: np.ndarray) -> None:
    prob = Problem(inst, n, opts)
    got = prob.collisions(X)
    want = np.array([R.collisions(x, inst, opts) for x in X])
    assert got.dtype == np.int64
    assert (got == want).all(), f"kernel {got.tolist()} != reference {want.tolist()}"
    assert (prob.feasible(X) == (want == 0)).all()
    terms = prob.breakdown(X)
    jpen = prob.j_pen
    for c, t in zip(got, terms):
        if c < 0:
            assert np.isnan(t).all()
            continue
        if math.isfinite(jpen) and jpen >= 1.0 and not opts.terrain_clearance:
            # (the cost's clearance term samples each segment; the count checks every cell it passes)
            assert t[1] >= c * jpen * (1 - 1e-12)
        if c == 0 and not opts.terrain_clearance:
            # every pair costs at most S, so F2 <= pairs * S; below J_pen here means no J_pen was charged
            assert t[1] <= (n + 1) * inst.n_threats * inst.danger_dist + 1e-9


@settings(max_examples=max(400, settings.default.max_examples))
@given(scenarios_off_map())
def test_collisions_match_reference(case: tuple[Instance, int, ModelOptions, np.ndarray]) -> None:
    _check(*case)


def test_exact_boundary_and_non_finite_rows() -> None:
    H = np.zeros((50, 50))
    # the straight path y = 10 passes R + D = 6 (to rounding) from the threat at (25, 4): not a collision
    inst = Instance(H=H, threats=[[25.0, 4.0, 0.0, 5.0]], start=[1, 10, 150], goal=[50, 10, 150])
    prob = Problem(inst, 1)
    x_mid = np.array([24.5, 0.0, math.pi / 2])  # waypoint on the line, (25.5, 10)
    assert prob.collisions(x_mid).tolist() == [0]
    closer = inst.with_changes(threats=[[25.0, 4.001, 0.0, 5.0]])
    assert Problem(closer, 1).collisions(x_mid).tolist() == [1]  # the first segment passes 5.999 < R + D
    assert prob.collisions(np.array([np.nan, 0.0, 0.0])).tolist() == [-1]
    assert R.collisions([np.nan, 0.0, 0.0], inst) == -1


def test_long_collision_free_path_is_feasible_although_its_cost_exceeds_j_pen() -> None:
    """The issue's case: a flat 2000 x 2000 map, no threats, (100, 100) -> (1900, 1900)."""
    inst = Instance(H=np.zeros((2000, 2000)), threats=None, start=[100, 100, 150], goal=[1900, 1900, 150])
    prob = Problem(inst, 5)
    x = np.tile([2 * math.hypot(1800, 1800) / 5 / 2, 0.0, math.pi / 4], 5)
    f = prob.cost(x)
    assert f > prob.j_pen  # the old threshold called this path infeasible
    assert prob.collisions(x).tolist() == [0] and prob.feasible(x).tolist() == [True]


def test_finite_height_and_clearance_counts() -> None:
    H = np.zeros((60, 60))
    H[:, 30] = 500.0  # a wall the path cannot clear
    inst = Instance(H=H, threats=[[30.0, 45.0, 0.0, 4.0]], threat_heights=[50.0],
                    start=[5, 45, 150], goal=[55, 45, 150])
    x = np.array([25.0, 0.0, math.pi / 2])  # waypoint (30, 45): right on the wall and the threat
    faithful = Problem(inst, 1)
    assert faithful.collisions(x).tolist() == [2]  # unbounded cylinder: both segments
    above = Problem(inst, 1, ModelOptions(finite_height_threats=True))
    assert above.collisions(x).tolist() == [0]  # the segments fly above the 50 m top
    wall = Problem(inst, 1, ModelOptions(finite_height_threats=True, terrain_clearance=True))
    assert wall.collisions(x).tolist() == [R.collisions(x, inst, wall.options)]


def test_clearance_verdict_checks_every_cell_a_segment_passes_over() -> None:
    """A 1000 m wall 3 or 10 cells wide across a flat map, a straight path at 150 m through it:
    the cost's samples may all miss the wall, the verdict must not."""
    for width in (3, 10):
        H = np.zeros((300, 300))
        H[:, 150:150 + width] = 1000.0
        inst = Instance(H=H, threats=None, start=[50, 150, 150], goal=[250, 150, 150])
        opts = ModelOptions(terrain_clearance=True)
        prob = Problem(inst, 1, opts)
        x = np.array([100.0, 0.0, math.pi / 2])  # one waypoint at (150, 150): on the wall's first column
        x_off = np.array([10.0, 0.0, math.pi / 2])  # waypoint at (60, 150): both segments level at 150 m
        assert prob.breakdown(x_off)[0, 1] == 0.0  # the cost's 12 samples of the long segment all miss the wall
        assert prob.collisions(x_off).tolist() == [1] == [R.collisions(x_off, inst, opts)]
        assert prob.feasible(x_off).tolist() == [False]
        assert R.segment_below_terrain(H, (60.0, 150.0), (250.0, 150.0), 150.0, 150.0, 0.0)
        assert prob.collisions(x).tolist() == [R.collisions(x, inst, opts)]
    # a segment that clears everything, and one that touches a single cell at its corner
    H = np.zeros((20, 20))
    H[10, 10] = 500.0  # cell (col 11, row 11): x, y in [10.5, 11.5)
    assert not R.segment_below_terrain(H, (1.0, 1.0), (20.0, 5.0), 100.0, 100.0, 0.0)
    assert R.segment_below_terrain(H, (1.0, 1.0), (20.0, 20.0), 100.0, 100.0, 0.0)  # the diagonal crosses it
    assert not R.segment_below_terrain(H, (1.0, 1.0), (20.0, 20.0), 600.0, 600.0, 0.0)


@settings(max_examples=300)
@given(st.integers(0, 2**32 - 1))
def test_exact_clearance_count_is_at_least_the_sampled_one(seed: int) -> None:
    rng = np.random.default_rng(seed)
    H = rng.uniform(0, 300, size=(40, 40))
    inst = Instance(H=H, threats=None, start=[2, 2, 150], goal=[38, 38, 150])
    opts = ModelOptions(terrain_clearance=True, clearance_samples=int(rng.integers(1, 15)))
    prob = Problem(inst, 3, opts)
    X = prob.random(8, rng)
    got = prob.collisions(X)
    assert got.tolist() == [R.collisions(x, inst, opts) for x in X]
    sampled = np.round(prob.breakdown(X)[:, 1] / prob.j_pen)  # no threats: F2 is J_pen per sampled violation
    assert (got >= sampled).all()
