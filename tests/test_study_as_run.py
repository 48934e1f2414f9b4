"""The study as it was run: the reported values of the reference codes, the study preset, the
labels of the corrected variants, and records with a reported value (written, read, scored)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import uavcore
from uavcore.errors import InvalidOptionError
from uavcore.optim.ops.bounds import CEC_BOX, han_boun, repair_box
from uavcore.optim.problems import FunctionProblem
from uavcore.records import RunRecord
from uavcore.study import Method, admit
from uavcore.study.admission import counted
from uavcore.study.preset import EXTRA, STUDY, study_options


def _shifted(c: list[float], half: float) -> FunctionProblem:
    """``||x - c||^2`` on ``[-half, half]^D``: a box wider than the CEC box when ``half > 100``."""
    cc = np.array(c)
    return FunctionProblem(lambda X: ((X - cc) ** 2).sum(1), np.full(len(c), -half), np.full(len(c), half))


# ------------------------------------------------------------------ the reported values
def test_ebowithcmar_reports_bestold_inside_the_cec_box() -> None:
    # optimum (101, 0): just outside [-100, 100]^2; every point inside has f >= 1
    prob = _shifted([101.0, 0.0], 1000.0)
    res = uavcore.minimize(prob, "EBOwithCMAR", budget=3000, seed=1, faithful_bugs=("cec_box",), report="bestold",
                           local_search=False)
    assert res.f < 1e-6  # the evaluator's best: out of the CEC box, near (101, 0)
    rep = res.report
    assert rep is not None and res.reported_f == rep.f
    assert np.all(np.abs(rep.x) <= CEC_BOX) and rep.f >= 1.0  # the best in-box point, as the reference reports
    assert rep.f == pytest.approx(float(prob.evaluate(rep.x[None])[0]), rel=0, abs=0)
    assert np.all(np.diff(rep.history[:, 1]) < 0) and rep.history[-1, 1] == rep.f
    # the row quirk (x(ind(1),:) checked, x(1,:) stored) lets an out-of-box point through
    quirk = uavcore.minimize(prob, "EBOwithCMAR", budget=3000, seed=1, faithful_bugs=("best_row", "cec_box"),
                             report="bestold", local_search=False)
    assert quirk.f == res.f  # the row quirk changes only what is reported
    assert np.any(np.abs(quirk.report.x) > CEC_BOX) and quirk.report.f < rep.f


def test_ebowithcmar_report_of_the_initial_population_is_unchecked() -> None:
    # optimum (150, 150) outside the CEC box: bestold stays the initial population's best (no
    # box check there), which no in-box point can beat
    prob = _shifted([150.0, 150.0], 200.0)
    res = uavcore.minimize(prob, "EBOwithCMAR", budget=3000, seed=1, faithful_bugs=True, report="bestold",
                           local_search=False)
    n0 = 18 * 2 + 4 + int(np.floor(3 * np.log(2)))  # PS1 + PS2 of the initial population
    first = res.history[res.history[:, 0] <= n0, 1].min()
    assert res.report.f == first and len(res.report.history) == 1 and res.report.history[0, 0] == n0
    assert res.f < res.report.f


def test_apgsk_imode_reports_the_population_minimum_of_the_last_whole_iteration() -> None:
    prob = _shifted([150.0, 150.0], 200.0)
    res = uavcore.minimize(prob, "APGSK-IMODE", budget=3000, seed=1, faithful_bugs=True, report="population")
    rep = res.report
    last = rep.history[-1, 0]
    assert last < res.nfev  # the iteration that spends the budget never updates the report
    best_then = res.history[res.history[:, 0] <= last, 1].min()
    assert rep.f == best_then >= res.f  # the population minimum is the best so far (elitist selection)


def test_cec_box_repair_of_imode() -> None:
    # on a box wider than [-100, 100] (r in [0, 400]) the reference repairs into [-100, 100]
    lo, hi = np.array([0.0]), np.array([400.0])
    blo, bhi = repair_box(lo, hi, True)
    assert (blo[0], bhi[0]) == (-100.0, 100.0) and repair_box(lo, hi, False) == (lo, hi)
    # 150 is inside the true box but outside the CEC box: repaired (midpoint with the parent 20)
    assert han_boun(150.0, 20.0, blo[0], bhi[0], 1, 0.0, False) == 60.0
    assert han_boun(150.0, 20.0, lo[0], hi[0], 1, 0.0, False) == 150.0  # the fixed version keeps it
    assert han_boun(50.0, 20.0, blo[0], bhi[0], 1, 0.0, False) == 50.0  # inside both: untouched
    # -30 is outside the true box (r < 0) but inside the CEC box: the reference keeps it
    assert han_boun(-30.0, 20.0, blo[0], bhi[0], 1, 0.0, False) == -30.0
    assert han_boun(-30.0, 20.0, lo[0], hi[0], 1, 0.0, False) == 10.0


def test_ea4eig_zrcad_of_the_study_leaves_a_box_with_a_zero_bound() -> None:
    from uavcore.optim.ops.bounds import zrcad

    # the wrapper's zrcad: a zero bound becomes -1 (lower) / +1 (upper) before the mirroring
    assert zrcad(-0.3, 0.0, 10.0, True) == -0.3  # inside [-1, 10]: kept, though r < 0 is outside the box
    assert zrcad(-0.3, 0.0, 10.0, False) == pytest.approx(0.3, abs=1e-12)  # the original mirroring
    # above b: mod(12, 1.5 b) + 1.5 b = 27, mirrored at 10 -> -7, at -1 -> 5
    assert zrcad(12.0, 0.0, 10.0, True) == 5.0
    assert zrcad(12.0, 0.0, 10.0, False) == pytest.approx(8.0, abs=1e-12)
    seen: list[np.ndarray] = []

    def f(X: np.ndarray) -> np.ndarray:
        seen.append(X.copy())
        return ((X - 0.2) ** 2).sum(1)

    prob = FunctionProblem(f, np.zeros(3), np.full(3, 10.0))
    uavcore.minimize(prob, Method.study("EA4eig").make(), budget=3000, seed=2)
    assert np.vstack(seen).min() < 0.0  # the study's EA4eig evaluates r < 0


def test_population_500_of_the_study() -> None:
    for n in ("DE", "PSO", "SPSO"):
        assert Method.study(n).make().pop_size == 500 and uavcore.make_optimizer(n).pop_size == 100


def test_elshade_spacma_unit_cube_start_is_rand_d1_in_the_problems_own_space() -> None:
    # cma_init="unit_cube" draws U[0, 1] per coordinate in the problem's coordinates (the wrapper
    # passes the bounds unscaled), not lo + U (hi - lo): on [1000, 2000]^3 the first CMA samples
    # (sigma0 = 0.5) lie around the unit cube, far outside the box, and are repaired into it
    seen: list[np.ndarray] = []

    def f(X: np.ndarray) -> np.ndarray:
        seen.append(X.copy())
        return X.sum(1)

    prob = FunctionProblem(f, np.full(3, 1000.0), np.full(3, 2000.0))
    a = uavcore.minimize(prob, "ELSHADE-SPACMA", budget=400, seed=3, cma_init="unit_cube")
    b = uavcore.minimize(prob, "ELSHADE-SPACMA", budget=400, seed=3)
    assert a.nfev == b.nfev == 400 and a.f != b.f
    X = np.vstack(seen)
    assert np.all(X >= 1000.0) and np.all(X <= 2000.0)


def test_default_options_report_nothing_of_their_own() -> None:
    prob = _shifted([150.0, 150.0], 200.0)
    for name in ("EBOwithCMAR", "APGSK-IMODE", "DE"):
        res = uavcore.minimize(prob, name, budget=600, seed=1)
        assert res.report is None and res.reported_f == res.f and res.reported_x is res.x
    with pytest.raises(InvalidOptionError, match="report must be one of"):
        uavcore.make_optimizer("EBOwithCMAR", report="population")


# ------------------------------------------------------------------ the preset and the labels
def test_study_preset_options_per_method() -> None:
    assert study_options("EBOwithCMAR") == {"faithful_bugs": True, "report": "bestold"}
    assert study_options("APGSK-IMODE") == {"faithful_bugs": True, "report": "population"}
    assert study_options("ELSHADE-SPACMA") == {"cma_init": "unit_cube"}
    assert study_options("EA4eig") == {"faithful_bugs": True}
    assert all(study_options(n) == {"pop_size": 500} for n in ("DE", "PSO", "SPSO"))
    assert all(study_options(n) == {} for n in ("AGSK", "BIRMIN", "I-DTC-GL", "LSHADE", "NM"))
    assert all(s.reference for settings in STUDY.values() for s in settings)  # every setting cites its source
    twelve = uavcore.optim.registry.study_optimizers()
    assert set(STUDY) <= set(twelve)
    for n in twelve:
        m = Method.study(n)
        assert m.label == n and m.role == "study"
        assert m.option_dict == {**uavcore.make_optimizer(n).options(), **{
            k: list(v) if isinstance(v, tuple) else v for k, v in study_options(n).items()}}


def test_labels_name_whole_configurations() -> None:
    for label in EXTRA["fixed"]:
        m = Method.from_label(label)
        assert m.label == label and m.role == "extra"
    assert Method.from_label("EBOwithCMAR[fixed]") == Method.parse("EBOwithCMAR")  # the fix = the defaults
    assert Method.from_label("DE[pop_size=100]") == Method.parse("DE")
    assert Method.from_label("DE") == Method.parse("DE", {"pop_size": 500})
    assert Method.parse("DE").label == "DE[pop_size=100]" and Method.parse("DE").key_label == "DE"
    assert Method.parse("DE", {"pop_size": 20}).label == "DE[pop_size=20]" and Method.parse("RS").role == "other"
    m = Method.from_label('EBOwithCMAR[fixed,ls_backend="scipy"]')
    assert m.option_dict["ls_backend"] == "scipy" and m.option_dict["report"] == "best"
    assert m.label == 'EBOwithCMAR[fixed,ls_backend="scipy"]' and m.role == "other"
    box = Method.from_label("APGSK-IMODE[box]")
    assert "cec_box" not in box.option_dict["faithful_bugs"] and box.option_dict["report"] == "population"
    assert Method.study("LSHADE").label == "LSHADE" == Method.parse("LSHADE").label  # preset = defaults
    for bad in ("EBOwithCMAR[nope]", "DE[pop_size=x]", "DE[pop_size=100", "DE@rev1"):
        with pytest.raises(InvalidOptionError):
            Method.from_label(bad)


def test_old_records_are_labelled_as_what_they_ran() -> None:
    # a record written before the report option existed: the optimizer's defaults then
    old = RunRecord(run_id="x", source="sweep", instance_id="uav56-v1/00", instance_digest="", n_waypoints=5,
                    budget=15000, optimizer="EBOwithCMAR", revision=2,
                    options={k: v for k, v in uavcore.make_optimizer("EBOwithCMAR").options().items() if k != "report"})
    assert Method.of_record(old).label == "EBOwithCMAR[fixed]"
    de = RunRecord(run_id="y", source="sweep", instance_id="uav56-v1/00", instance_digest="", n_waypoints=5,
                   budget=15000, optimizer="DE", options={"pop_size": 100, "F": 0.5, "CR": 0.9})
    assert Method.of_record(de).label == "DE[pop_size=100]" and Method.of_record(de).key_label == "DE"


def test_sweep_methods_of_the_cli() -> None:
    from uavcore.cli._common import sweep_methods

    names, preset, extras = sweep_methods("study")
    assert len(names) == 12 and preset["EBOwithCMAR"] == study_options("EBOwithCMAR") and not extras
    names2, _, extras2 = sweep_methods("study+fixed")
    assert names2 == names and extras2 == list(EXTRA["fixed"])
    names3, preset3, extras3 = sweep_methods('DE,EBOwithCMAR[fixed],APGSK-IMODE[faithful_bugs=["cec_box"]]')
    assert names3 == ["DE"] and not preset3
    assert extras3 == ["EBOwithCMAR[fixed]", 'APGSK-IMODE[faithful_bugs=["cec_box"]]']  # report stays the preset's


# ------------------------------------------------------------------ records and scoring
def _record(report: bool, seed: int = 1) -> RunRecord:
    prob = uavcore.Problem(uavcore.load_instance(0), 2)
    m = Method.study("EBOwithCMAR") if report else Method.parse("EBOwithCMAR")
    res = uavcore.minimize(prob, m.make(), budget=600, seed=seed)
    return RunRecord.from_result(prob, res, run_id=f"r{seed}{report}", base_budget=100, config={"repeat": 0})


def test_records_store_both_values_and_scoring_counts_the_reported_one() -> None:
    rec = _record(True)
    assert rec.reported and rec.reported_f >= rec.f and rec.reported_collisions is not None
    assert rec.reported_path.shape == (2 + 2, 3) and len(rec.reported_history)
    back = RunRecord.from_json(rec.to_json())
    assert back.reported_f == rec.reported_f and np.array_equal(back.reported_x, rec.reported_x)
    assert back.f == rec.f and back.format_version == rec.format_version  # no new format version
    assert dict(back.summary_keyvalues())["reported_total"] == repr(rec.reported_f)
    view = counted(back)
    assert view.f == rec.reported_f and np.array_equal(view.x, rec.reported_x) and view.counted_from is back
    assert view.feasible == (rec.reported_collisions == 0) and view.feasible_basis == "reported"
    assert json.loads(view.to_json())["f"] == rec.f  # a view writes back the record as written
    adm = admit([back, _record(False)])
    by = {Method.of_record(r).label: r for r in adm.runs}
    assert set(by) == {"EBOwithCMAR", "EBOwithCMAR[fixed]"}
    assert by["EBOwithCMAR"].f == rec.reported_f and by["EBOwithCMAR[fixed]"].counted_from is None


def test_old_records_still_read_and_score(tmp_path) -> None:
    from uavcore.records import RecordWriter, read_runs
    from uavcore.stats.tables import Results

    rec = _record(False)
    d = rec.to_json_dict()
    for k in [k for k in d if k.startswith("reported_")]:
        del d[k]  # as written before the reported fields existed
    old = RunRecord.from_json(d)
    assert old.reported_f is None and counted(old) is old
    with RecordWriter(tmp_path) as w:
        w.write_run(old)
        w.write_run(_record(True))
    res = Results.load(tmp_path)
    assert sorted(res.optimizers) == ["EBOwithCMAR", "EBOwithCMAR[fixed]"]
    (one,) = read_runs(tmp_path)[:1]
    assert one.ok


def test_a_sweep_runs_the_study_preset_and_the_extra_methods_apart(tmp_path) -> None:
    from uavcore.bench.sweep import SweepSpec, recorded_run_ids, run_sweep
    from uavcore.stats.tables import Results

    spec = SweepSpec(optimizers=("DE", "EBOwithCMAR"),
                     optimizer_options={"DE": study_options("DE"), "EBOwithCMAR": study_options("EBOwithCMAR")},
                     extra_methods=("DE[pop_size=100]", "EBOwithCMAR[fixed]"), instances=(0,), dims=(2,),
                     base_budgets=(100,))
    assert len(spec) == 4
    s = run_sweep(spec, tmp_path, backend="serial", progress=False)
    assert s.ran == 4 and s.failed == 0
    ids = {i.split("|")[0] for i in recorded_run_ids(tmp_path)}
    assert ids == {"DE[pop_size=500]", "DE", 'EBOwithCMAR[faithful_bugs=true,report="bestold"]', "EBOwithCMAR"}
    res = Results.load(tmp_path)
    roles = {m: Method.from_label(m).role for m in res.optimizers}
    assert roles == {"DE": "study", "EBOwithCMAR": "study", "DE[pop_size=100]": "extra", "EBOwithCMAR[fixed]": "extra"}
    (ebo,) = res.cell("EBOwithCMAR", "uav56-v1/00", 2, 100)
    assert ebo.counted_from is not None and ebo.f == ebo.counted_from.reported_f >= ebo.counted_from.f
    assert run_sweep(spec, tmp_path, backend="serial", progress=False).ran == 0  # resumes


def test_reports_rank_the_study_and_list_its_extra_methods_apart() -> None:
    from uavcore.study.method import comparison_methods

    labels = ["DE", "PSO", "EBOwithCMAR", "EBOwithCMAR[fixed]", "DE[pop_size=100]"]
    assert comparison_methods(labels) == ["DE", "PSO", "EBOwithCMAR"]
    assert comparison_methods(["DE", "PSO"]) is None  # no extra: rank all
    assert comparison_methods(["EBOwithCMAR[fixed]", "DE[pop_size=100]"]) is None  # extras only: compare them
    assert comparison_methods(["DE", "EBOwithCMAR@rev1", "APGSK-IMODE[box]"]) == ["DE", "EBOwithCMAR@rev1"]
