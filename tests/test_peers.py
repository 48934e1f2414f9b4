"""The peer benchmark: exact budgets, one table (tiny sizes; peers skipped when not installed)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import uavcore
from uavcore.bench.peers import PEERS, BudgetedObjective, BudgetSpent, peer_table, run_method
from uavcore.cli import main


def test_budgeted_objective_refuses_rows_beyond_the_budget() -> None:
    prob = uavcore.Problem(uavcore.load_instance(0), 2)
    obj = BudgetedObjective(prob, 5)
    obj.batch(np.full((3, prob.dim), 0.5))
    with pytest.raises(BudgetSpent):
        obj.batch(np.full((4, prob.dim), 0.25))
    assert obj.nfev == 5 and obj.best_x is not None
    with pytest.raises(BudgetSpent):
        obj.one(np.zeros(prob.dim))
    assert obj.nfev == 5


@pytest.mark.parametrize("method", ["scipy-DE", "scipy-DA", "node-default",
                                    *[m for m in PEERS if not m.startswith("scipy")]])
def test_every_method_uses_exactly_the_budget(method: str) -> None:
    if method in PEERS:
        module = {"pycma": "cma", "ng": "nevergrad", "pymoo": "pymoo", "scipy": "scipy"}[method.split("-")[0]]
        pytest.importorskip(module)
    row = run_method(method, uavcore.load_instance(0), 2, 120, 1)
    if not row["error"]:
        assert row["nfev"] == 120
    assert np.isfinite(row["f"]) and row["collisions"] >= 0


def test_table_and_cli(tmp_path, capsys) -> None:
    out = tmp_path / "runs.jsonl"
    assert main(["peers", "--instances", "0", "-n", "2", "-B", "20", "--seed", "1", "--repeats", "2",
                 "--methods", "node-default,DE,scipy-DE", "--out", str(out)]) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(rows) == 6 and all(r["nfev"] == 120 for r in rows)
    table = peer_table(out)
    assert {t["method"] for t in table} == {"node-default", "DE", "scipy-DE"}
    assert sum(t["rank"] for t in table) == pytest.approx(6.0)  # ranks 1..3, ties share
    assert all(1.0 <= t["rank"] <= 3.0 and 0.0 <= t["threat_free"] <= 1.0 for t in table)
    assert "| method | mean rank" in capsys.readouterr().out
