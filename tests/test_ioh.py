"""IOHprofiler bridge and export (uavcore.ioh): problems, fixed ids, bounds, exact nfev, Analyzer files."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

ioh = pytest.importorskip("ioh")

import uavcore  # noqa: E402
from uavcore.cli import main  # noqa: E402
from uavcore.errors import InvalidOptionError, UnknownOptimizerError  # noqa: E402
from uavcore.ioh.bridge import (  # noqa: E402
    IOHBoxProblem,
    UAVIOHProblem,
    ioh_function_id,
    log_runs,
    output_files,
    run_ioh,
)


def _read_dat(path):
    """Runs of an IOHprofiler .dat file: list of (evaluations[], raw_y[])."""
    runs, cur = [], None
    for line in path.read_text().splitlines():
        if line.startswith("evaluations"):
            assert line.split() == ["evaluations", "raw_y"]
            cur = ([], [])
            runs.append(cur)
        elif line.strip():
            e, y = line.split()
            cur[0].append(int(e))
            cur[1].append(float(y))
    return runs


def test_problem_bounds_ids_and_values():
    p9 = UAVIOHProblem(9, 4)  # created before 2: ids must not depend on registration order
    p2 = UAVIOHProblem("uav56-v1/02", 4)
    assert (p9.meta_data.problem_id, p2.meta_data.problem_id) == (5630, 5615) == (ioh_function_id(9),
                                                                                 ioh_function_id(2))
    assert (p9.meta_data.instance, p2.meta_data.instance) == (5, 2)
    assert p2.meta_data.name == "UAV56v1_T15" and p9.meta_data.name == "UAV56v1_T30"
    assert p2.meta_data.n_variables == 12
    ref = uavcore.Problem(uavcore.load_instance(2), 4)
    assert np.array_equal(np.array(p2.bounds.lb), ref.lower)  # per-dimension, despite ioh 0.4.2's bug
    assert np.array_equal(np.array(p2.bounds.ub), ref.upper)
    assert len(set(np.array(p2.bounds.ub).tolist())) == 3
    x = np.random.default_rng(0).uniform(ref.lower, ref.upper, (3, ref.dim))
    assert np.allclose(p2(x), ref.evaluate(x))
    assert not np.isfinite(p2.optimum.y)  # unknown optimum
    p2.reset()
    assert np.array_equal(np.array(p2.bounds.lb), ref.lower)
    custom = dataclasses.replace(uavcore.load_instance(2), id="my-map")
    with pytest.raises(InvalidOptionError, match="function_id"):
        UAVIOHProblem(custom, 4)
    assert UAVIOHProblem(custom, 4, function_id=7001).meta_data.problem_id == 7001


def test_box_problem_counts_exactly_with_truncated_batches():
    p = UAVIOHProblem(0, 3)
    box = IOHBoxProblem(p)
    res = uavcore.minimize(box, "RS", budget=1234, seed=1, batch_size=500)  # last batch truncated to 234
    assert res.nfev == 1234 == p.state.evaluations
    assert "breakdown" in res.extra and res.problem == "uav56-v1/00@DV3"
    assert np.isclose(res.f, p.uav.cost(res.x)) and np.isclose(res.f, p.state.current_best.y)
    bbob = ioh.get_problem(3, 1, 5, ioh.ProblemClass.BBOB)  # any ioh minimisation problem works too
    res = uavcore.minimize(IOHBoxProblem(bbob), "RS", budget=700, seed=2, batch_size=300)
    assert res.nfev == 700 == bbob.state.evaluations and res.extra == {}


def test_one_optimizer_on_two_instances_writes_analyzer_files(tmp_path):
    results = run_ioh("RS", [3, 8], 5, 1500, runs=2, seed=10, root=tmp_path, folder_name="rs",
                      options={"batch_size": 256})
    assert [r.problem for r in results] == ["uav56-v1/03@DV5"] * 2 + ["uav56-v1/08@DV5"] * 2
    assert all(r.nfev == 1500 for r in results)
    for k, (fid, name, iid) in enumerate(((5630, "UAV56v1_T30", 2), (5615, "UAV56v1_T15", 5))):  # instances 3, 8
        meta = json.loads((tmp_path / "rs" / f"IOHprofiler_f{fid}_{name}.json").read_text())
        assert meta["function_id"] == fid and meta["function_name"] == name
        assert meta["maximization"] is False and meta["algorithm"]["name"] == "RS"
        assert meta["algorithm"]["info"] == "batch_size=256"
        assert {"budget": "1500"} in meta["experiment_attributes"] and meta["run_attributes"] == ["seed"]
        (scen,) = meta["scenarios"]
        assert scen["dimension"] == 15
        mine = results[2 * k:2 * k + 2]
        assert [r["evals"] for r in scen["runs"]] == [r.nfev for r in mine]
        assert [r["instance"] for r in scen["runs"]] == [iid, iid]
        assert [r["seed"] for r in scen["runs"]] == [10, 11]
        assert [r["best"]["y"] for r in scen["runs"]] == pytest.approx([r.f for r in mine])
        assert [r["best"]["evals"] for r in scen["runs"]] == [r.evals_at_best for r in mine]
        runs = _read_dat(tmp_path / "rs" / scen["path"])
        assert len(runs) == 2
        for (ev, y), res in zip(runs, mine):
            # improvement rows, then ioh's closing row at the last evaluation
            assert ev[-1] == res.nfev and all(a < b for a, b in zip(ev, ev[1:]))
            assert all(b < a for a, b in zip(y[:-1], y[1:-1]))
            assert min(y) == pytest.approx(res.f)
            hist = res.history
            assert ev[:-1] == hist[:, 0].astype(int).tolist()
    assert len(output_files(tmp_path)) == 4


def test_log_runs_single_task_and_errors(tmp_path):
    (res,) = log_runs("RS", 1, 3, 400, [5], root=tmp_path, folder_name="task")
    assert res.nfev == 400
    assert (tmp_path / "task" / "IOHprofiler_f5630_UAV56v1_T30.json").exists()
    with pytest.raises(UnknownOptimizerError, match="valid names"):
        log_runs("NOPE", 1, 3, 400, [5], root=tmp_path)
    with pytest.raises(InvalidOptionError, match="seeds"):
        log_runs("RS", 1, 3, 400, [-1], root=tmp_path)


def test_cli_ioh(tmp_path, capsys):
    rc = main(["ioh", "-a", "RS", "-i", "0,1", "-n", "3", "--evaluations", "300", "-r", "1", "-O", "batch_size=100",
               "--out", str(tmp_path), "--no-progress"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "nfev = 300" in out and "IOHprofiler files" in out
    assert len(output_files(tmp_path)) == 4
    with pytest.raises(SystemExit):  # argparse names the flag: "argument --option/-O: expected KEY=VALUE"
        main(["ioh", "-a", "RS", "-O", "oops", "--out", str(tmp_path)])


@pytest.mark.parametrize("name", ["DE", "NM", "LSHADE"])
def test_study_optimizers_run_through_ioh(name, tmp_path):
    assert name in uavcore.OPTIMIZERS  # a study optimizer that is missing is a failure, not a skip
    (res,) = log_runs(name, 0, 3, 600, [1], root=tmp_path, folder_name=name)  # raises if counts differ
    assert 0 < res.nfev <= 600
    meta = json.loads(next((tmp_path / name).glob("IOHprofiler_*.json")).read_text())
    assert meta["scenarios"][0]["runs"][0]["evals"] == res.nfev


def test_parallel_workers_keep_fixed_ids(tmp_path):
    # each worker process registers its own problems: ids must still be those of uavcore.ioh.ids
    results = run_ioh("RS", [5, 4], 3, 200, runs=1, root=tmp_path, folder_name="par", workers=2)
    assert [r.nfev for r in results] == [200, 200]
    for idx, fid, name in ((4, 5615, "UAV56v1_T15"), (5, 5630, "UAV56v1_T30")):
        meta = json.loads((tmp_path / f"par_i{idx:02d}" / f"IOHprofiler_f{fid}_{name}.json").read_text())
        assert meta["function_id"] == fid and meta["scenarios"][0]["runs"][0]["instance"] == 3


def _read_ioh_folder(folder):
    """An independent reader of IOHanalyzer's format, written from its documentation: each
    ``IOHprofiler_f<fid>_<name>.json`` lists per dimension a ``.dat`` path and its runs (instance, evals,
    best {evals, y}) in file order; each ``.dat`` holds one block per run, a header line
    ``evaluations raw_y`` followed by ``<evaluations> <y>`` lines (improvements, then the last evaluation)."""
    out = []
    for jf in sorted(folder.glob("IOHprofiler_f*.json")):
        meta = json.loads(jf.read_text())
        assert meta["maximization"] is False and meta["attributes"][:2] == ["evaluations", "raw_y"]
        for sc in meta["scenarios"]:
            blocks, cur = [], None
            for line in (folder / sc["path"]).read_text().splitlines():
                if line.startswith("evaluations"):
                    cur = []
                    blocks.append(cur)
                elif line.strip():
                    e, y = line.split()
                    cur.append((int(e), float(y)))
            assert len(blocks) == len(sc["runs"])
            for run, blk in zip(sc["runs"], blocks):
                evals = [e for e, _ in blk]
                assert evals == sorted(evals) and evals[-1] == run["evals"]
                out.append({"algorithm": meta["algorithm"]["name"], "fid": meta["function_id"],
                            "dim": sc["dimension"], "iid": run["instance"], "best_y": run["best"]["y"],
                            "min_y": min(y for _, y in blk), "evals": run["evals"], "seed": run["seed"]})
    return out


def test_export_records_to_ioh_follows_ioh_conventions_and_never_duplicates(tmp_path):
    from uavcore.bench.sweep import SweepSpec, run_sweep
    from uavcore.ioh.export import export_ioh
    from uavcore.records import read_runs
    from uavcore.study import Method

    rec = tmp_path / "rec"
    run_sweep(SweepSpec(optimizers=("RS", "DE"), instances=(0, 1, 2), dims=(2, 3), base_budgets=(10,), seeds=2,
                        master_seed=5), rec, backend="serial", progress=False)
    run_sweep(SweepSpec(optimizers=("DE",), instances=(0,), dims=(2,), base_budgets=(10,), seeds=1, master_seed=5,
                        optimizer_options={"DE": {"pop_size": 10}}), tmp_path / "var", backend="serial",
              progress=False)
    root = tmp_path / "ioh"
    s = export_ioh([rec, tmp_path / "var"], root)
    assert (s.added, s.already) == (25, 0) and sorted(s.algorithms) == ["DE[pop_size=100]", "DE[pop_size=10]", "RS"]
    got = (_read_ioh_folder(root / "RS") + _read_ioh_folder(root / "DE_pop_size=100_")
           + _read_ioh_folder(root / "DE_pop_size=10_"))
    assert len(got) == 25
    # one function per threat class, the terrains as instances, dimension 3 DV
    assert {(g["fid"], g["iid"]) for g in got} == {(5615, 1), (5630, 1), (5615, 2)}
    assert {g["dim"] for g in got} == {6, 9}
    # best values equal the records'
    recs = {(Method.of_record(r).label, r.instance_id, r.n_waypoints, str(r.seed)): r.f for r in read_runs(rec)}
    for g in got:
        if g["algorithm"] == "DE[pop_size=10]":
            continue
        inst = f"uav56-v1/{2 * (g['iid'] - 1) + (g['fid'] == 5630):02d}"
        f = recs[(g["algorithm"], inst, g["dim"] // 3, g["seed"])]
        assert g["best_y"] == pytest.approx(f, rel=1e-12) and g["min_y"] == pytest.approx(f, rel=1e-9)
    # exporting again (and a superset) adds nothing twice
    s2 = export_ioh([rec, rec], root)
    assert (s2.added, s2.already) == (0, 24)
    assert len(_read_ioh_folder(root / "RS")) == 12


def test_ioh_export_loads_in_iohinspector(tmp_path):
    iohinspector = pytest.importorskip("iohinspector")  # the IOH project's own reader (optional dependency)
    from uavcore.ioh.export import export_ioh
    from uavcore.records import read_runs

    bags = Path(__file__).parent.parent / "bags"
    export_ioh([bags / "sweep_tiny", bags / "node_session"], tmp_path)
    dm = iohinspector.DataManager()
    for d in sorted(p for p in tmp_path.iterdir() if p.is_dir()):
        dm.add_folder(str(d))
    ov = dm.overview
    assert ov.height == 32 and set(ov["algorithm_name"]) == {"DE[pop_size=100]", "LSHADE", "PSO[pop_size=100]", "RS"}
    assert set(ov["function_id"]) == {5615, 5630} and set(ov["dimension"]) == {15, 30}
    best = sorted(ov["best_y"].to_list())
    assert best == pytest.approx(sorted(r.f for r in read_runs(bags / "sweep_tiny")), rel=1e-12)


def test_ioh_and_ioh_export_number_the_suite_alike(tmp_path):
    """One scheme (uavcore.ioh.ids): a run through ioh and the same run exported from its record
    land in the same IOH function, instance and dimension, under the same file names."""
    from uavcore.bench.sweep import SweepSpec, run_sweep
    from uavcore.ioh.export import export_ioh
    from uavcore.ioh.ids import ioh_ids

    assert [tuple(ioh_ids(i)) for i in (0, 1, 2, 55)] == [
        (5615, "UAV56v1_T15", 1), (5630, "UAV56v1_T30", 1), (5615, "UAV56v1_T15", 2), (5630, "UAV56v1_T30", 28)]
    for i in range(56):  # the classes are the threat counts
        assert ioh_ids(i).function_name.endswith(f"T{uavcore.load_instance(i).n_threats}")
    instances = (0, 1, 4)
    run_ioh("RS", list(instances), 2, 30, runs=1, root=tmp_path / "run", folder_name="RS")
    run_sweep(SweepSpec(optimizers=("RS",), instances=instances, dims=(2,), base_budgets=(5,), seeds=1),
              tmp_path / "rec", backend="serial", progress=False)
    export_ioh([tmp_path / "rec"], tmp_path / "exp")

    def ids(folder):
        return sorted((g["fid"], g["iid"], g["dim"]) for g in _read_ioh_folder(folder))

    ran, exported = ids(tmp_path / "run" / "RS"), ids(tmp_path / "exp" / "RS")
    assert ran == exported == sorted((ioh_ids(i).function_id, ioh_ids(i).instance, 6) for i in instances)
    assert (sorted(p.name for p in (tmp_path / "run" / "RS").glob("IOHprofiler_*.json"))
            == sorted(p.name for p in (tmp_path / "exp" / "RS").glob("IOHprofiler_*.json")))
