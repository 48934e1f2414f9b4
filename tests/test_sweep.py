"""Sweeps: task-keyed seeds, local pool and Dask, failures, resume after SIGKILL, end-to-end scoring."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import uavcore
from uavcore.bench.sweep import DaskNotAvailable, SweepSpec, SweepTask, run_sweep, run_task, task_seed
from uavcore.errors import InvalidOptionError, UnknownOptimizerError
from uavcore.records import read_runs


def _two_optimizers() -> tuple[str, str]:
    names = list(uavcore.OPTIMIZERS)
    assert "RS" in names
    other = next((n for n in ("DE", "PSO", "LSHADE") if n in names), None) or next(n for n in names if n != "RS")
    return "RS", other


TINY = dict(instances=(0, 1), dims=(5,), base_budgets=(20,), seeds=2, master_seed=7)


def test_seeds_depend_on_task_only() -> None:
    t = SweepTask("RS", 3, 10, 1000, 0)
    assert task_seed(5, t) == task_seed(5, SweepTask("RS", 3, 10, 1000, 0))
    others = [SweepTask("RS", 3, 10, 1000, 1), SweepTask("DE", 3, 10, 1000, 0), SweepTask("RS", 4, 10, 1000, 0),
              SweepTask("RS", 3, 5, 1000, 0), SweepTask("RS", 3, 10, 100, 0)]
    seeds = {task_seed(5, o) for o in others} | {task_seed(5, t), task_seed(6, t)}
    assert len(seeds) == 7
    assert t.budget == 30000 and t.run_id == "RS|uav56-v1/03|DV10|B1000|r0"


def test_spec_validation() -> None:
    with pytest.raises(UnknownOptimizerError, match="valid names"):
        SweepSpec(optimizers=("NOPE",))
    with pytest.raises(InvalidOptionError, match="dims"):
        SweepSpec(optimizers=("RS",), dims=(0,))
    with pytest.raises(InvalidOptionError, match="seeds"):
        SweepSpec(optimizers=("RS",), seeds=0)
    s = SweepSpec(optimizers=("rs",), instances=("uav56-v1/02", 3), dims=(5, 10), base_budgets=(10,), seeds=3)
    assert s.optimizers == ("RS",) and s.instances == (2, 3) and len(s) == len(s.tasks()) == 12


def test_tasks_come_cell_by_cell() -> None:
    """Instance-major, and every optimizer of a cell (instance, B, DV, repeat) in a row: a sweep
    stopped after any whole number of cells has recorded complete cells."""
    s = SweepSpec(optimizers=("RS", "DE", "PSO"), instances=(4, 1), dims=(5, 10), base_budgets=(10, 20), seeds=2)
    tasks = s.tasks()
    assert len(tasks) == len(s) == 3 * 2 * 2 * 2 * 2 and len({t.run_id for t in tasks}) == len(tasks)
    cells = [(t.instance, t.base_budget, t.n_waypoints, t.repeat) for t in tasks]
    for k in range(0, len(tasks), 3):
        assert len(set(cells[k:k + 3])) == 1 and [t.optimizer for t in tasks[k:k + 3]] == ["RS", "DE", "PSO"]
    assert [c[0] for c in cells[::3]] == [4] * 8 + [1] * 8  # the instances in the order given


def test_invalid_option_fails_before_any_run(tmp_path: Path) -> None:
    for opts, match in (({"RS": {"batch_size": 0}}, "batch_size"), ({"RS": {"nonexistent": 1}}, "unknown option")):
        with pytest.raises(InvalidOptionError, match=match):
            SweepSpec(optimizers=("RS",), instances=(0,), dims=(5,), base_budgets=(10,), optimizer_options=opts)
    assert not (tmp_path / "f").exists()


def test_failed_run_is_recorded_and_sweep_goes_on(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = SweepSpec(optimizers=("RS",), instances=(0,), dims=(5,), base_budgets=(10,), seeds=2)

    def boom(*a: object, **k: object) -> None:
        raise RuntimeError("kernel exploded")

    with monkeypatch.context() as m:
        m.setattr(uavcore, "minimize", boom)
        s = run_sweep(spec, tmp_path / "f", backend="serial", progress=False)
        assert (s.ran, s.failed) == (2, 2)
        runs = read_runs(tmp_path / "f")
        assert len(runs) == 2 and all(not r.ok and "kernel exploded" in (r.error or "") for r in runs)
        # failed runs are not redone on resume unless asked
        assert run_sweep(spec, tmp_path / "f", backend="serial", progress=False).ran == 0
    s = run_sweep(spec, tmp_path / "f", backend="serial", progress=False, retry_failed=True)
    assert (s.ran, s.failed) == (2, 0)


def test_tiny_sweep_local_pool_matches_serial_and_scores(tmp_path: Path) -> None:
    a, b = _two_optimizers()
    spec = SweepSpec(optimizers=(a, b), **TINY)
    s1 = run_sweep(spec, tmp_path / "pool", workers=2, progress=False)
    assert (s1.total, s1.ran, s1.failed) == (8, 8, 0)
    s2 = run_sweep(spec, tmp_path / "serial", backend="serial", progress=False)
    pool = {r.run_id: r for r in read_runs(tmp_path / "pool")}
    ser = {r.run_id: r for r in read_runs(tmp_path / "serial")}
    assert set(pool) == set(ser) == {t.run_id for t in spec.tasks()} and s2.ran == 8
    assert all(pool[k].same_result(ser[k]) for k in pool)  # same results whatever the scheduling
    # run_task alone reproduces a sweep run
    t = spec.tasks()[3]
    assert run_task(t, spec.master_seed).same_result(pool[t.run_id])
    # nothing left to do on a second pass
    assert run_sweep(spec, tmp_path / "pool", workers=2, progress=False).ran == 0

    from uavcore.reports import write_report

    rep = write_report(tmp_path / "pool", tmp_path / "report", figures=False)
    assert rep.runs == 8
    text = (tmp_path / "report" / "tables" / "summary_DV5_B20.md").read_text()
    assert a in text and b in text and "Friedman rank" in text


def test_tiny_sweep_on_dask_local_cluster(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    a, b = _two_optimizers()
    spec = SweepSpec(optimizers=(a, b), **TINY)
    # the sweep runs from a script with the __main__ guard the spawn start method needs
    script = tmp_path / "dask_sweep.py"
    script.write_text(
        "import sys\n"
        "from uavcore.bench.sweep import SweepSpec, run_sweep\n"
        "if __name__ == '__main__':\n"
        f"    spec = SweepSpec(optimizers=({a!r}, {b!r}), instances=(0, 1), dims=(5,), base_budgets=(20,),"
        " seeds=2, master_seed=7)\n"
        "    s = run_sweep(spec, sys.argv[1], backend='dask', workers=2, progress=False)\n"
        "    print('RAN', s.ran, s.failed)\n"
        "    from dask.distributed import LocalCluster\n"
        "    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as c:\n"
        "        s = run_sweep(spec, sys.argv[2], scheduler=c.scheduler_address, progress=False)\n"
        "    print('SCHEDULER', s.ran, s.failed)\n")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, str(script), str(tmp_path / "dask"), str(tmp_path / "sched")],
                         capture_output=True, text=True, timeout=240, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "RAN 8 0" in out.stdout and "SCHEDULER 8 0" in out.stdout
    ref = {t.run_id: run_task(t, spec.master_seed) for t in spec.tasks()}
    for d in ("dask", "sched"):  # LocalCluster and an existing scheduler's address
        got = {r.run_id: r for r in read_runs(tmp_path / d)}
        assert set(got) == set(ref) and all(got[k].same_result(ref[k]) for k in ref)
    assert len({r.config["task_pid"] for r in got.values()}) >= 1


def test_resume_after_sigkill_no_missing_no_duplicates(tmp_path: Path) -> None:
    a, b = _two_optimizers()
    out = tmp_path / "resume"
    args = [sys.executable, "-m", "uavcore.cli", "sweep", "-a", f"{a},{b}", "-i", "0,1", "-d", "5", "-B", "2000",
            "-r", "6", "--master-seed", "3", "--out", str(out), "--serial", "--no-progress"]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                            start_new_session=True)
    t0 = time.monotonic()
    n = 0
    try:
        while time.monotonic() - t0 < 90 and proc.poll() is None:
            time.sleep(0.05)
            if out.exists():
                n = len(read_runs(out, errors=[]))
                if n >= 3:
                    break
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert 3 <= n < 24, f"the sweep was not interrupted mid-way ({n} runs)"
    before = len(read_runs(out, errors=[]))
    done = subprocess.run(args, capture_output=True, text=True, env=env, timeout=180)
    assert done.returncode == 0, done.stderr[-2000:]
    ids = [r.run_id for r in read_runs(out, errors=[])]
    assert len(ids) == 24 and len(set(ids)) == 24  # none missing, none duplicated
    assert f"{before} already recorded" in done.stdout
    # the killed session's file was sealed: every file is complete, so rosbags reads the folder
    from rosbags.rosbag2 import Reader

    with Reader(out) as rd:
        assert sum(1 for c, _, _ in rd.messages() if c.topic == "/uavcore/run") == 24


def test_missing_dask_gives_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    spec = SweepSpec(optimizers=("RS",), instances=(0,), dims=(5,), base_budgets=(5,))
    with pytest.raises(DaskNotAvailable, match=r"uav-planner\[dask\]"):
        run_sweep(spec, tmp_path / "x", backend="dask", progress=False)
    assert not (tmp_path / "x").exists()
    with pytest.raises(InvalidOptionError, match="backend"):
        run_sweep(spec, tmp_path / "x", backend="ray", progress=False)


def test_resume_checks_the_configuration(tmp_path: Path) -> None:
    """Another --master-seed or --time-limit refuses, naming the difference; another option value is another
    method (new runs of the same folder); more optimizers can be added to a folder later."""
    from uavcore.bench.sweep import ResumeConflict

    out = tmp_path / "s"
    base = dict(instances=(0,), dims=(3,), base_budgets=(10,), seeds=1)
    assert run_sweep(SweepSpec(optimizers=("RS",), master_seed=1, **base), out, backend="serial",
                     progress=False).ran == 1
    with pytest.raises(ResumeConflict, match=r"--master-seed recorded 1, now 2"):
        run_sweep(SweepSpec(optimizers=("RS",), master_seed=2, **base), out, backend="serial", progress=False)
    with pytest.raises(ResumeConflict, match=r"--time-limit recorded None, now 5.0"):
        run_sweep(SweepSpec(optimizers=("RS",), master_seed=1, time_limit=5.0, **base), out, backend="serial",
                  progress=False)
    assert len(read_runs(out)) == 1  # nothing ran, nothing was written
    same = run_sweep(SweepSpec(optimizers=("RS",), master_seed=1, **base), out, backend="serial", progress=False)
    assert (same.ran, same.skipped) == (0, 1)
    variant = SweepSpec(optimizers=("RS",), master_seed=1, optimizer_options={"RS": {"batch_size": 7}}, **base)
    assert variant.tasks()[0].run_id == "RS[batch_size=7]|uav56-v1/00|DV3|B10|r0"
    assert run_sweep(variant, out, backend="serial", progress=False).ran == 1
    more = run_sweep(SweepSpec(optimizers=("RS", "NM"), master_seed=1, **base), out, backend="serial", progress=False)
    assert (more.ran, more.skipped) == (1, 1)
    from uavcore.stats import Results

    res = Results.load(out)
    assert res.optimizers == ["NM", "RS", "RS[batch_size=7]"] and len(res.runs) == 3


def test_resume_accepts_folders_written_before_method_labels(tmp_path: Path) -> None:
    """Records of the previous code (run id without label, all options resolved in ``options``) resume."""
    from uavcore.records import RecordWriter

    out = tmp_path / "old"
    spec = SweepSpec(optimizers=("RS",), instances=(0,), dims=(3,), base_budgets=(10,), seeds=2, master_seed=4)
    old = [run_task(t, 4) for t in spec.tasks()]
    assert all(r.ok and r.run_id.startswith("RS|") and r.options for r in old)
    with RecordWriter(out) as w:  # as the old code wrote them (bags/sweep_tiny is such a folder too)
        for r in old:
            w.write_run(r)
    s = run_sweep(spec, out, backend="serial", progress=False)
    assert (s.ran, s.skipped) == (0, 2)
    with pytest.raises(Exception, match="master-seed recorded 4"):
        run_sweep(SweepSpec(optimizers=("RS",), instances=(0,), dims=(3,), base_budgets=(10,), seeds=2,
                            master_seed=5), out, backend="serial", progress=False)
    tiny = tmp_path / "tiny"
    import shutil

    shutil.copytree(Path(__file__).parent.parent / "bags" / "sweep_tiny", tiny)
    before = sorted(p.name for p in tiny.iterdir())
    s = run_sweep(SweepSpec(optimizers=("DE", "LSHADE", "PSO", "RS"), instances=(0, 1), dims=(5, 10),
                            base_budgets=(100,), seeds=2, master_seed=1), tiny, backend="serial", progress=False)
    assert (s.ran, s.skipped) == (0, 32) and sorted(p.name for p in tiny.iterdir()) == before


def test_unreachable_scheduler_fails_fast_and_leaves_no_file(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    import socket

    with socket.socket() as sock:  # a free port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    from uavcore.bench.sweep import DaskUnreachable

    spec = SweepSpec(optimizers=("RS",), instances=(0,), dims=(3,), base_budgets=(5,))
    t0 = time.perf_counter()
    with pytest.raises(DaskUnreachable, match=rf"tcp://127.0.0.1:{port}.*dask scheduler.*dask worker"):
        run_sweep(spec, tmp_path / "x", scheduler=f"tcp://127.0.0.1:{port}", progress=False, connect_timeout=2.0)
    assert time.perf_counter() - t0 < 10.0
    assert not (tmp_path / "x").exists() or not list((tmp_path / "x").iterdir())


def test_dask_warns_while_no_worker_joined() -> None:
    from uavcore.bench.backends import _run_dask

    class FakeClient:
        def scheduler_info(self) -> dict:
            return {"workers": {}}

        def submit(self, *a: object, **k: object) -> None:
            time.sleep(0.5)  # the scheduler never answers: the watcher must speak meanwhile
            raise KeyboardInterrupt

        def close(self) -> None:
            pass

    said: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        _run_dask([(SweepTask("RS", 0, 3, 5, 0), 0, None, None)], FakeClient(), "tcp://h:8786", lambda r: None,
                  worker_wait=0.1, warn=said.append)
    assert said and "no Dask worker has joined the scheduler tcp://h:8786" in said[0] and "dask worker" in said[0]


def test_nan_costs_are_counted_per_run_named_and_reported(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each sweep record carries how many of its evaluations had a NaN cost; a run with any is
    named in a warning, and the report sums them per method."""
    import numpy as np

    from uavcore.errors import NonFiniteCostWarning
    from uavcore.reports import write_report

    spec = SweepSpec(optimizers=("RS",), instances=(0,), dims=(5,), base_budgets=(10,), seeds=2)
    real = uavcore.minimize

    def nan_rows_first(prob: uavcore.Problem, name: str, **kw: object) -> object:
        prob.evaluate(np.full((3, prob.dim), np.nan))  # as an optimizer whose state went non-finite
        return real(prob, name, **kw)

    with monkeypatch.context() as m:
        m.setattr(uavcore, "minimize", nan_rows_first)
        with pytest.warns(NonFiniteCostWarning, match=r"RS\|uav56-v1/00\|DV5\|B10\|r[01]: 3 of 150 evaluations"):
            run_sweep(spec, tmp_path / "nan", backend="serial", progress=False)
    assert [r.config["nonfinite_evaluations"] for r in read_runs(tmp_path / "nan")] == [3, 3]
    run_sweep(SweepSpec(optimizers=("DE",), instances=(0,), dims=(5,), base_budgets=(10,)), tmp_path / "nan",
              backend="serial", progress=False)
    de = [r for r in read_runs(tmp_path / "nan") if r.optimizer == "DE"]
    assert [r.config["nonfinite_evaluations"] for r in de] == [0]
    write_report(tmp_path / "nan", tmp_path / "rep", figures=False)
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "in the 3 run(s) that count them: RS 2 run(s), 6 evaluation(s)." in text


def test_count_nonfinite_passes_other_warnings_on() -> None:
    import warnings

    from uavcore.bench.task import count_nonfinite
    from uavcore.errors import NonFiniteCostWarning

    with pytest.warns(RuntimeWarning, match="something else"):
        with count_nonfinite() as n:
            warnings.warn(NonFiniteCostWarning("x", 4), stacklevel=1)
            warnings.warn(NonFiniteCostWarning("x", 4), stacklevel=1)  # the same message twice: both count
            warnings.warn("something else", RuntimeWarning, stacklevel=1)
    assert n == [8]


def test_plan_says_what_a_resumed_sweep_runs_and_how_long_without_writing(tmp_path: Path) -> None:
    """``plan_sweep`` (``uav-bench sweep --plan``) runs and writes nothing: it counts the grid, the
    recorded runs and the runs to do exactly as the sweep would, estimates each run to do from the
    folder's mean run time of its method, DV and B (or of the same optimizer's other methods), and
    refuses a configuration the sweep would refuse."""
    from uavcore.bench.sweep import ResumeConflict, plan_sweep

    out = tmp_path / "s"
    base = dict(dims=(3,), base_budgets=(10,), seeds=1, master_seed=1)
    empty = plan_sweep(SweepSpec(optimizers=("RS", "NM"), instances=(0, 1), **base), out)
    assert (empty.total, empty.recorded, len(empty.todo)) == (4, 0, 4) and not out.exists()
    assert all(n == 4 // 2 and s == 0.0 and unk == n for _, n, _, s, _, unk in empty.rows())
    assert "4 run(s) have no recorded run" in empty.table(2)

    run_sweep(SweepSpec(optimizers=("RS", "NM"), instances=(0,), **base), out, backend="serial", progress=False)
    recs = {r.run_id: r for r in read_runs(out)}
    files = sorted((p.name, p.stat().st_mtime_ns) for p in out.iterdir())
    spec = SweepSpec(optimizers=("RS", "NM"), instances=(0, 1, 2), extra_methods=("RS[batch_size=7]",), **base)
    plan = plan_sweep(spec, out)
    assert sorted((p.name, p.stat().st_mtime_ns) for p in out.iterdir()) == files  # nothing written
    assert (plan.total, plan.recorded) == (9, 2)
    assert [t.run_id for t in plan.todo] == [t.run_id for t in spec.tasks() if t.run_id not in recs]
    wall = {o: recs[f"{o}|uav56-v1/00|DV3|B10|r0"].wall_time for o in ("RS", "NM")}
    rows = {r[0]: r[1:] for r in plan.rows()}
    assert rows["RS"] == (2, 1, pytest.approx(2 * wall["RS"]), 0, 0)
    assert rows["NM"] == (2, 1, pytest.approx(2 * wall["NM"]), 0, 0)
    assert rows["RS[batch_size=7]"] == (3, 0, pytest.approx(3 * wall["RS"]), 3, 0)  # from RS's runs
    text = plan.table(2)
    assert "9 run(s) in the grid, 2 recorded (0 failed), 7 to run" in text
    assert "| RS[batch_size=7] | 3 | 0 |" in text and "3 run(s) estimated from the same optimizer's other" in text
    assert run_sweep(spec, out, backend="serial", progress=False).ran == len(plan.todo)  # as planned
    assert "nothing to run" in plan_sweep(spec, out).table(1)
    with pytest.raises(ResumeConflict, match=r"--master-seed recorded 1, now 2"):
        plan_sweep(SweepSpec(optimizers=("RS",), instances=(0,), dims=(3,), base_budgets=(10,), master_seed=2), out)


def test_sweep_cli_plan_runs_nothing(tmp_path: Path) -> None:
    """``uav-bench sweep --plan`` prints the plan and exits 0; the folder stays as it was (absent)."""
    out = tmp_path / "s"
    res = subprocess.run([sys.executable, "-m", "uavcore.cli", "sweep", "-a", "RS,NM", "-i", "0,1", "-n", "3",
                          "-B", "10", "-j", "2", "-o", str(out), "--plan"], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"))
    assert res.returncode == 0, res.stderr
    assert "sweep plan: 4 run(s) in the grid, 0 recorded (0 failed), 4 to run" in res.stdout
    assert "| RS | 2 | 0 | 0.0 + 2 run(s) without an estimate |" in res.stdout
    assert not out.exists()
