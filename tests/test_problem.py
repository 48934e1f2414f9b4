"""Problem: bounds and encoding (docs/cost-model.md), decode, breakdown, batch shapes, errors."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import uavcore
from uavcore.errors import InvalidOptionError, NonFiniteCostWarning
from uavcore.model import _kernels as K
from uavcore.model import _reference as R
from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.model.problem import TERM_NAMES, Problem


@pytest.fixture(scope="module")
def suite_problem() -> Problem:
    return Problem(uavcore.load_instance(1), 10)


def test_bounds_interleaved_with_phi0_from_plus_x() -> None:
    inst = Instance(H=np.zeros((100, 200)), threats=None, start=[10, 20, 150], goal=[110, 70, 150])
    for n in (1, 4, 10):
        prob = Problem(inst, n)
        assert prob.dim == 3 * n and prob.lower.shape == prob.upper.shape == (3 * n,)
        phi0 = math.atan2(70 - 20, 110 - 10)
        r_max = 2 * math.sqrt(100**2 + 50**2) / n
        assert np.allclose(prob.lower.reshape(n, 3), [0.0, -math.pi / 4, phi0 - math.pi / 4], rtol=0, atol=1e-15)
        assert np.allclose(prob.upper.reshape(n, 3), [r_max, math.pi / 4, phi0 + math.pi / 4], rtol=0, atol=1e-12)
        assert not prob.lower.flags.writeable and not prob.upper.flags.writeable


def test_decode_shape_and_absolute_altitudes(suite_problem: Problem) -> None:
    prob = suite_problem
    inst = prob.instance
    X = prob.random(3, np.random.default_rng(2))
    paths = prob.decode(X)
    assert paths.shape == (3, 12, 3)
    one = prob.decode(X[1])
    assert one.shape == (12, 3) and np.array_equal(one, paths[1])
    ref = R.decode(X[1], inst.start, inst.goal, inst.limits, inst.zmin, inst.zmax)
    for (x, y, z_abs), (rx, ry, rz) in zip(one, ref):
        assert (x, y) == (rx, ry)
        assert z_abs == rz + inst.terrain_at(rx, ry)
    assert np.array_equal(one[0, :2], inst.start[:2]) and np.array_equal(one[-1, :2], inst.goal[:2])


def test_breakdown_weights_equal_evaluate_and_cost(suite_problem: Problem) -> None:
    prob = suite_problem
    X = prob.random(200, np.random.default_rng(3))
    terms = prob.breakdown(X)
    assert terms.shape == (200, 4) and len(TERM_NAMES) == 4
    f = prob.evaluate(X)
    assert np.allclose(terms @ np.array(prob.options.weights), f, rtol=1e-13, atol=0)
    assert np.array_equal(prob(X), f)
    assert prob.cost(X[7]) == f[7]
    assert (prob.is_feasible(f) == (f < prob.j_pen)).all()


def test_serial_and_parallel_agree(suite_problem: Problem) -> None:
    X = suite_problem.random(333, np.random.default_rng(4))
    serial = Problem(suite_problem.instance, 10, parallel=False)
    assert np.array_equal(serial.evaluate(X), suite_problem.evaluate(X))
    assert np.array_equal(serial.breakdown(X), suite_problem.breakdown(X))


def test_kernel_args_with_cost_one(suite_problem: Problem) -> None:
    X = suite_problem.random(5, np.random.default_rng(5))
    f = suite_problem.evaluate(X)
    for x, fx in zip(X, f):
        assert K.cost_one(x, *suite_problem.kernel_args) == fx


def test_shape_errors_name_the_expected_shape(suite_problem: Problem) -> None:
    for bad in (np.zeros(29), np.zeros((2, 31)), np.zeros((2, 3, 30))):
        with pytest.raises(ValueError, match=r"\(pop, 30\)"):
            suite_problem.evaluate(bad)
        with pytest.raises(ValueError, match=r"\(pop, 30\)"):
            suite_problem.breakdown(bad)
        with pytest.raises(ValueError, match=r"\(pop, 30\)"):
            suite_problem.decode(bad)
    assert suite_problem.evaluate(np.zeros((0, 30))).shape == (0,)


def test_nan_and_inf_inputs_cost_inf_with_a_warning(suite_problem: Problem) -> None:
    X = suite_problem.random(100, np.random.default_rng(6))  # >= the parallel threshold
    X[3, 4] = np.nan
    X[50, 0] = np.inf
    with pytest.warns(NonFiniteCostWarning, match="2 cost value"):
        f = suite_problem.evaluate(X)
    assert f[3] == f[50] == np.inf
    assert np.isfinite(np.delete(f, [3, 50])).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        suite_problem.evaluate(np.delete(X, [3, 50], axis=0))  # no warning without non-finite rows


def test_invalid_constructor_arguments() -> None:
    inst = uavcore.load_instance(0)
    for n in (0, -1, 2.5, True, "5"):
        with pytest.raises(InvalidOptionError, match="n_waypoints"):
            Problem(inst, n)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="Instance"):
        Problem("uav56-v1/00", 5)  # type: ignore[arg-type]


def test_options_reach_the_kernel() -> None:
    inst = uavcore.load_instance(0)
    X = Problem(inst, 5).random(20, np.random.default_rng(7))
    base = Problem(inst, 5).breakdown(X)
    w = Problem(inst, 5, ModelOptions(weights=(1, 0, 0, 0)))
    assert np.array_equal(w.evaluate(X), base[:, 0])
    jp = Problem(inst, 5, ModelOptions(j_pen=1.0))
    assert jp.j_pen == 1.0 and (jp.breakdown(X)[:, 1] <= base[:, 1]).all()
