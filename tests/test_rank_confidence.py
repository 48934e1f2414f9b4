"""Rank confidence in the tables and the report: one-run grids unchanged, repeats with intervals,
extra methods listed but not ranked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uavcore.records import RecordWriter, RunRecord, read_runs
from uavcore.reports import anytime_tables, rank_view, resolution_line, write_report
from uavcore.stats import Results, summary_table
from uavcore.stats.anytime import critical_difference
from uavcore.stats.core import friedman_ranks, friedman_test
from uavcore.stats.repeats import critical_difference_repeats, friedman_ranks_repeats, rank_intervals

BAGS = Path(__file__).resolve().parents[1] / "bags"


def _rec(opt: str, inst: int, rep: int, f: float, dv: int = 5, B: int = 10) -> RunRecord:
    iid = f"uav56-v1/{inst:02d}"
    return RunRecord(run_id=f"{opt}|{iid}|DV{dv}|B{B}|r{rep}", source="sweep", instance_id=iid, instance_digest="",
                     n_waypoints=dv, budget=3 * dv * B, base_budget=B, optimizer=opt, f=f, feasible=f < 1e4,
                     seed=1000 * inst + rep, nfev=3 * dv * B, history=np.array([[1, 2 * f], [3 * dv * B, f]]),
                     config={"repeat": rep})


def _runs(R: int, n: int = 8, extra: bool = False, seed: int = 0) -> list[RunRecord]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        for r in range(R):
            base = 1000.0 * (1 + i)
            for m, off in (("A", 1.3), ("B", 1.1), ("C", 1.0), ("D", 1.05)):
                out.append(_rec(m, i, r, base * (off + 0.08 * rng.normal())))
            if extra:
                out.append(_rec("C[fixed]", i, r, base * 0.5))
    return out


def _col(t, name: str) -> dict[str, object]:
    j = t.columns.index(name)
    return {row[0]: row[j] for row in t.rows}


def test_one_run_table_is_todays() -> None:
    res = Results(_runs(1))
    t = summary_table(res, 5, 10)
    F, _, methods, _ = res.matrix(5, 10)
    want = dict(zip(methods, friedman_ranks(F)))
    assert _col(t, "Friedman rank") == want  # exactly, not approximately
    assert not any("interval" in c for c in t.columns)
    ft = friedman_test(F)
    assert any(n.startswith(f"Friedman test: chi2 = {ft.statistic:.4f}") for n in t.notes)
    assert any(n.startswith("One run per cell") for n in t.notes)
    v = rank_view(res, 5, 10)
    assert v is not None and v.R == 1 and v.intervals is None
    assert v.cd == critical_difference(4, 8) and np.array_equal(v.ranks, friedman_ranks(F))


def test_repeats_table_has_intervals_and_joint_ranks() -> None:
    res = Results(_runs(3))
    t = summary_table(res, 5, 10, n_boot=500, seed=1)
    Y, unequal = res.cube(5, 10, ["A", "B", "C", "D"], res.instances)
    assert Y.shape == (8, 4, 3) and not unequal
    ranks = dict(zip("ABCD", friedman_ranks_repeats(Y)))
    assert _col(t, "Friedman rank") == ranks
    ri = rank_intervals(Y, n_boot=500, seed=1)
    assert _col(t, "rank 95% interval") == {m: f"{ri.lo[j]:.2f} .. {ri.hi[j]:.2f}" for j, m in enumerate("ABCD")}
    assert any("Mack-Skillings" in n for n in t.notes)
    v = rank_view(res, 5, 10, n_boot=500, seed=1)
    assert v is not None and v.R == 3 and v.cd == pytest.approx(critical_difference_repeats(4, 8, 3))
    line = resolution_line(v)
    assert line.startswith(f"Resolution: mean ranks that differ by more than {v.cd:.2f}")
    assert "8 instances x 3 runs per cell" in line
    pairs = v.intervals.resolved_pairs()
    assert (v.methods.index("C"), v.methods.index("A")) in pairs
    if len(pairs) <= 3:  # the fewer of resolved and unresolved pairs are named
        assert "C < A" in line
    else:
        assert "; not resolved: " in line and "C < A" not in line


def test_unequal_cells_use_the_first_runs() -> None:
    runs = _runs(3) + [_rec("A", 0, 3, 1.0)]
    res = Results(runs)
    Y, unequal = res.cube(5, 10, ["A", "B"], res.instances)
    assert unequal and Y.shape[2] == 3 and Y[0, 0].tolist() == [r.f for r in runs[:12:4]]


def test_extra_methods_are_listed_not_ranked() -> None:
    plain = Results(_runs(3))
    res = Results(_runs(3, extra=True))
    comp = ["A", "B", "C", "D"]
    t = summary_table(res, 5, 10, methods=comp, n_boot=300)
    t0 = summary_table(plain, 5, 10, n_boot=300)
    assert t.rows[:4] == t0.rows  # the comparison's rows are those without the extra method
    extra = t.rows[4]
    assert extra[0] == "C[fixed]" and extra[3] == "-" and "(extra)" in extra
    assert extra[1] < 0  # better than every method of the comparison
    assert any(n.startswith("Extra rows (C[fixed])") for n in t.notes)
    # default: every method is in the comparison
    assert "C[fixed]" in _col(summary_table(res, 5, 10, n_boot=300), "Friedman rank")
    groups = []  # no anytime groups needed for the CD table's comparison
    assert anytime_tables(groups, res, methods=comp) == []
    v = rank_view(res, 5, 10, methods=comp, n_boot=300)
    assert v is not None and v.methods == comp and v.extras == ["C[fixed]"]


def test_report_end_to_end_with_repeats(tmp_path: Path) -> None:
    with RecordWriter(tmp_path / "rec") as w:
        for r in _runs(3, n=6, extra=True):
            w.write_run(r)
    s = write_report(tmp_path / "rec", tmp_path / "rep", formats=["md"], figures=True, max_trajectories=0,
                     methods=["A", "B", "C", "D"], n_boot=400)
    text = s.report.read_text()
    assert "## Rank confidence" in text and "- DV = 5, B = 10: Resolution: mean ranks that differ by more than" in text
    assert "| rank 95% interval |" in text and "| C[fixed] |" in text
    assert "Not in the comparison (extra methods, not ranked): C[fixed]." in text
    figs = {p.name for p in s.figures}
    assert {"cd_DV5_B10.png", "rank_intervals_DV5_B10.png"} <= figs


def test_report_one_run_has_no_interval(tmp_path: Path) -> None:
    with RecordWriter(tmp_path / "rec") as w:
        for r in _runs(1, n=6):
            w.write_run(r)
    s = write_report(tmp_path / "rec", tmp_path / "rep", formats=["md"], figures=False)
    text = s.report.read_text()
    assert "Rank confidence" not in text and "interval" not in text.split("## Anytime")[1]
    assert "One run per cell: the run-to-run spread of the ranks is not measured" in text


def test_committed_sweep_sample_one_run_and_repeats() -> None:
    """bags/sweep_tiny holds 2 seeds per cell: its first seed alone scores as the one-run code did;
    both seeds give the ranks with repeats."""
    runs = read_runs(BAGS / "sweep_tiny")
    one = Results([r for r in runs if int(r.config.get("repeat", 0)) == 0])
    for dv in one.dims:
        F, _, methods, _ = one.matrix(dv, 100)
        assert _col(summary_table(one, dv, 100), "Friedman rank") == dict(zip(methods, friedman_ranks(F)))
    both = Results(runs)
    for dv in both.dims:
        _, inst, methods, _ = both.matrix(dv, 100)
        Y, _ = both.cube(dv, 100, methods, inst)
        assert Y.shape[2] == 2
        t = summary_table(both, dv, 100, n_boot=200)
        assert _col(t, "Friedman rank") == dict(zip(methods, friedman_ranks_repeats(Y)))
