"""The variable-dimension optimizer (VD): stage schedule, exact step splitting, budget."""

import numpy as np
import pytest

import uavcore
from uavcore.errors import InvalidOptionError
from uavcore.optim.algorithms.vardim import embed_steps, split_counts, stage_waypoints, waypoint_count
from uavcore.optim.problems import sphere


@pytest.mark.parametrize(("n", "start", "growth", "want"), [
    (10, 5, 2.0, [5, 10]), (20, 5, 2.0, [5, 10, 20]), (15, 5, 2.0, [5, 10, 15]),
    (5, 5, 2.0, [5]), (3, 5, 2.0, [3]), (20, 4, 1.5, [4, 6, 9, 14, 20]), (6, 5, 1.01, [5, 6]),
])
def test_stage_schedule(n, start, growth, want):
    assert stage_waypoints(n, start, growth) == want


def test_split_counts_are_even_and_sum_to_n():
    for m in range(1, 13):
        for n in range(m, 25):
            k = split_counts(m, n)
            assert k.sum() == n and k.max() - k.min() <= 1
    with pytest.raises(ValueError, match="m <= n"):
        split_counts(6, 5)


@pytest.fixture(scope="module")
def inst():
    return uavcore.load_instance(0)


def test_split_path_passes_through_the_coarse_waypoints(inst):
    coarse, fine = uavcore.Problem(inst, 4), uavcore.Problem(inst, 10)
    Z = np.random.default_rng(3).uniform(coarse.lower, coarse.upper, (20, coarse.dim))
    k = split_counts(4, 10)
    X = embed_steps(Z, k)
    assert X.shape == (20, fine.dim)
    idx = np.concatenate(([0], np.cumsum(k), [11]))
    for z, x in zip(Z, X):
        pc, pf = coarse.decode(z), fine.decode(x)
        np.testing.assert_allclose(pf[idx], pc, rtol=0, atol=1e-9 * 900)


def test_split_keeps_a_threat_free_path_threat_free(inst):
    coarse, fine = uavcore.Problem(inst, 5), uavcore.Problem(inst, 10)
    res = uavcore.minimize(coarse, "DE", budget=6000, seed=1)
    assert res.feasible
    x = embed_steps(res.x[None, :], split_counts(5, 10))
    assert fine.is_feasible(fine.evaluate(x))[0]


def test_vd_budget_dimension_and_determinism(inst):
    prob = uavcore.Problem(inst, 10)
    a = uavcore.minimize(prob, "VD", budget=4001, seed=7)
    b = uavcore.minimize(prob, "VD", budget=4001, seed=7)
    c = uavcore.minimize(prob, "VD", budget=4001, seed=8)
    assert a.nfev == 4001 and a.x.shape == (prob.dim,)
    assert np.isclose(a.f, prob.cost(a.x))
    assert np.array_equal(a.x, b.x) and a.f == b.f
    assert not np.array_equal(a.x, c.x)
    assert np.all((a.x >= prob.lower) & (a.x <= prob.upper))


def test_vd_on_a_box_problem_is_its_inner_optimizer():
    p = sphere(6)
    a = uavcore.minimize(p, "VD", budget=3000, seed=2, inner="DE")
    b = uavcore.minimize(p, "DE", budget=3000, seed=2)
    assert np.array_equal(a.x, b.x) and a.nfev == b.nfev == 3000


class _Waypoints:
    """Any box problem with the waypoint structure (``n_waypoints``): here a UAV problem behind
    a plain evaluate, so VD must find the structure by the protocol, not by the class."""

    def __init__(self, prob: uavcore.Problem) -> None:
        self._prob = prob
        self.lower, self.upper, self.dim = prob.lower, prob.upper, prob.dim
        self.n_waypoints, self.name = prob.n_waypoints, "wrapped"

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        return self._prob.evaluate(X)


def test_vd_finds_the_waypoint_structure_by_protocol(inst):
    prob = uavcore.Problem(inst, 10)
    assert waypoint_count(prob) == 10 and waypoint_count(sphere(6)) is None
    wrapped = _Waypoints(prob)
    assert waypoint_count(wrapped) == 10
    wrapped.n_waypoints = 7  # dim != 3 * n_waypoints: no waypoint structure
    assert waypoint_count(wrapped) is None
    wrapped.n_waypoints = 10
    a = uavcore.minimize(wrapped, "VD", budget=3001, seed=5)
    b = uavcore.minimize(prob, "VD", budget=3001, seed=5)
    assert np.array_equal(a.x, b.x) and a.f == b.f and a.nfev == b.nfev == 3001
    assert not np.array_equal(a.x, uavcore.minimize(wrapped, "LSHADE", budget=3001, seed=5).x)  # staged


def test_vd_stops_on_cancellation(inst):
    prob = uavcore.Problem(inst, 10)
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 5

    res = uavcore.minimize(prob, "VD", budget=30000, seed=0, should_stop=stop)
    assert res.stop_reason.value == "cancelled" and res.nfev < 30000


@pytest.mark.parametrize(("opt", "match"), [
    ({"inner": "VD"}, "another optimizer"), ({"inner": "NOPE"}, "unknown inner"),
    ({"growth": 1.0}, "growth"), ({"refine_width": 0.0}, "refine_width"),
    ({"stage_budget": "x"}, "stage_budget"), ({"start_waypoints": 0}, "start_waypoints"),
])
def test_vd_rejects_bad_options(opt, match):
    with pytest.raises(InvalidOptionError, match=match):
        uavcore.make_optimizer("VD", **opt)


def test_optimizers_command_lists_the_registry(capsys):
    import json

    from uavcore.cli import main

    assert main(["optimizers", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    names = {r["name"] for r in rows}
    assert names == set(uavcore.OPTIMIZERS)
    study = {r["name"] for r in rows if r["in_study"]}
    assert len(study) == 12 and "RS" not in study and "VD" not in study
    vd = next(r for r in rows if r["name"] == "VD")
    assert vd["options"]["inner"] == "LSHADE" and vd["options"]["seed_stages"] is True
    assert {r["name"]: r["warm_start"] for r in rows}["NM"] == "restart"
    assert all(r["revision"] == uavcore.OPTIMIZERS[r["name"]].revision for r in rows)
    assert main(["optimizers"]) == 0
    assert "[batchable, in_study, x0: population, revision 1]" in capsys.readouterr().out


@pytest.mark.parametrize("seed_stages", [True, False])
def test_vd_warm_starts_refinement_stages_from_the_previous_best(inst, monkeypatch, seed_stages):
    from uavcore.optim.optimizer import Optimizer

    calls = []
    real = Optimizer.minimize

    def spy(self, problem, budget, seed=None, **kw):
        res = real(self, problem, budget, seed, **kw)
        calls.append((problem, kw.get("x0"), res))
        return res

    monkeypatch.setattr(Optimizer, "minimize", spy)
    prob = uavcore.Problem(inst, 20)
    outer = uavcore.minimize(prob, "VD", budget=6000, seed=4, seed_stages=seed_stages)
    stages = calls[:-1]  # the last call is VD itself
    assert calls[-1][2] is outer and [s[0].dim for s in stages] == [15, 30, 60]
    assert stages[0][1] is None
    for (_prev_prob, _, prev_res), (stage, x0, res) in zip(stages, stages[1:]):
        if not seed_stages:
            assert x0 is None
            continue
        assert x0 is not None and x0.shape == (stage.dim,)
        assert np.all(x0 >= stage.lower) and np.all(x0 <= stage.upper)
        # the warm start is the previous stage's best path: evaluated on the target problem
        # it costs what that stage found, so a stage never ends worse than its predecessor
        assert float(prob.evaluate(stage.embed(x0))[0]) == pytest.approx(prev_res.f, rel=1e-12)
        assert res.f <= prev_res.f + 1e-9


def test_compiled_embedding_is_numpys_clip_of_the_split_bit_for_bit() -> None:
    """The stages' compiled embedding equals ``np.clip(embed_steps(...))`` exactly, for uneven
    splits, values outside the target box, NaN and signed zeros on the bounds."""
    from uavcore.optim.algorithms.vardim import embed_clipped

    rng = np.random.default_rng(3)
    for m, n in ((5, 10), (3, 7), (7, 7), (1, 4)):
        k = split_counts(m, n)
        lo = np.tile([0.0, -1.0, -0.5], n)
        hi = np.tile([2.0, 1.0, 0.5], n)
        Z = rng.uniform(-3.0, 3.0, size=(40, 3 * m))
        Z[0, 0] = np.nan
        Z[1, 1] = -0.0
        Z[2, 0] = -0.0
        Z[3, 3 % (3 * m)] = 2.0 * k[1 % m] if m > 1 else 2.0
        ref = np.clip(embed_steps(Z, k), lo, hi)
        got = embed_clipped(Z, k, lo, hi)
        assert got.shape == ref.shape
        assert np.array_equal(got.view(np.int64), ref.view(np.int64))  # bits, so NaN and -0.0 count
