"""The results table (uavcore.bench.results_table) and ``uav-bench results``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uavcore.bench.results_table import BASELINE, run_results_table
from uavcore.cli import main
from uavcore.errors import InvalidOptionError


def test_table_runs_grid_and_renders_markdown() -> None:
    seen: list[tuple[int, int]] = []
    t = run_results_table([2], n_waypoints=2, base=50, seeds=(0, 1), optimizers=["DE", "I-DTC-GL"],
                          progress=lambda k, n: seen.append((k, n)))
    assert list(t.values) == ["DE", "I-DTC-GL", BASELINE] and t.budget == 300
    for name in t.values:
        vals = t.values[name][2]
        assert len(vals) == 2 and np.all(np.isfinite(vals))
    assert seen[-1] == (5, 5)  # DE and RS for both seeds, the deterministic I-DTC-GL once
    assert t.runs == {"DE": 2, "I-DTC-GL": 1, BASELINE: 2}
    assert t.values["I-DTC-GL"][2][0] == t.values["I-DTC-GL"][2][1]
    md = t.to_markdown()
    assert "| DE |" in md and "| RS |" in md and "budget 300" in md and "uav56-v1/02" in md
    assert "beats RS on" not in md
    # the rows' configuration and code revisions, from the registry
    from uavcore.optim.registry import OPTIMIZERS

    assert "not the study preset" in md
    assert f"DE {OPTIMIZERS['DE'].revision}, I-DTC-GL {OPTIMIZERS['I-DTC-GL'].revision}, RS " in md
    assert t.wins_over_baseline("DE") in (0, 1)
    assert f"{t.median('DE', 2):.1f}" in md


def test_wider_win_count_runs_the_extra_instances() -> None:
    t = run_results_table([2], n_waypoints=2, base=30, seeds=(0, 1, 2), optimizers=["DE"], wins_over=[4, 2, 6])
    assert t.wins_over == (2, 4, 6) and set(t.values["DE"]) == {2, 4, 6} and t.runs["DE"] == 9
    wide = sum(t.median("DE", i) < t.median(BASELINE, i) for i in (2, 4, 6))
    assert t.wins_over_baseline("DE", t.wins_over) == wide
    md = t.to_markdown()
    assert "beats RS on 3" in md and "suite indices 2, 4, 6" in md
    assert t.command() == ("uav-bench results --instances 2 --dv 2 --base 30 --seeds 3 --wins-on 2,4,6 "
                           "--optimizers DE")
    assert f"`{t.command()}`" in md
    row = next(line for line in md.splitlines() if line.startswith("| DE |"))
    assert f"| {t.wins_over_baseline('DE')}/1 | {wide}/3 |" in row


def test_table_rejects_bad_arguments() -> None:
    with pytest.raises(InvalidOptionError):
        run_results_table([], optimizers=["DE"])
    with pytest.raises(InvalidOptionError):
        run_results_table([2], base=0, optimizers=["DE"])
    with pytest.raises(InvalidOptionError, match="0..55, got 56"):
        run_results_table([2], optimizers=["DE"], wins_over=[56])


def test_cli_writes_the_file(tmp_path: Path) -> None:
    out = tmp_path / "r.md"
    rc = main(["results", "--optimizers", "DE", "--instances", "2", "--seeds", "1", "--dv", "2", "--base", "20",
               "--wins-on", "none", "--workers", "1", "-o", str(out)])
    assert rc == 0 and out.read_text().startswith("# Results: DV = 2, B = 20")
    rc = main(["results", "--optimizers", "DE", "--instances", "2", "--seeds", "1", "--dv", "2", "--base", "20",
               "--wins-on", "2,4", "--workers", "2", "-o", str(out)])
    assert rc == 0 and "beats RS on 2" in out.read_text()
    assert main(["results", "--instances", "x"]) == 2
    assert main(["results", "--wins-on", "some"]) == 2


def test_the_printed_command_regenerates_the_table(tmp_path: Path) -> None:
    t = run_results_table([2], n_waypoints=2, base=30, seeds=(0, 1), optimizers=["PSO"], wins_over=[2, 4])
    out = tmp_path / "again.md"
    assert main(t.command().split()[1:] + ["--workers", "1", "-o", str(out)]) == 0
    again = out.read_text().splitlines()
    rows = [line for line in t.to_markdown().splitlines() if line.startswith("| PSO |") or line.startswith("| RS |")]
    for row in rows:  # same medians and counts (the timing column may differ)
        assert any(line.rsplit("|", 2)[0] == row.rsplit("|", 2)[0] for line in again), row
