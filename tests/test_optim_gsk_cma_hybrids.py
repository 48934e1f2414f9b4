"""AGSK, APGSK-IMODE, EA4eig, EBOwithCMAR: options, bug flags, bounds, operators."""

from __future__ import annotations

import numpy as np
import pytest
from optim_oracles import assign_ops, exponential_crossover, han_boun, mirror, update_kw, update_op_probs

import uavcore
from uavcore.errors import InvalidOptionError
from uavcore.optim import FunctionProblem, make_optimizer, minimize

MINE = ["AGSK", "APGSK-IMODE", "EA4eig", "EBOwithCMAR", "BIRMIN", "I-DTC-GL"]


class Recorder(FunctionProblem):
    """Shifted sphere on a non-CEC box ([150, 400]^D: the ±100 box misses it entirely)."""

    def __init__(self, dim: int = 6, lo: float = 150.0, hi: float = 400.0) -> None:
        self.batches: list[np.ndarray] = []

        def fun(X: np.ndarray) -> np.ndarray:
            self.batches.append(np.array(X))
            return np.sum(((X - 160.0) / 50.0) ** 2, axis=1)

        super().__init__(fun, np.full(dim, lo), np.full(dim, hi), "shifted-box")

    @property
    def points(self) -> np.ndarray:
        return np.vstack(self.batches)

    def inside(self) -> bool:
        P = self.points
        return bool(np.all(P >= self.lower) and np.all(P <= self.upper))


@pytest.mark.parametrize("name", MINE)
def test_default_never_evaluates_outside_the_box(name: str) -> None:
    prob = Recorder()
    res = minimize(prob, name, budget=4000, seed=3)
    assert prob.inside()
    assert res.nfev == 4000 == len(prob.points)
    assert res.f < 0.5  # well below a uniform sample's typical value (~ 60)


@pytest.mark.parametrize(("name", "bugs"), [
    ("APGSK-IMODE", ("cec_box",)),
    ("EBOwithCMAR", ("cmar_unbounded",)),
])
def test_bug_flags_reproduce_out_of_box_evaluations(name: str, bugs: tuple[str, ...]) -> None:
    # whether a run leaves the box depends on the random stream (e.g. CMAR's mean near a
    # bound), so look at a few seeds: the bug must show in at least one of them
    outside = []
    for seed in (3, 4, 5, 6):
        prob = Recorder()
        minimize(prob, name, budget=6000, seed=seed, faithful_bugs=bugs)
        outside.append(not prob.inside())
    assert any(outside)


@pytest.mark.parametrize("name", ["APGSK-IMODE", "EA4eig", "EBOwithCMAR"])
def test_faithful_bugs_change_the_run_and_are_validated(name: str) -> None:
    prob = Recorder()
    a = minimize(prob, name, budget=5000, seed=1)
    b = minimize(prob, name, budget=5000, seed=1, faithful_bugs=True)
    assert a.f != b.f or not np.array_equal(a.history, b.history)
    with pytest.raises(InvalidOptionError, match="unknown faithful_bugs"):
        make_optimizer(name, faithful_bugs=("no_such_bug",))
    with pytest.raises(InvalidOptionError, match="faithful_bugs"):
        make_optimizer(name, faithful_bugs="all")


def test_apgsk_kf_bug_alone_changes_behaviour() -> None:
    prob = Recorder()
    a = minimize(prob, "APGSK-IMODE", budget=8000, seed=2)
    b = minimize(prob, "APGSK-IMODE", budget=8000, seed=2, faithful_bugs=("kf_minus",))
    assert not np.array_equal(a.history, b.history)


def test_agsk_population_rules() -> None:
    p15 = Recorder(dim=15)
    minimize(p15, "AGSK", budget=1000, seed=0)
    assert len(p15.batches[0]) == 100
    p15o = Recorder(dim=15)
    minimize(p15o, "AGSK", budget=1000, seed=0, pop_rule="original")
    assert len(p15o.batches[0]) == 600
    p5 = Recorder(dim=5)
    minimize(p5, "AGSK", budget=1000, seed=0, pop_rule="original")
    assert len(p5.batches[0]) == 100
    with pytest.raises(InvalidOptionError, match="pop_rule"):
        make_optimizer("AGSK", pop_rule="40D")


def test_population_sizes_of_the_hybrids() -> None:
    p = Recorder(dim=15)
    minimize(p, "APGSK-IMODE", budget=2000, seed=0)
    assert [len(b) for b in p.batches[:2]] == [337, 113]  # NP = 30 D = 450: MATLAB rows 1:337.5 and the rest
    q = Recorder(dim=15)
    minimize(q, "EBOwithCMAR", budget=2000, seed=0)
    assert len(q.batches[0]) == 18 * 15 + 4 + int(np.floor(3 * np.log(15)))
    r = Recorder(dim=15)
    minimize(r, "EA4eig", budget=2000, seed=0)
    assert len(r.batches[0]) == 100


def test_ea4eig_early_stop_option() -> None:
    prob = FunctionProblem(lambda X: np.sum(X * X, axis=1), np.full(3, -1.0), np.full(3, 1.0))
    r = minimize(prob, "EA4eig", budget=200_000, seed=0, early_stop=True)
    assert r.stop_reason.value in ("converged", "budget")
    assert r.f <= 1e-6 or r.nfev == 200_000


def test_han_boun_methods_and_upper_bug() -> None:
    rng = np.random.default_rng(0)
    lo, hi = np.zeros(2), np.ones(2)
    P = np.array([[0.5, 0.5]])
    V = np.array([[1.5, -0.25]])
    assert np.allclose(han_boun(rng, V, P, lo, hi, 1), [[0.75, 0.25]])
    # method 2 reflects the parent at the violated bound and clips: here it lands on the bound
    assert np.allclose(han_boun(rng, V, P, lo, hi, 2), [[1.0, 0.0]])
    assert np.allclose(han_boun(rng, V, P, lo, hi, 2, upper_bug=True), [[0.0, 0.0]])
    R = han_boun(rng, np.array([[2.0, 0.3, -1.0]]), np.full((1, 3), 0.5), np.zeros(3), np.ones(3), 3)
    assert 0 <= R[0, 0] <= 1 and R[0, 1] == 0.3 and R[0, 2] == R[0, 0]  # one draw per call
    with pytest.raises(ValueError, match="method"):
        han_boun(rng, V, P, lo, hi, 4)


def test_exponential_crossover_takes_a_cyclic_run_from_the_mutant() -> None:
    rng = np.random.default_rng(1)
    X = np.zeros((200, 7))
    V = np.ones((200, 7))
    U = exponential_crossover(rng, X, V, np.full(200, 0.6))
    assert np.all(U.sum(axis=1) >= 1)
    for row in U:
        runs = np.flatnonzero(np.diff(np.concatenate([[0.0], row, [0.0]])) != 0)
        assert len(runs) == 2  # one contiguous block of ones, not wrapping around (IMODE)
    assert np.all(exponential_crossover(rng, X, V, np.zeros(200)).sum(axis=1) == 1)


def test_operator_probabilities_guard_and_assignment() -> None:
    ops = np.array([0, 0, 1, 1, 2, 2])
    f_old = np.full(6, 10.0)
    f_new = np.array([9.0, 10.0, 8.0, 10.0, 10.0, 10.0])  # operator 2 improved nothing
    assert np.allclose(update_op_probs(np.full(3, 1 / 3), ops, f_old, f_new), 1 / 3)
    f_new[4] = 5.0
    p = update_op_probs(np.full(3, 1 / 3), ops, f_old, f_new)
    assert np.all((p >= 0.1) & (p <= 0.9)) and p[2] > p[0]
    rng = np.random.default_rng(0)
    a = assign_ops(rng, np.array([0.2, 0.3, 0.5]), 20_000)
    assert abs(np.mean(a == 0) - 0.2) < 0.02 and abs(np.mean(a == 2) - 0.5) < 0.02


def test_update_kw_floors_shares() -> None:
    kw = np.array([0.85, 0.05, 0.05, 0.05])
    new = update_kw(kw, np.array([0, 1, 1, 2]), np.array([0.0, 5.0, 5.0, 0.0]))
    assert np.isclose(new.sum(), 1.0) and new[1] > kw[1]
    assert np.allclose(update_kw(kw, np.array([0, 1]), np.zeros(2)), 0.95 * kw + 0.05 * 0.25)


def test_mirror_reflects_into_the_box() -> None:
    lo, hi = np.zeros(3), np.array([1.0, 2.0, 4.0])
    X = np.array([[-0.25, 2.5, 9.0], [3.5, -3.0, 1.0]])
    M = mirror(X, lo, hi)
    assert np.allclose(M, [[0.25, 1.5, 1.0], [0.5, 1.0, 1.0]])


@pytest.mark.parametrize("name", ["AGSK", "APGSK-IMODE", "EA4eig", "EBOwithCMAR"])
def test_uav_dv5_same_seed_same_result_and_beats_rs(name: str) -> None:
    prob = uavcore.Problem(uavcore.load_instance(2), 5)
    a = minimize(prob, name, budget=6000, seed=11)
    b = minimize(prob, name, budget=6000, seed=11)
    assert a.f == b.f and np.array_equal(a.x, b.x)
    rs = np.median([minimize(prob, "RS", budget=6000, seed=s).f for s in range(3)])
    assert a.f < rs


def test_senior_partner_groups_use_matlab_rounding() -> None:
    from optim_oracles import senior_partners

    rng = np.random.default_rng(0)
    f = np.arange(30.0)[::-1].copy()  # rank r is index 29 - r
    R1, R2, R3 = senior_partners(rng, np.tile(f, 1), 0.05, 0.05)
    rank = 29 - np.concatenate([R1, R2, R3]).reshape(3, -1)
    # n = 30: top round(1.5) = 2 ranks, middle up to round(28.5) = 29, bottom 1 rank
    assert set(rank[0]) <= {0, 1} and set(rank[1]) <= set(range(2, 29)) and set(rank[2]) == {29}


def test_kudela_zrcad_leaves_the_box_on_a_zero_bound() -> None:
    from optim_oracles import zrcad_kudela

    lo, hi = np.array([0.0, -1.0]), np.array([4.0, 1.0])
    Y = zrcad_kudela(np.array([[-0.5, 1.2]]), lo, hi)
    assert -1.0 <= Y[0, 0] < 0.0  # the 0 lower bound is treated as -1: outside the box
    assert np.allclose(mirror(np.array([[-0.5, 1.2]]), lo, hi), [[0.5, 0.8]])


def test_ea4eig_zrcad_flag_evaluates_outside_a_zero_bounded_box() -> None:
    seen: list[np.ndarray] = []

    def fun(X: np.ndarray) -> np.ndarray:
        seen.append(X.copy())
        return np.sum((X - 0.05) ** 2, axis=1)

    prob = FunctionProblem(fun, np.zeros(4), np.full(4, 3.0))
    minimize(prob, "EA4eig", budget=6000, seed=0)
    assert np.vstack(seen).min() >= 0.0
    seen.clear()
    minimize(prob, "EA4eig", budget=6000, seed=0, faithful_bugs=("zrcad_modulo",))
    assert np.vstack(seen).min() < 0.0


def test_ebowithcmar_reseeds_cmar_when_its_step_size_overflows(monkeypatch: pytest.MonkeyPatch) -> None:
    """On a linear function over [0, 1]², CMAR's samples are reflected into the box, keep
    succeeding, and its step size grows until it overflows to inf. CMAR is then re-seeded as
    at the sharing step, so no NaN point is ever evaluated (before, 18 % of this run's
    evaluations were NaN rows)."""
    from uavcore.optim.algorithms import ebowithcmar

    states: list[bool] = []
    finite = ebowithcmar._CMAR.finite

    def spy(self: object) -> bool:
        ok = finite(self)
        states.append(ok)
        return ok

    monkeypatch.setattr(ebowithcmar._CMAR, "finite", spy)
    rows_finite: list[bool] = []

    def f(X: np.ndarray) -> np.ndarray:
        rows_finite.append(bool(np.isfinite(X).all()))
        return X.sum(axis=1)

    res = minimize(FunctionProblem(f, np.zeros(2), np.ones(2)), "EBOwithCMAR", budget=200_000, seed=1)
    assert not all(states), "the step size never overflowed: the test no longer reaches the guard"
    assert all(rows_finite)
    assert res.nfev == 200_000 and res.f == 0.0
