"""Feasibility is the collision count everywhere: results, records (old and new), the CLI.

The acceptance comparison "threshold vs count" on the committed sample bags lives here too:
on the suite, every recorded best path costs less than J_pen exactly when it has no collision.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import uavcore
from uavcore.model.instance import Instance
from uavcore.model.problem import Problem
from uavcore.records import RecordWriter, RunRecord, read_runs
from uavcore.study.admission import upgrade

BAGS = Path(__file__).resolve().parents[1] / "bags"


def _flat_long() -> Problem:
    inst = Instance(H=np.zeros((2000, 2000)), threats=None, start=[100, 100, 150], goal=[1900, 1900, 150])
    return Problem(inst, 5)


def test_result_feasible_comes_from_the_count() -> None:
    prob = _flat_long()
    res = uavcore.minimize(prob, "RS", budget=300, seed=1)
    assert res.f > res.extra["j_pen"] == prob.j_pen  # 5 * length alone exceeds 1e4
    assert res.extra["collisions"] == 0 and res.feasible
    assert res.to_dict()["collisions"] == 0
    inst = uavcore.load_instance(0)
    crossing = Problem(inst, 1)
    res2 = uavcore.minimize(crossing, "RS", budget=5, seed=3)
    assert res2.extra["collisions"] == int(crossing.collisions(res2.x)[0])
    assert res2.feasible == (res2.extra["collisions"] == 0)


def test_new_record_carries_the_count_and_reads_back(tmp_path: Path) -> None:
    prob = _flat_long()
    res = uavcore.minimize(prob, "RS", budget=200, seed=2)
    with RecordWriter(tmp_path / "bag") as w:
        w.write_run(RunRecord.from_result(prob, res))
    (run,) = read_runs(tmp_path / "bag")
    assert run.collisions == 0 and run.feasible and run.feasible_basis == "count"
    assert ("collisions", "0") in run.summary_keyvalues()


def _old_style(rec: RunRecord, **over: object) -> dict:
    d = rec.to_json_dict()
    d["format"] = "uavcore.run/1"  # as written before records carried the collision count
    d.pop("collisions")
    d.pop("feasible_basis")
    d.update(over)
    return d


def test_older_record_is_recounted_when_the_suite_instance_resolves() -> None:
    inst = uavcore.load_instance(0)
    prob = Problem(inst, 5)
    res = uavcore.minimize(prob, "RS", budget=100, seed=4)
    rec = RunRecord.from_result(prob, res)
    # an old record that said "feasible" by the threshold although the path collides (forged verdict)
    read = RunRecord.from_json(json.dumps(_old_style(rec, feasible=not res.feasible)))
    assert read.format_version == 1 and read.collisions is None and read.feasible == (not res.feasible)
    assert read.feasible_basis.startswith("threshold: recorded")  # reading is pure I/O: no recount
    old = upgrade(read)  # the admission's explicit upgrade recounts
    assert old.format_version == 2 and old.feasible_basis == "recounted" and old.collisions == res.extra["collisions"]
    assert old.feasible == (res.extra["collisions"] == 0)


def test_older_record_falls_back_and_says_so(caplog: pytest.LogCaptureFixture) -> None:
    prob = _flat_long()
    res = uavcore.minimize(prob, "RS", budget=100, seed=5)
    rec = RunRecord.from_result(prob, res)
    with caplog.at_level("WARNING", logger="uavcore.records"):
        old = upgrade(RunRecord.from_json(json.dumps(_old_style(rec, feasible=False, instance_id="my-own-map"))))
    assert old.collisions is None and old.feasible is False  # the recorded verdict is kept
    assert old.feasible_basis.startswith("threshold:") and "my-own-map" in old.feasible_basis
    assert any("no collision count recorded" in r.getMessage() for r in caplog.records)


def test_committed_sample_bags_stay_readable_and_threshold_agrees_with_count_on_the_suite() -> None:
    runs = [upgrade(r) for r in read_runs(BAGS)]
    sweep = [r for r in runs if r.source == "sweep" and r.ok]
    assert sweep and all(r.feasible_basis == "recounted" for r in sweep)
    for r in sweep:  # suite paths: the collision-free ones cost < J_pen, so both verdicts agree
        assert r.feasible == (r.f < 1e4), (r.run_id, r.f, r.collisions)


def test_cli_eval_reports_the_count(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from uavcore.cli import main

    inst = Instance(H=np.zeros((2000, 2000)), threats=None, start=[100, 100, 150], goal=[1900, 1900, 150])
    f = inst.save(tmp_path / "flat.npz")
    x = tmp_path / "x.json"
    x.write_text(json.dumps(np.tile([2 * math.hypot(1800, 1800) / 10, 0.0, math.pi / 4], 5).tolist()))
    assert main(["eval", str(f), "-n", "5", "--x", str(x)]) == 0
    out = capsys.readouterr().out
    assert "(feasible)" in out


def test_feasible_is_the_problems_verdict_not_a_key_of_extra() -> None:
    from uavcore.optim.problems import FunctionProblem

    class Judged(FunctionProblem):
        def describe(self, x: np.ndarray) -> dict:
            return {"collisions": 0, "summary": "judged"}  # extra says nothing about feasibility

        def verdict(self, x: np.ndarray) -> bool:
            return bool(x[0] > 0.5)

    prob = Judged(lambda X: np.sum(X**2, axis=1), np.zeros(2), np.ones(2))
    res = uavcore.minimize(prob, "RS", budget=50, seed=1)
    assert res.verdict is bool(res.x[0] > 0.5) and res.feasible is res.verdict
    plain = uavcore.minimize(FunctionProblem(prob.fun, prob.lower, prob.upper), "RS", budget=20, seed=1)
    assert plain.verdict is None and plain.feasible  # no verdict: a finite cost is feasible
    uav = Problem(uavcore.load_instance(0), 1)
    res2 = uavcore.minimize(uav, "RS", budget=5, seed=3)
    assert res2.verdict == uav.verdict(res2.x) == (int(uav.collisions(res2.x)[0]) == 0)
