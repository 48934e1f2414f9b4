"""Hand-computed cases of the cost model (docs/cost-model.md), checked on the kernel *and* the reference.

The property tests show that the two implementations agree; these show that what they
agree on is the MATLAB model: rounding, the DistP2S branches, the ``<``/``>`` boundaries
of the threat cost, the F4 fallback, climb angles from absolute altitudes and F3 over the
waypoints only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavcore.model import _reference as R
from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.model.problem import Problem

UP, RIGHT = (0.0, 0.0), (0.0, math.pi / 2)  # (psi, phi): +y and +x moves (phi is measured from +y)


def moves(*steps: tuple[float, tuple[float, float]]) -> np.ndarray:
    """Decision vector from (r, (psi, phi)) steps."""
    return np.array([v for r, (psi, phi) in steps for v in (r, psi, phi)])


def both_terms(inst: Instance, x: np.ndarray, opts: ModelOptions | None = None) -> tuple[np.ndarray, np.ndarray]:
    prob = Problem(inst, len(x) // 3, opts)
    return prob.breakdown(x)[0], np.array(R.terms(x, inst, opts))


def flat(rows: int = 30, cols: int = 30, threats=None, start=(1, 1, 150), goal=(21, 21, 150), **kw) -> Instance:
    return Instance(H=np.zeros((rows, cols)), threats=threats, start=start, goal=goal, **kw)


def test_matlab_rounding_halves_away_from_zero() -> None:
    H = np.arange(100.0).reshape(10, 10) * 10  # H[row, col] = 100 row + 10 col
    inst = Instance(H=H, threats=None, start=[2, 2, 150], goal=[9, 9, 150])
    prob = Problem(inst, 1)
    # y = 2.5 rounds to 3 (row index 2), not to 2 as round-half-even would
    assert prob.decode(moves((0.5, UP)))[1, 2] == 150 + H[2, 1]
    # just below the half: row index 1
    below = np.nextafter(2.5, 0.0) - 2.0  # y = 2.4999999999999996
    assert prob.decode(moves((below, UP)))[1, 2] == 150 + H[1, 1]
    assert R.matlab_round(2.5) == 3 and R.matlab_round(3.5) == 4 and R.matlab_round(-2.5) == -3


def test_decode_clips_each_coordinate_and_continues_from_the_clipped_value() -> None:
    inst = flat(10, 10, start=(5, 5, 150), goal=(9, 9, 150))
    prob = Problem(inst, 2)
    # up by 100 (clipped to y = 10, z stays), then down by 3: from the clipped 10, not from 105
    path = prob.decode(moves((100.0, UP), (3.0, (0.0, math.pi))))
    assert path[1, :2].tolist() == [5.0, 10.0]
    assert path[2, 1] == pytest.approx(7.0, abs=1e-12)
    # z is clipped to [zmin, zmax]: a steep climb stops at 200
    path = prob.decode(moves((100.0, (math.pi / 2, 0.0)), (1.0, UP)))
    assert path[1, 2] == 200.0 and path[2, 2] == 200.0


def test_threat_cost_boundaries() -> None:
    # waypoint = start (zero-length first segment), then a straight segment up x = 1
    x = moves((0.0, UP))
    R_, D, S = 3.0, 1.0, 10.0
    for cx, want_seg2 in ((1 + R_ + D, S), (1 + R_ + D + S, 0.0), (np.nextafter(1 + R_ + D, 0.0), 1e4)):
        inst = flat(threats=[[cx, 11.0, 0.0, R_]], goal=(1, 21, 150))
        k, r = both_terms(inst, x)
        seg1 = R_ + D + S - math.hypot(cx - 1, 10.0)  # zero-length segment: distance to its point
        want = want_seg2 + max(seg1, 0.0)
        assert k[1] == pytest.approx(want, rel=1e-12), cx
        assert r[1] == pytest.approx(want, rel=1e-12), cx


def test_distp2s_branches() -> None:
    a, b = (0.0, 0.0), (10.0, 0.0)
    assert R.dist_p2s((5.0, 3.0), a, b) == 3.0  # perpendicular foot inside
    assert R.dist_p2s((13.0, 4.0), a, b) == 5.0  # beyond b: distance to b
    assert R.dist_p2s((-3.0, -4.0), a, b) == 5.0  # before a
    assert R.dist_p2s((3.0, 4.0), a, a) == 5.0  # zero-length segment


def test_j_pen_per_threat_and_segment_and_override() -> None:
    # one segment through two overlapping threats pays 2 J_pen; inf reproduces SPSO
    inst = flat(threats=[[15.0, 11.0, 0.0, 2.0], [17.0, 11.0, 0.0, 2.0]], start=(1, 11, 150), goal=(25, 11, 150))
    x = moves((0.0, UP))
    k, r = both_terms(inst, x)
    assert k[1] == r[1] == 2e4
    k, r = both_terms(inst, x, ModelOptions(j_pen=math.inf))
    assert math.isinf(k[1]) and math.isinf(r[1])
    assert math.isinf(Problem(inst, 1, ModelOptions(j_pen=math.inf)).cost(x))
    assert Problem(inst, 1).cost(x) >= Problem(inst, 1).j_pen


def test_smoothness_zero_length_fallback() -> None:
    inst = flat(goal=(11, 11, 150))
    # start (1,1) -> w1 (1,11) -> w2 = w1 (r = 0) -> goal (11,11): the zero-length middle segment is
    # replaced by the next one (forward) and the previous one (backward): two 90-degree turns
    x = moves((10.0, UP), (0.0, UP))
    k, r = both_terms(inst, x)
    assert k[3] == pytest.approx(180.0) and r[3] == pytest.approx(180.0)
    # start = w1 (r = 0): nothing before it, the zero vector stays (turn atan2(0, 0) = 0); one turn
    x = moves((0.0, UP), (10.0, UP))
    k, r = both_terms(inst, x)
    assert k[3] == pytest.approx(90.0) and r[3] == pytest.approx(90.0)


def test_turning_threshold_is_strict() -> None:
    # (1,1) -> (1,11) -> goal (11,21): segments (0,10) and (10,10), a turn of exactly 45.0 degrees
    x = moves((10.0, UP))
    k, r = both_terms(flat(goal=(11, 21, 150)), x)
    assert k[3] == r[3] == 0.0  # not > 45: nothing added (the kernel's cosine pre-filter must not skip wrongly)
    # a hair sharper: the whole angle is added
    k, r = both_terms(flat(goal=(np.nextafter(11.0, 12.0), 21, 150)), x)
    assert k[3] == pytest.approx(45.0) and k[3] == r[3] and k[3] > 0
    # thresholds are options: with 44 degrees the 45-degree corner counts
    k, r = both_terms(flat(goal=(11, 21, 150)), x, ModelOptions(turning_max=44.0))
    assert k[3] == r[3] == 45.0


def test_climb_angles_use_absolute_altitudes() -> None:
    H = np.zeros((30, 30))
    H[:, 5:] = 100.0  # a 100 m step from column 6 on
    inst = Instance(H=H, threats=None, start=[1, 1, 150], goal=[11, 11, 150])
    x = moves((10.0, UP))  # (1,1) -> (1,11) flat, then -> (11,11) climbing 100 m over 10 cells
    k, r = both_terms(inst, x)
    climb = math.degrees(math.atan2(100.0, 10.0))
    assert k[3] == pytest.approx(90.0 + climb) and r[3] == pytest.approx(90.0 + climb)
    # F1 is 3-D with absolute altitudes too
    assert k[0] == pytest.approx(10.0 + math.hypot(10.0, 100.0))


def test_altitude_term_counts_the_waypoints_only() -> None:
    inst = flat(start=(1, 1, 0), goal=(21, 21, 0))  # start/goal at ground level: not counted
    x = moves((1.0, UP), (1.0, UP), (1.0, UP))  # waypoints clipped up to zmin = 100
    k, r = both_terms(inst, x)
    assert k[2] == r[2] == 3 * 50.0


def test_extended_terrain_clearance_goes_to_f2() -> None:
    H = np.zeros((30, 30))
    H[10:13, :] = 400.0  # a ridge across the map at rows 11..13
    inst = Instance(H=H, threats=None, start=[5, 1, 150], goal=[5, 25, 150])
    x = moves((0.0, UP))  # a single straight segment over the ridge
    off, _ = both_terms(inst, x)
    on, ref = both_terms(inst, x, ModelOptions(terrain_clearance=True, clearance_samples=24))
    assert off[1] == 0.0
    assert on[1] == ref[1] == 1e4  # one offending segment, one J_pen
    assert (on[[0, 2, 3]] == off[[0, 2, 3]]).all()


def test_extended_finite_height_threats() -> None:
    threats = [[15.0, 11.0, 0.0, 2.0]]
    low = Instance(H=np.zeros((30, 30)), threats=threats, start=[1, 11, 150], goal=[21, 11, 150],
                   threat_heights=[100.0])
    x = moves((0.0, UP))
    faithful, _ = both_terms(low, x)
    ext, ref = both_terms(low, x, ModelOptions(finite_height_threats=True))
    assert faithful[1] == 1e4  # unbounded cylinder in faithful mode
    assert ext[1] == ref[1] == 0.0  # the path flies over the 100 m tall cylinder
    tall = low.with_changes(threat_heights=[150.0])  # top exactly at the path: still counts (lower end < top fails)
    ext, ref = both_terms(tall, x, ModelOptions(finite_height_threats=True))
    assert ext[1] == ref[1] == 0.0
    taller = low.with_changes(threat_heights=[np.nextafter(150.0, 200.0)])
    ext, ref = both_terms(taller, x, ModelOptions(finite_height_threats=True))
    assert ext[1] == ref[1] == 1e4


def test_non_finite_rows_give_nan_in_the_kernel() -> None:
    from uavcore.model import _kernels as K

    inst = flat()
    prob = Problem(inst, 2)
    X = np.array([[1.0, 0.0, 0.0, np.nan, 0.0, 0.0], [1.0, 0.0, 0.0, np.inf, 0.0, 0.0], [1.0, 0, 0, 1.0, 0, 0]])
    out, terms = np.empty(3), np.empty((3, 4))
    K.cost_batch_serial(X, *prob.kernel_args, out, terms)
    assert np.isnan(out[:2]).all() and np.isnan(terms[:2]).all()
    assert np.isfinite(out[2])
    assert math.isnan(K.cost_one(X[0], *prob.kernel_args))
