"""What is never pooled in a cell: records of another optimizer revision (records carry the
revision of the code that made them; resume runs them again, scoring leaves them out) and
records of another problem (instance content or cost model)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from uavcore.bench.sweep import SweepSpec, recorded_run_ids, run_sweep
from uavcore.optim import OPTIMIZERS
from uavcore.optim.registry import register
from uavcore.records import RecordWriter, RunRecord, read_runs
from uavcore.records.key import BASELINE_REVISION, is_superseded, method_label, record_revision, run_key
from uavcore.reports import write_report
from uavcore.stats.tables import Results

SPEC = {"instances": (0,), "dims": (2,), "base_budgets": (10,), "seeds": 2}


def _bump(monkeypatch: pytest.MonkeyPatch, name: str, revision: int) -> None:
    """Pretend the registered code of ``name`` is at ``revision`` (as after a results-changing fix)."""
    info = OPTIMIZERS[name]
    monkeypatch.setitem(OPTIMIZERS._items, info.name, dataclasses.replace(info, revision=revision))


def test_every_registered_optimizer_has_a_revision() -> None:
    for name in OPTIMIZERS:
        rev = OPTIMIZERS[name].revision
        assert isinstance(rev, int) and rev >= 1, name


def test_register_rejects_a_bad_revision() -> None:
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="revision of optimizer 'X'"):
            register("X", family="test", batchable=True, revision=bad)  # type: ignore[arg-type]


def test_labels_name_other_revisions_only(monkeypatch: pytest.MonkeyPatch) -> None:
    cur = OPTIMIZERS["DE"].revision
    assert method_label("DE", None, cur) == "DE"
    assert method_label("DE", None) == "DE"  # no revision given: the label of the current code
    assert method_label("DE", {"pop_size": 20}, cur + 1) == f"DE[pop_size=20]@rev{cur + 1}"
    assert method_label("NOT_REGISTERED", None, 7) == "NOT_REGISTERED"  # nothing to compare with
    _bump(monkeypatch, "DE", cur + 1)
    assert method_label("DE", None, cur) == f"DE@rev{cur}"


def test_records_carry_the_revision_and_old_records_read_as_the_baseline(tmp_path: Path) -> None:
    spec = SweepSpec(optimizers=("RS",), **SPEC)
    run_sweep(spec, tmp_path / "f", backend="serial", progress=False)
    runs = read_runs(tmp_path / "f")
    assert runs and all(r.revision == OPTIMIZERS["RS"].revision for r in runs)
    assert dict(runs[0].summary_keyvalues())["revision"] == str(OPTIMIZERS["RS"].revision)
    d = json.loads(runs[0].to_json())
    assert d["revision"] == OPTIMIZERS["RS"].revision
    del d["revision"]  # a record written before records carried the revision
    old = RunRecord.from_json(d)
    assert old.revision is None and record_revision(old) == BASELINE_REVISION
    assert run_key(old) == run_key(runs[0])  # the current code is still at the baseline revision
    failed = RunRecord.failed(run_id="x", source="sweep", error="E: e", instance_id="uav56-v1/00", n_waypoints=2,
                              budget=60, optimizer="RS")
    assert failed.revision == OPTIMIZERS["RS"].revision


def test_resume_reruns_and_scoring_leaves_out_records_of_an_older_revision(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = SweepSpec(optimizers=("RS", "DE"), **SPEC)
    folder = tmp_path / "f"
    first = run_sweep(spec, folder, backend="serial", progress=False)
    assert first.ran == 4 and first.superseded == 0
    rev = OPTIMIZERS["RS"].revision
    _bump(monkeypatch, "RS", rev + 1)  # RS's results changed: its records are of older code now
    old = read_runs(folder)
    assert sorted(is_superseded(r) for r in old) == [False, False, True, True]
    assert {f"RS@rev{rev}|uav56-v1/00|DV2|B10|r0", "DE|uav56-v1/00|DV2|B10|r0"} <= recorded_run_ids(folder)

    again = run_sweep(spec, folder, backend="serial", progress=False)
    assert (again.ran, again.skipped, again.superseded) == (2, 2, 2)  # RS again, DE kept
    assert "2 run(s) recorded by older optimizer revisions were run again" in str(again)
    assert run_sweep(spec, folder, backend="serial", progress=False).ran == 0
    runs = read_runs(folder)
    assert len(runs) == 6
    assert sorted(r.revision for r in runs if r.optimizer == "RS") == [rev, rev, rev + 1, rev + 1]

    res = Results(runs)
    assert res.optimizers == ["DE[pop_size=100]", "RS"] and len(res.runs) == 4  # DE's defaults: not the study's
    assert res.superseded_counts() == {f"RS@rev{rev}": 2}
    kept = Results(runs, keep_superseded=True)
    assert kept.optimizers == ["DE[pop_size=100]", "RS", f"RS@rev{rev}"] and len(kept.runs) == 6 and not kept.superseded

    s = write_report([folder], tmp_path / "rep", formats=("md",), figures=False)
    text = s.report.read_text()
    assert f"RS@rev{rev} 2 record(s) (current revision {rev + 1})" in text
    assert "Left out as results of another revision of their optimizer's code" in text
    s2 = write_report([folder], tmp_path / "rep2", formats=("md",), figures=False, keep_superseded=True)
    assert "scored as methods of their own" in s2.report.read_text()
    from uavcore.cli import main

    assert main(["score", str(folder), "-o", str(tmp_path / "rep3"), "--no-figures", "--formats", "md",
                 "--keep-old-revisions"]) == 0
    assert f"| RS@rev{rev} |" in (tmp_path / "rep3" / "report.md").read_text()


def test_records_of_another_problem_are_left_out_and_named(tmp_path: Path) -> None:
    spec = SweepSpec(optimizers=("RS",), **SPEC)
    run_sweep(spec, tmp_path / "f", backend="serial", progress=False)
    good = read_runs(tmp_path / "f")
    other_terrain = dataclasses.replace(good[0], instance_digest="0" * 64, seed=1)
    other_model = dataclasses.replace(good[1], model={**good[1].model, "turning_max": 60.0}, seed=2)
    newer_model_key = dataclasses.replace(good[1], model={**good[1].model, "a_new_switch": True})
    node = dataclasses.replace(good[0], source="node", instance_digest="1" * 64)  # its own start and goal
    custom = [dataclasses.replace(good[0], instance_id="my-map", instance_digest=d * 64, seed=i)
              for i, d in enumerate("ab")]
    res = Results([*good, other_terrain, other_model, newer_model_key, node, *custom])
    alone = Results([other_terrain])  # one digest per id: nothing to pool it with, nothing to load
    assert len(alone.runs) == 1 and not alone.other_problem
    assert res.other_problem_counts() == {
        "cost model differs from the sweeps' (turning_max)": 1,
        "instance content differs from the suite's instance of that id (digest)": 1}
    assert len(res.runs) == 4 and len(res.node_runs) == 1  # the good two, the new-key copy (same content), customs
    assert any("my-map (not a suite instance) hold 2 different instance digests" in w for w in res.warnings)
    with RecordWriter(tmp_path / "g") as w:
        for r in (*good, other_terrain, other_model):
            w.write_run(r)
    text = write_report([tmp_path / "g"], tmp_path / "rep", formats=("md",), figures=False).report.read_text()
    assert "Left out as runs of another problem than their cell's: 1 record(s): cost model differs" in text


def test_resume_reruns_records_of_another_problem(tmp_path: Path) -> None:
    spec = SweepSpec(optimizers=("RS",), **SPEC)
    run_sweep(spec, tmp_path / "src", backend="serial", progress=False)
    good = read_runs(tmp_path / "src")
    with RecordWriter(tmp_path / "f") as w:
        w.write_run(dataclasses.replace(good[0], instance_digest="0" * 64))  # made on another terrain
        w.write_run(good[1])
    s = run_sweep(spec, tmp_path / "f", backend="serial", progress=False)
    assert (s.ran, s.skipped, s.other_problem) == (1, 1, 1)
    assert "1 run(s) recorded on another problem" in str(s)
    assert len(Results(read_runs(tmp_path / "f")).runs) == 2


def test_replay_explains_a_mismatch_of_an_older_revision(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from uav_planner.ros.replay import _revision_note

    run_sweep(SweepSpec(optimizers=("RS",), **SPEC), tmp_path / "f", backend="serial", progress=False)
    rec = read_runs(tmp_path / "f")[0]
    assert _revision_note(rec) == ""
    rev = OPTIMIZERS["RS"].revision
    _bump(monkeypatch, "RS", rev + 1)
    assert f"recorded by revision {rev} of RS, this code has revision {rev + 1}" in _revision_note(rec)


def test_a_duplicate_that_hit_its_time_limit_says_so(tmp_path: Path) -> None:
    run_sweep(SweepSpec(optimizers=("RS",), **SPEC), tmp_path / "f", backend="serial", progress=False)
    rec = read_runs(tmp_path / "f")[0]
    capped = dataclasses.replace(rec, f=rec.f + 1.0, nfev=rec.nfev // 2, stop_reason="time_limit", time_limit=5.0)
    res = Results([rec, capped])
    assert len(res.warnings) == 1 and "stopped at its 5 s wall-time limit" in res.warnings[0]


def test_an_option_variant_of_an_older_revision_is_run_again(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = SweepSpec(optimizers=("DE",), optimizer_options={"DE": {"pop_size": 8}}, **SPEC)
    folder = tmp_path / "f"
    run_sweep(spec, folder, backend="serial", progress=False)
    rev = OPTIMIZERS["DE"].revision
    _bump(monkeypatch, "DE", rev + 1)
    assert f"DE[pop_size=8]@rev{rev}|uav56-v1/00|DV2|B10|r0" in recorded_run_ids(folder)
    s = run_sweep(spec, folder, backend="serial", progress=False)
    assert (s.ran, s.superseded) == (2, 2)
    assert Results(read_runs(folder)).optimizers == ["DE[pop_size=8]"]


def test_runs_stopped_before_their_budget_are_counted_and_named(tmp_path: Path) -> None:
    """A run a wall-time limit ended early is scored with the best cost it reached, and the sweep,
    the Results and the report say which runs those are (their cells mix them with whole-budget runs)."""
    from uavcore.study.admission import stopped_early

    s = run_sweep(SweepSpec(optimizers=("RS",), time_limit=1e-9, **SPEC), tmp_path / "f", backend="serial",
                  progress=False)
    recs = read_runs(tmp_path / "f")
    assert all(r.stop_reason == "time_limit" and r.nfev < r.budget for r in recs)
    assert s.stopped_early == len(recs) == 2 and "2 run(s) stopped at the wall-time limit" in str(s)
    whole = run_sweep(SweepSpec(optimizers=("RS",), **SPEC), tmp_path / "g", backend="serial", progress=False)
    assert whole.stopped_early == 0 and "wall-time limit" not in str(whole)
    full = read_runs(tmp_path / "g")
    assert not any(stopped_early(r) for r in full)
    # at the budget's last evaluation a time limit ends nothing early; a failed run is not scored as stopped
    assert not stopped_early(dataclasses.replace(recs[0], nfev=recs[0].budget))
    assert not stopped_early(dataclasses.replace(recs[0], status="failed", error="boom"))
    res = Results([*recs, *full])
    assert [r.seed for r in res.stopped_early] == [r.seed for r in recs]
    n, share = res.stopped_early_counts()["RS"]
    assert n == 2 and 0.0 <= share < 1.0
    text = write_report([tmp_path / "f", tmp_path / "g"], tmp_path / "rep", formats=("md",),
                        figures=False).report.read_text()
    assert "stopped before their budget (wall-time limit 1e-09 s), so 1 cell(s) compare them" in text
    assert "RS uav56-v1/00 DV2 B10" in text and "RS 2 run(s) (median" in text
    alone = write_report([tmp_path / "g"], tmp_path / "rep2", formats=("md",), figures=False).report.read_text()
    assert "stopped before their budget" not in alone
