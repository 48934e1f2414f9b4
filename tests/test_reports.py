"""Reports and tables from records; ``uav-bench score``; the offline half of ``uav-bench replay``."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

import uavcore
from uavcore.cli import main
from uavcore.records import RecordWriter, RunRecord, read_runs
from uavcore.records.replay import LEGACY_PARAMETERS, compare_paths, replay_plan
from uavcore.stats import (
    Results,
    improvement_table,
    summary_table,
    variable_dimension_by_method,
    variable_dimension_table,
)


def _rec(opt: str, inst: int, dv: int, B: int, rep: int, f: float, ok: bool = True) -> RunRecord:
    iid = f"uav56-v1/{inst:02d}"
    if not ok:
        return RunRecord.failed(run_id=f"{opt}|{iid}|DV{dv}|B{B}|r{rep}", source="sweep", error="boom",
                                instance_id=iid, n_waypoints=dv, budget=3 * dv * B, optimizer=opt, base_budget=B)
    return RunRecord(run_id=f"{opt}|{iid}|DV{dv}|B{B}|r{rep}", source="sweep", instance_id=iid, instance_digest="",
                     n_waypoints=dv, budget=3 * dv * B, base_budget=B, optimizer=opt, f=f, feasible=f < 1e4,
                     nfev=3 * dv * B, history=np.array([[1, 2 * f], [3 * dv * B, f]]))


@pytest.fixture
def synthetic() -> Results:
    """3 methods x 4 instances x DV {5, 10} x B {10, 100}; C always best, A worst; B improves 50 % with budget."""
    runs = []
    for inst in range(4):
        for dv in (5, 10):
            for B in (10, 100):
                base = 1000.0 * (inst + 1) * (1 if dv == 5 else 0.9)
                scale = 1.0 if B == 10 else 0.5
                runs += [_rec("A", inst, dv, B, 0, base * 1.5), _rec("B", inst, dv, B, 0, base * 1.2 * scale),
                         _rec("C", inst, dv, B, 0, base * scale * 0.9)]
    runs.append(_rec("A", 0, 5, 10, 0, math.inf, ok=False))  # an earlier failed copy: the ok one wins
    return Results(runs)


def test_summary_table_values(synthetic: Results) -> None:
    t = summary_table(synthetic, 5, 10)
    rows = {r[0]: r for r in t.rows}
    assert rows["C"][1] == 0.0 and rows["C"][2] == 4 and rows["C"][3] == 1.0 and rows["C"][6] == "(best)"
    assert rows["A"][1] == pytest.approx(1.5 / 0.9 - 1) and rows["A"][3] == 3.0
    assert rows["B"][3] == 2.0 and rows["A"][8] == 0  # the failed duplicate was replaced
    assert any("Friedman test" in n for n in t.notes)
    md, tex, csv_text = t.to_markdown(), t.to_latex(), t.to_csv()
    assert "| C | 0 | 4 | 1 |" in md
    assert r"\begin{tabular}" in tex and r"\toprule" in tex
    assert list(csv.reader(csv_text.splitlines()))[0][:3] == ["method", "mean rel. error", "wins"]


def test_improvement_and_variable_dimension(synthetic: Results) -> None:
    t = improvement_table(synthetic)
    rows = {(r[0], r[1]): r[2] for r in t.rows}
    assert rows[("B", "all")] == pytest.approx(50.0) and rows[("A", "all")] == pytest.approx(0.0)
    assert ("C", "15") in rows and ("C", "30") in rows  # threat densities from the suite ids
    per_dv, per_inst = variable_dimension_table(synthetic, 10)
    dv = {r[0]: r for r in per_dv.rows}
    assert dv[10][2] == 4 and dv[5][2] == 0 and dv[5][1] == pytest.approx(1 / 0.9 - 1)
    assert all(r[1] == 10 for r in per_inst.rows)
    only_a = variable_dimension_table(synthetic, 10, method="A")[0]
    assert {r[0]: r[2] for r in only_a.rows} == {5: 0, 10: 4}
    bym = {r[0]: r for r in variable_dimension_by_method(synthetic, 10).rows}
    assert bym["B"][1] == 4 and bym["B"][2] == pytest.approx(1 / 0.9 - 1) and bym["B"][3] == 0.0
    assert (bym["B"][4], bym["B"][5]) == (0, 4)


def test_score_cli_end_to_end_with_node_records(tmp_path: Path) -> None:
    prob = uavcore.Problem(uavcore.load_instance(0), 5, parallel=False)
    with RecordWriter(tmp_path / "sweep") as w:
        for opt in ("RS", "RS2"):
            for seed in (1, 2, 3):
                res = uavcore.minimize(prob, "RS", budget=60 if opt == "RS" else 300, seed=seed)
                r = RunRecord.from_result(prob, res, run_id=f"{opt}|{seed}", base_budget=20)
                r.optimizer = opt  # two "methods" from one registered optimizer
                w.write_run(r)
    res = uavcore.minimize(prob, "RS", budget=300, seed=9)
    with RecordWriter(tmp_path / "node") as w:  # a node bag scored alongside
        w.write_run(RunRecord.from_result(prob, res, source="node", run_id="node-1",
                                          config={"request": {"goal": [800.0, 800.0, 0.0], "start": None},
                                                  "params": {"optimizer": "RS", "waypoints": 5, "seed": 9}}))
    out = tmp_path / "report"
    rc = main(["score", str(tmp_path / "sweep"), str(tmp_path / "node"), "--out", str(out)])
    assert rc == 0
    names = {p.name for p in (out / "tables").iterdir()}
    assert {"summary_DV5_B20.md", "summary_DV5_B20.csv", "summary_DV5_B20.tex"} <= names
    figs = {p.name for p in (out / "figures").iterdir()}
    assert "boxplot_relerr_B20.png" in figs and "convergence_DV5_B20.png" in figs and "paths_uav56-v1_00.png" in figs
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert len(rows) == 7 and {r["source"] for r in rows} == {"sweep", "node"}
    report = (out / "report.md").read_text()
    assert "6 sweep run(s)" in report and "1 planner-node request(s), scored apart" in report
    assert "![boxplot_relerr_B20]" in report and "### Planner-node requests" in report
    assert main(["score", str(tmp_path / "missing"), "--out", str(out)]) == 2


def test_replay_offline_plan_and_compare(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prob = uavcore.Problem(uavcore.load_instance(0), 5, parallel=False)
    res = uavcore.minimize(prob, "RS", budget=100, seed=4)
    node = RunRecord.from_result(prob, res, source="node", run_id="node-7-get_plan", origin=(-0.5, -0.5),
                                 config={"request": {"goal": [870.0, 810.0, 0.0], "start": [140.0, 120.0, 0.0]},
                                         "params": {"optimizer": "RS", "waypoints": 5, "seed": 1, "record": True},
                                         "seed_used": 4})
    sweep = RunRecord.from_result(prob, res, source="sweep", run_id="s")
    items, skipped = replay_plan([node, sweep])
    assert len(items) == 1 and len(skipped) == 1 and "not a node request" in skipped[0]
    it = items[0]
    # the seed actually used; a record from before the route-seeded node default names neither the
    # encoding nor seeding nor the penalty: the replay sets what that node ran with
    assert it.parameters == {"optimizer": "RS", "waypoints": 5, "seed": 4, **LEGACY_PARAMETERS}
    assert LEGACY_PARAMETERS == {"free_heading": False, "seed_route": False, "collision_penalty": 1e4}
    assert it.goal == (870.0, 810.0, 0.0) and it.start == (140.0, 120.0, 0.0)
    np.testing.assert_allclose(it.expected[:, :2], node.path[:, :2] - 0.5)
    assert compare_paths(it.expected, it.expected.copy()).match
    off = it.expected.copy()
    off[2, 1] += 0.01
    c = compare_paths(it.expected, off)
    assert not c.match and c.max_deviation == pytest.approx(0.01) and "MISMATCH" in str(c)
    assert not compare_paths(it.expected, it.expected[:-1]).match
    with RecordWriter(tmp_path / "nb") as w:
        w.write_run(node)
    assert main(["replay", str(tmp_path / "nb"), "--dry-run"]) == 0
    assert "node-7-get_plan" in capsys.readouterr().out
    assert read_runs(tmp_path / "nb")[0].same_result(node)


def _node_rec(opt: str, req: int, goal: tuple[float, float], f: float, *, rejected: bool | str = False,
              options: dict | None = None) -> RunRecord:
    cfg = {"request": {"goal": [*goal, 0.0], "start": None, "source": "get_plan", "request_id": req},
           "params": {"optimizer": opt, "waypoints": 5, "seed": 3}}
    if rejected:
        status = rejected if isinstance(rejected, str) else "GOAL_OCCUPIED"
        cfg.update(status=status, error_code=206)
        return RunRecord.failed(run_id=f"node-{req}-get_plan", source="node", instance_id="uav56-v1/00",
                                n_waypoints=5, budget=15000, optimizer=opt, config=cfg,
                                error=f"{status}: the node refused it")
    cfg.update(status="OK", error_code=0)
    return RunRecord(run_id=f"node-{req}-get_plan", source="node", instance_id="uav56-v1/00", instance_digest="",
                     n_waypoints=5, budget=15000, base_budget=1000, optimizer=opt, options=options or {}, seed=3,
                     config=cfg, f=f, feasible=True, nfev=15000, history=np.array([[1, 2 * f], [15000, f]]))


def test_two_node_sessions_score_as_two_methods(tmp_path: Path) -> None:
    """Both sessions number their requests node-1, node-2, ...: they are still two methods, 3 requests each."""
    for opt, off in (("DE", 0.0), ("LSHADE", 5.0)):
        with RecordWriter(tmp_path / opt) as w:
            w.write_run(_node_rec(opt, 1, (870.0, 810.0), 5885.0 + off))
            w.write_run(_node_rec(opt, 2, (700.0, 860.0), math.inf, rejected=True))
            w.write_run(_node_rec(opt, 3, (850.0, 830.0), 5958.0 + off))
    res = Results.load([tmp_path / "DE", tmp_path / "LSHADE"])
    assert len(res) == 6 and len(res.node_runs) == 6 and not res.runs and not res.warnings
    from uavcore.stats.tables import node_table

    rows = {r[0]: r for r in node_table(res).rows}
    assert set(rows) == {"DE[pop_size=100]", "LSHADE"}  # the node runs DE's defaults, not the study's DE
    # requests, planned, input rejections, not planned, optimizer failures
    assert rows["DE[pop_size=100]"][1:6] == [3, 2, 1, 0, 0]
    out = tmp_path / "rep"
    assert main(["score", str(tmp_path / "DE"), str(tmp_path / "LSHADE"), "-o", str(out), "--no-figures"]) == 0
    report = (out / "report.md").read_text()
    assert "6 planner-node request(s)" in report and "| LSHADE | 3 | 2 | 1 | 0 | 0 |" in report


def test_node_refusals_and_interruptions_are_not_optimizer_failures(tmp_path: Path) -> None:
    from uavcore.stats.tables import node_table

    with RecordWriter(tmp_path / "n") as w:
        w.write_run(_node_rec("LSHADE", 1, (870.0, 810.0), 5885.0))
        for k, status in enumerate(["GOAL_ALTITUDE_OUT_OF_BAND", "START_ALTITUDE_OUT_OF_BAND", "TF_ERROR"]):
            w.write_run(_node_rec("LSHADE", 2 + k, (700.0, 860.0), math.inf, rejected=status))
        for k, status in enumerate(["PREEMPTED", "CANCELLED"]):
            w.write_run(_node_rec("LSHADE", 5 + k, (700.0, 860.0), math.inf, rejected=status))
        w.write_run(_node_rec("LSHADE", 7, (700.0, 860.0), math.inf, rejected="NO_VALID_PATH"))
    (row,) = node_table(Results.load(tmp_path / "n")).rows
    assert row[1:6] == [7, 1, 3, 2, 1]  # requests, planned, input rejections, not planned, optimizer failures


def test_two_option_variants_are_two_methods_with_all_runs(tmp_path: Path) -> None:
    """A DE sweep with --option DE.pop_size=20 next to a default DE+RS sweep: 9 runs of 3 methods."""
    from uavcore.bench.sweep import SweepSpec, run_sweep

    grid = dict(instances=(0, 1, 2), dims=(3,), base_budgets=(10,), seeds=1, master_seed=2)
    run_sweep(SweepSpec(optimizers=("DE", "RS"), **grid), tmp_path / "a", backend="serial", progress=False)
    run_sweep(SweepSpec(optimizers=("DE",), optimizer_options={"DE": {"pop_size": 20}}, **grid), tmp_path / "b",
              backend="serial", progress=False)
    res = Results.load([tmp_path / "a", tmp_path / "b"])
    assert len(res.runs) == 9 and res.optimizers == ["DE[pop_size=100]", "DE[pop_size=20]", "RS"]
    t = summary_table(res, 3, 10)
    assert [r[0] for r in t.rows] == ["DE[pop_size=100]", "DE[pop_size=20]", "RS"]
    assert [int(r[7].split("/")[1]) for r in t.rows] == [3, 3, 3]  # every run of every method is in the table


def test_readme_score_with_node_session_leaves_the_sweep_tables_unchanged(tmp_path: Path) -> None:
    """`uav-bench score <sweep> bags/node_session`: the node requests (other goals, one rejected input) get their
    own table; the sweep's tables are byte-identical to scoring the sweep alone."""
    bags = Path(__file__).parent.parent / "bags"
    assert main(["score", str(bags / "sweep_tiny"), "-o", str(tmp_path / "alone"), "--no-figures"]) == 0
    assert main(["score", str(bags / "sweep_tiny"), str(bags / "node_session"), "-o", str(tmp_path / "both"),
                 "--no-figures"]) == 0
    alone = sorted(p.name for p in (tmp_path / "alone" / "tables").iterdir())
    both = sorted(p.name for p in (tmp_path / "both" / "tables").iterdir())
    assert set(both) - set(alone) == {"node_requests.md", "node_requests.csv", "node_requests.tex"}
    for name in alone:
        assert (tmp_path / "alone" / "tables" / name).read_text() == (tmp_path / "both" / "tables" / name).read_text()
    node = (tmp_path / "both" / "tables" / "node_requests.md").read_text()
    assert "| DE[pop_size=100] | 3 | 2 | 1 | 0 |" in node  # the goal inside a threat: an input rejection, no failure
    summary = (tmp_path / "both" / "tables" / "summary_DV5_B100.md").read_text()
    assert "inf" not in summary


def test_same_key_different_content_is_kept_with_a_warning_naming_the_files(tmp_path: Path) -> None:
    a = _rec("A", 0, 5, 10, 0, 100.0)
    b = _rec("A", 0, 5, 10, 0, 120.0)  # same key (optimizer, instance, DV, budget, seed, repeat, source)
    for r in (a, b):
        r.config = {"repeat": 0}
    with RecordWriter(tmp_path / "one") as w:
        w.write_run(a)
    with RecordWriter(tmp_path / "two") as w:
        w.write_run(b)
    res = Results.load([tmp_path / "one", tmp_path / "two", tmp_path / "one"])  # "one" twice: same content
    assert len(res.cell("A", "uav56-v1/00", 5, 10)) == 2
    assert len(res.warnings) == 1
    assert "one_0.mcap" in res.warnings[0] and "two_0.mcap" in res.warnings[0] and "kept as repeats" in res.warnings[0]


def test_runtime_table_medians_and_wall_over_kernel() -> None:
    """Per method and DV: the median wall time of a run and sum(wall) / sum(kernel), failed
    runs left out; methods without runs at that budget have no row."""
    from dataclasses import replace

    from uavcore.stats import runtime_table

    runs = []
    for inst, (w, k) in enumerate([(1.0, 0.5), (2.0, 0.5), (6.0, 1.0)]):
        runs.append(replace(_rec("A", inst, 5, 10, 0, 100.0), wall_time=w, kernel_time=k))
        runs.append(replace(_rec("A", inst, 10, 10, 0, 100.0), wall_time=2 * w, kernel_time=2 * w))
        runs.append(replace(_rec("B", inst, 5, 100, 0, 100.0), wall_time=w, kernel_time=k))
    runs.append(_rec("A", 3, 5, 10, 0, math.inf, ok=False))
    res = Results(runs)
    t = runtime_table(res, 10)
    assert t.columns == ["method", "DV 5: s / run", "DV 10: s / run", "DV 5: run / kernel", "DV 10: run / kernel",
                         "compile s (all runs)", "runs"]
    (row,) = t.rows  # B has no runs at B = 10
    assert row[0] == "A" and row[1] == 2.0 and row[2] == 4.0
    assert row[3] == pytest.approx(9.0 / 2.0) and row[4] == pytest.approx(1.0) and row[5] == 0.0 and row[6] == 6
    assert "Run time per method, B = 10" in t.to_markdown()
    assert "6 run(s) were recorded before records carried their compilation time" in t.to_markdown()
    assert math.isnan(runtime_table(res, 100).rows[0][2])  # B ran no DV 10 at B = 100
    # a first run that compiled for 25 s: left out of the run time, reported apart
    runs[0] = replace(runs[0], wall_time=26.0, compile_time=25.0)
    runs[1] = replace(runs[1], compile_time=0.0)
    (row,) = runtime_table(Results(runs), 10).rows
    assert row[1] == 2.0 and row[3] == pytest.approx(9.0 / 2.0) and row[5] == 25.0


def test_the_report_says_which_code_revision_made_each_methods_rows(tmp_path: Path) -> None:
    """The report's "which code" line: every method with its optimizer's code revision (the
    registry's), its runs and runs per cell, and the library versions its records name."""
    from uavcore.bench.sweep import SweepSpec, run_sweep
    from uavcore.optim import OPTIMIZERS
    from uavcore.reports import write_report

    grid = dict(instances=(0, 1), dims=(3,), base_budgets=(10,), master_seed=2)
    run_sweep(SweepSpec(optimizers=("DE", "EA4eig"), seeds=2, **grid), tmp_path / "runs", backend="serial",
              progress=False)
    text = write_report(tmp_path / "runs", tmp_path / "report", figures=False, formats=("md",)).report.read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("Which code made these rows"))
    # registry names run their defaults: the corrected EA4eig, labelled as such (the study preset is 'EA4eig')
    assert f"EA4eig[fixed] rev {OPTIMIZERS['EA4eig'].revision} (4 runs, 2 per cell)" in line, line
    assert "DE" in line and f"numpy {np.__version__}" in line and f"uavcore {uavcore.__version__}" in line, line
