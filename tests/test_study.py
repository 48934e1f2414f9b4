"""The study's protocol and admission (uavcore/study): the budget rule and its inverse, the
method value type, and records as pure I/O upgraded explicitly by admission."""

from __future__ import annotations

from pathlib import Path

import pytest

from uavcore.errors import InvalidOptionError, UnknownOptimizerError
from uavcore.records import RunRecord, read_runs
from uavcore.study import STUDY_BASE_BUDGETS, STUDY_DIMS, Method, admit, base_budget_from, study_budget, upgrade
from uavcore.study.admission import base_budget_of

BAGS = Path(__file__).resolve().parents[1] / "bags"


def test_study_budget_and_its_inverse() -> None:
    assert STUDY_DIMS == (5, 10, 15, 20) and STUDY_BASE_BUDGETS == (1000, 10000, 100000)
    for dv in STUDY_DIMS:
        for B in STUDY_BASE_BUDGETS:
            assert study_budget(dv, B) == 3 * dv * B
            assert base_budget_from(dv, study_budget(dv, B)) == B
    assert base_budget_from(5, 15001) is None
    node = RunRecord(run_id="n", source="node", instance_id="x", instance_digest="", n_waypoints=5, budget=15001,
                     optimizer="DE")
    assert base_budget_of(node) == 15001  # outside the protocol: the raw budget
    node.budget = 15000
    assert base_budget_of(node) == 1000


def test_method_is_parsed_and_validated_once() -> None:
    import uavcore

    m = Method.parse("de", {"pop_size": 20})
    assert m.optimizer == "DE" and m.label == "DE[pop_size=20]"
    assert m.option_dict == {"pop_size": 20, "F": 0.5, "CR": 0.9}  # canonical: every option, defaults filled
    # labels are relative to the study preset (DE: pop_size 500); the run-id label to the defaults
    assert Method.parse("DE").label == "DE[pop_size=100]" == str(Method.parse("DE", {"F": 0.5}))
    assert Method.parse("DE").key_label == "DE" and Method.study("DE").label == "DE"
    assert Method.parse("DE") == Method.parse("DE", {"F": 0.5}) != m
    prob = uavcore.Problem(uavcore.load_instance(0), 2)
    res = uavcore.minimize(prob, m.make(), budget=60, seed=1)
    rec = RunRecord.from_result(prob, res)
    assert Method.of_record(rec) == m  # a record of the current code has the method it ran
    with pytest.raises(InvalidOptionError, match="unknown option"):
        Method.parse("DE", {"nope": 1})
    with pytest.raises(UnknownOptimizerError):
        Method.parse("NoSuchOptimizer")


def test_reading_a_record_loads_no_instance_and_runs_no_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    import uavcore.model.problem as problem
    import uavcore.suite as suite

    def forbidden(*a: object, **k: object) -> None:
        raise AssertionError("reading a record must not load instances or run kernels")

    monkeypatch.setattr(suite, "load_instance", forbidden)
    monkeypatch.setattr(problem.Problem, "collisions", forbidden)
    runs = read_runs(BAGS)
    old = [r for r in runs if r.ok and r.format_version == 1]
    assert old, "the committed sample bags hold format-1 records without a collision count"
    assert all(r.collisions is None and r.feasible_basis.startswith("threshold: recorded") for r in old)


def test_admission_upgrades_old_records_explicitly() -> None:
    runs = read_runs(BAGS)
    before = {r.run_id: r.feasible for r in runs}
    adm = admit(runs)
    assert all(r.format_version == 2 for r in adm.all_runs)
    up = [r for r in adm.all_runs if r.feasible_basis == "recounted"]
    assert up and all(r.collisions is not None for r in up)
    assert {r.run_id: r.feasible for r in up} == {r.run_id: before[r.run_id] for r in up}  # same verdicts
    assert upgrade(up[0]) is up[0]  # the current version: nothing to do
    again = RunRecord.from_json(up[0].to_json())
    assert again.format_version == 2 and again.collisions == up[0].collisions  # written back as version 2
