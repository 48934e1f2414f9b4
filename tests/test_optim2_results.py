"""The results table (uavcore.bench.results_table) and ``uav-bench results``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uavcore.bench.results_table import BASELINE, run_results_table
from uavcore.cli import main
from uavcore.errors import InvalidOptionError


def test_table_runs_grid_and_renders_markdown() -> None:
    t = run_results_table([2], n_waypoints=2, base=50, seeds=(0, 1), optimizers=["DE", "I-DTC-GL"])
    assert list(t.values) == ["DE", "I-DTC-GL", BASELINE] and t.budget == 300
    for name in t.values:
        vals = t.values[name][2]
        assert len(vals) == 2 and np.all(np.isfinite(vals))
    assert t.values["I-DTC-GL"][2][0] == t.values["I-DTC-GL"][2][1]  # deterministic
    md = t.to_markdown()
    assert "| DE |" in md and "| RS |" in md and "budget 300" in md and "uav56-v1/02" in md
    assert t.wins_over_baseline("DE") in (0, 1)
    assert f"{t.median('DE', 2):.1f}" in md


def test_table_rejects_bad_arguments() -> None:
    with pytest.raises(InvalidOptionError):
        run_results_table([], optimizers=["DE"])
    with pytest.raises(InvalidOptionError):
        run_results_table([2], base=0, optimizers=["DE"])


def test_cli_writes_the_file(tmp_path: Path) -> None:
    out = tmp_path / "r.md"
    rc = main(["results", "--optimizers", "DE", "--instances", "2", "--seeds", "1", "--dv", "2", "--base", "20",
               "-o", str(out)])
    assert rc == 0 and out.read_text().startswith("# Results: DV = 2, B = 20")
    assert main(["results", "--instances", "x"]) == 2
