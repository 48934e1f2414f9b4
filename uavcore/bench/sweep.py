"""Benchmark sweeps (docs/requirements.md: Benchmark): optimizers x instances x DV x base budgets x seeds.

Each run is an independent task: ``uavcore.minimize(Problem(instance, DV), optimizer,
budget=3 * DV * B, seed=...)``, run on a local process pool (default), on a Dask
``LocalCluster`` or on an existing Dask scheduler, or serially in this process.

* **Seeds** are derived from one master seed and the task's key only
  (``SeedSequence(master, spawn_key=(instance, DV, B, repeat, crc32(optimizer)))``), so a run's
  result does not depend on scheduling order, worker count or which other runs are in the grid.
* **Records**: the driver process writes every finished run to the output folder (a rosbag2
  bag directory of MCAP files, one new file per sweep session, one chunk per run) with
  :class:`uavcore.records.RecordWriter`. Workers only compute, so nothing is lost when a
  worker dies and nothing needs a shared file system on a cluster.
* **Run ids** name the method with its non-default options
  (``"DE[pop_size=20]|uav56-v1/07|DV10|B1000|r0"``; a default run keeps ``"DE|..."``), so a
  sweep of another option variant into the same folder adds new runs (a new method) instead of
  answering "already recorded". Options, optimizer names and instances are validated before
  anything runs or is written.
* **Resumable**: a sweep re-run with the same output folder first rewrites any truncated file
  of a killed session as a complete one (:func:`uavcore.records.seal_truncated`), then reads
  the runs already recorded and skips them (ids recomputed from each record's fields, so
  folders written by older code resume too), so finished runs are neither redone nor
  duplicated. **Configuration check**: when a recorded run of the grid was made with another
  ``master_seed`` or ``time_limit`` (read from the record's own fields), the sweep refuses
  with :class:`ResumeConflict` naming the differences and runs nothing. Adding optimizers,
  instances, DVs, budgets or repeats to a folder is fine. One sweep at a time per output folder.
* **Failures**: a run that raises is recorded with ``status="failed"`` and its error; the
  sweep goes on (failed runs are retried on resume only with ``retry_failed=True``).
* **Progress**: a tqdm bar of runs done / total with ETA. :func:`plan_sweep` says beforehand, without
  running or writing anything, what a (resumed) sweep would run and about how long it would take,
  from the mean run time of the folder's own records per method, DV and B.
* **Dask**: an unreachable ``scheduler`` fails within ``connect_timeout`` seconds with one
  line naming the address and what to start (:class:`DaskUnreachable`), before any file is
  written; when no worker has joined after ``worker_wait`` seconds a warning says so.
* **No empty files**: the session's record file is created with its first finished run.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavcore.bench.backends import DaskNotAvailable, DaskUnreachable, dask_client, dask_module, progress_bar, run_tasks
from uavcore.bench.task import SweepTask, _instance, run_task, task_seed
from uavcore.errors import InvalidOptionError, UavcoreError
from uavcore.records import RecordWriter, RunRecord, check_bag_folder, read_runs, seal_truncated
from uavcore.study.method import Method
from uavcore.study.protocol import STUDY_DIMS

__all__ = [
    "DaskNotAvailable",
    "DaskUnreachable",
    "ResumeConflict",
    "SweepOptionError",
    "SweepPlan",
    "SweepSpec",
    "SweepSummary",
    "SweepTask",
    "check_resume",
    "plan_sweep",
    "record_folder",
    "run_sweep",
    "run_task",
    "task_seed",
]


class SweepOptionError(InvalidOptionError):
    """An optimizer option of the sweep (``optimizer_options``) is unknown or has an invalid value."""


class ResumeConflict(UavcoreError, ValueError):
    """The output folder holds runs of this grid recorded with another configuration."""


@dataclass(frozen=True)
class SweepSpec:
    """The grid of a sweep.

    Args:
        optimizers: registry names (validated against ``uavcore.OPTIMIZERS``).
        instances: suite indices or ids (default: all 56).
        dims: DVs (default the study's 5, 10, 15, 20).
        base_budgets: Bs (default 1000); budget per run is ``3 * DV * B``.
        seeds: repetitions per cell (``repeat = 0 .. seeds - 1``).
        master_seed: the one seed every run's seed is derived from.
        time_limit: optional wall-time cap per run (seconds).
        optimizer_options: per-optimizer option overrides, ``{name: {option: value}}`` (over
            the optimizer's defaults; the study preset is ``uavcore.study.preset.study_options``).
        extra_methods: further methods of the sweep, as labels (``"EBOwithCMAR[fixed]"``,
            ``"DE[pop_size=100]"``, read by :meth:`uavcore.study.Method.from_label`, relative to
            the study preset) or :class:`~uavcore.study.Method` values. An optimizer may appear
            several times this way; every method is its own run (its own run id).
    """

    optimizers: tuple[str, ...]
    instances: tuple[int, ...] = tuple(range(56))
    dims: tuple[int, ...] = STUDY_DIMS
    base_budgets: tuple[int, ...] = (1000,)
    seeds: int = 1
    master_seed: int = 0
    time_limit: float | None = None
    optimizer_options: dict[str, dict[str, Any]] = field(default_factory=dict)
    extra_methods: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        from uavcore.optim import OPTIMIZERS
        from uavcore.suite import parse_instance_ref

        if not self.optimizers and not self.extra_methods:
            msg = "a sweep needs at least one optimizer"
            raise InvalidOptionError(msg)
        names = tuple(OPTIMIZERS[o].name for o in self.optimizers)  # raises with the valid names
        object.__setattr__(self, "optimizers", names)
        object.__setattr__(self, "instances", tuple(parse_instance_ref(i) for i in self.instances))
        for name, vals in (("dims", self.dims), ("base_budgets", self.base_budgets)):
            vals = tuple(int(v) for v in vals)
            if not vals or any(v < 1 for v in vals):
                msg = f"{name} must be positive integers, got {vals!r}"
                raise InvalidOptionError(msg)
            object.__setattr__(self, name, vals)
        if int(self.seeds) < 1:
            msg = f"seeds must be >= 1, got {self.seeds!r}"
            raise InvalidOptionError(msg)
        if self.time_limit is not None and not self.time_limit > 0:
            msg = f"time_limit must be positive seconds, got {self.time_limit!r}"
            raise InvalidOptionError(msg)
        unknown = sorted(set(self.optimizer_options) - set(names))
        if unknown:
            msg = f"optimizer_options for optimizers not in the sweep: {', '.join(unknown)}"
            raise InvalidOptionError(msg)
        # unknown option names and invalid values fail here, before any run: the one validation
        try:
            methods = {name: Method.parse(name, self.optimizer_options.get(name)) for name in names}
            extras = tuple(m if isinstance(m, Method) else Method.from_label(str(m)) for m in self.extra_methods)
        except InvalidOptionError as exc:
            raise SweepOptionError(str(exc)) from None
        object.__setattr__(self, "_methods", methods)
        runs: dict[str, tuple[str, dict[str, Any] | None]] = {
            methods[n].key_label: (n, self.optimizer_options.get(n)) for n in names}
        for m in extras:  # a method already in the grid is run once
            runs.setdefault(m.key_label, (m.optimizer, {k: v for k, v in m.options if k in m.non_default}))
        object.__setattr__(self, "_runs", runs)

    def method(self, optimizer: str) -> str:
        """The run-id label of ``optimizer``'s method in this sweep (its options that differ from
        the optimizer's defaults, :attr:`uavcore.study.Method.key_label`)."""
        return self._methods[optimizer].key_label

    def methods(self) -> list[tuple[str, str, dict[str, Any] | None]]:
        """Every method of the sweep: ``(run-id label, optimizer, options over its defaults)``."""
        return [(k, o, opts) for k, (o, opts) in self._runs.items()]

    def tasks(self) -> list[SweepTask]:
        """All runs, in a fixed order: instance-major, then B, DV, repeat and optimizer. The runs of
        one cell (instance, B, DV, repeat) for every optimizer are neighbours, so a sweep that is
        stopped part-way has recorded whole cells, which the statistics can rank, and long and
        short methods alternate, so the progress bar's estimate means something. The results
        do not depend on the order (every run's seed comes from its key)."""
        ms = self.methods()
        return [SweepTask(o, i, d, b, r, k) for i in self.instances for b in self.base_budgets
                for d in self.dims for r in range(int(self.seeds)) for k, o, _ in ms]

    def options_of(self, task: SweepTask) -> dict[str, Any] | None:
        """The option overrides (over the optimizer's defaults) ``task`` runs with."""
        return self._runs[task.method or task.optimizer][1]

    def __len__(self) -> int:
        return (len(self._runs) * len(self.instances) * len(self.dims) * len(self.base_budgets)
                * int(self.seeds))

    def total_evaluations(self) -> int:
        """Sum of the budgets of all runs."""
        return sum(t.budget for t in self.tasks())


@dataclass
class SweepSummary:
    """What a sweep did.

    Attributes:
        total: runs in the grid; skipped: already recorded (resume); ran: run now;
        failed: of those, how many failed; wall_time: seconds; out_dir: the record folder;
        file: the record file written by this session (``None`` when nothing ran);
        evaluations: evaluations made by this session's runs.
        sealed: truncated files of an interrupted session rewritten as complete files.
        superseded: runs of the grid recorded by an older revision of their optimizer's code
            (their optimizer's results have changed since), run again by this session.
        other_problem: runs of the grid recorded on another problem (the instance content or the
            cost model differ from today's), run again by this session.
        stopped_early: runs of this session that the wall-time limit ended before their budget
            (recorded and scored with the best cost they reached; the report names them).
    """

    total: int
    skipped: int
    ran: int
    failed: int
    wall_time: float
    out_dir: Path
    file: Path | None
    evaluations: int
    sealed: int = 0
    superseded: int = 0
    other_problem: int = 0
    stopped_early: int = 0

    @property
    def runs_per_second(self) -> float:
        """Throughput of this session."""
        return self.ran / self.wall_time if self.wall_time > 0 else math.nan

    def __str__(self) -> str:
        return (f"sweep: {self.ran} run(s) in {self.wall_time:.1f} s ({self.runs_per_second:.2f} runs/s, "
                f"{self.evaluations / max(self.wall_time, 1e-9):.3g} evals/s), {self.failed} failed, "
                f"{self.skipped} already recorded, {self.total} in the grid -> {self.out_dir}"
                + (f" ({self.sealed} truncated file(s) sealed)" if self.sealed else "")
                + (f"; {self.superseded} run(s) recorded by older optimizer revisions were run again"
                   if self.superseded else "")
                + (f"; {self.other_problem} run(s) recorded on another problem (instance content or cost model) "
                   "were run again" if self.other_problem else "")
                + (f"; {self.stopped_early} run(s) stopped at the wall-time limit before their budget (scored with "
                   "the best cost they reached; the report names them)" if self.stopped_early else ""))


def recorded_run_ids(out_dir: str | os.PathLike[str], *, include_failed: bool = True) -> set[str]:
    """Run ids already recorded under ``out_dir`` (complete runs only), recomputed from each record's fields."""
    return set(_recorded(out_dir, include_failed=include_failed))


def _recorded(out_dir: str | os.PathLike[str], *, include_failed: bool = True,
              instances: Sequence[int] = (), other_problem: list[str] | None = None) -> dict[str, RunRecord]:
    """Recorded runs by run id. Records of another problem than their id's answer no id (their
    ids go into ``other_problem``): another cost model than the sweeps', or, on one of the suite
    ``instances`` (the grid's), an instance digest that is not the instance's as loaded now
    (loaded only for the ids that are recorded)."""
    from uavcore.records.key import sweep_run_id
    from uavcore.study.admission import other_model
    from uavcore.suite import instance_id

    p = Path(out_dir)
    if not p.exists():
        return {}
    out: dict[str, RunRecord] = {}
    grid = {instance_id(i): i for i in instances}
    digests: dict[str, str] = {}
    for r in read_runs(p, errors=[]):
        if not (include_failed or r.ok):
            continue
        if r.instance_id in grid and r.instance_id not in digests:
            digests[r.instance_id] = _instance(grid[r.instance_id]).digest()
        d = digests.get(r.instance_id)
        if other_model(r) or (d is not None and r.instance_digest and r.instance_digest != d):
            if other_problem is not None:
                other_problem.append(sweep_run_id(r) or r.run_id)
            continue
        rid = sweep_run_id(r) or r.run_id
        if rid not in out or (r.ok and not out[rid].ok):
            out[rid] = r
    return out


def _superseded_in(recorded: dict[str, RunRecord], ids: set[str]) -> int:
    """How many of the run ids ``ids`` are recorded only by older optimizer revisions (their
    recorded ids carry ``@rev<k>`` after the method label)."""
    n = 0
    for rid in recorded:
        head, sep, rest = rid.partition("|")
        if "@rev" in head and (head.rsplit("@rev", 1)[0] + sep + rest) in ids:
            n += 1
    return n


def check_resume(spec: SweepSpec, recorded: dict[str, RunRecord], tasks: Sequence[SweepTask] | None = None) -> None:
    """Raise :class:`ResumeConflict` when recorded runs of the grid were made with another configuration.

    Compares, per recorded run of the grid, the fields that change a run's result without
    changing its id: the master seed (``config["master_seed"]``, or the recorded ``seed``
    against the one this spec derives) and the per-run ``time_limit``. Option variants have
    their own ids (new runs), so they never conflict.
    """
    diffs: dict[str, set[str]] = {}
    n = 0
    for t in tasks if tasks is not None else spec.tasks():
        rec = recorded.get(t.run_id)
        if rec is None:
            continue
        found = []
        ms = rec.config.get("master_seed")
        if ms is not None and int(ms) != int(spec.master_seed):
            found.append(("--master-seed", str(int(ms)), str(spec.master_seed)))
        elif ms is None and rec.seed is not None and str(rec.seed) != str(task_seed(spec.master_seed, t)):
            found.append(("seed", str(rec.seed), str(task_seed(spec.master_seed, t))))
        tl_old = None if rec.time_limit is None else float(rec.time_limit)
        tl_new = None if spec.time_limit is None else float(spec.time_limit)
        if tl_old != tl_new:
            found.append(("--time-limit", str(tl_old), str(tl_new)))
        if found:
            n += 1
            for flag, old, new in found:
                diffs.setdefault(f"{flag} recorded {old}, now {new}", set()).add(t.run_id)
    if diffs:
        lines = "; ".join(f"{k} ({len(v)} run(s), e.g. {sorted(v)[0]})" for k, v in sorted(diffs.items()))
        msg = (f"{n} run(s) of this grid are already recorded with another configuration: {lines}. Resume with the "
               "recorded configuration, or write the new configuration into another --out folder.")
        raise ResumeConflict(msg)


def record_folder(out_dir: str | os.PathLike[str]) -> Path:
    """``out_dir`` as a sweep's record folder, or a clear error before anything is written.

    A sweep writes only inside its folder. A name ending in ``.mcap`` is refused rather than
    taken as a file: a lone ``.mcap`` file would get its ``metadata.yaml`` in the folder around
    it, which may be the user's own (``-o results.mcap`` in a project folder replaced its
    ``metadata.yaml``). So are a path that exists and is not a folder, and a folder whose
    ``metadata.yaml`` is not a rosbag2 index (:func:`uavcore.records.check_bag_folder`).

    Raises:
        InvalidOptionError: ``out_dir`` ends in ``.mcap``, is an existing file, or holds a foreign
            ``metadata.yaml``.
    """
    out = Path(out_dir)
    if out.suffix.lower() == ".mcap":
        msg = (f"--out {str(out_dir)!r} names a record file, but a sweep writes a record folder (a rosbag2 bag "
               f"directory of .mcap files and their metadata.yaml): use a folder, e.g. -o {str(out.with_suffix(''))!r}")
        raise InvalidOptionError(msg)
    if out.exists() and not out.is_dir():
        msg = f"--out {str(out_dir)!r} exists and is not a folder: a sweep writes a record folder"
        raise InvalidOptionError(msg)
    try:
        check_bag_folder(out)  # a metadata.yaml of the user's own in the folder is never replaced
    except FileExistsError as exc:
        raise InvalidOptionError(f"--out: {exc}") from None
    return out


@dataclass
class SweepPlan:
    """What a sweep would run in its folder, and an estimate of the time (:func:`plan_sweep`).

    Attributes:
        total: runs in the grid; recorded: of those, already recorded (a resumed sweep skips them);
        failed: recorded as failed (run again only with ``retry_failed``); todo: the runs to do.
        superseded, other_problem: runs to do that are recorded by an older revision of their
            optimizer's code, or on another problem (see :class:`SweepSummary`).
        mean_wall: ``(method label, DV, B) -> (mean wall seconds, runs)`` over the folder's complete
            runs of the current code (any instance), by the runs' identity labels.
        out_dir: the folder.
        names: the sweep's methods in its order, ``(identity label, name in tables)``
            (``EBOwithCMAR[faithful_bugs=true,...]`` is ``EBOwithCMAR`` as the study ran it).
    """

    total: int
    recorded: int
    failed: int
    todo: list[SweepTask]
    superseded: int
    other_problem: int
    mean_wall: dict[tuple[str, int, int], tuple[float, int]]
    out_dir: Path
    names: list[tuple[str, str]] = field(default_factory=list)

    def estimate(self, task: SweepTask) -> tuple[float | None, bool]:
        """Estimated wall seconds of ``task`` and whether it comes from its own method's runs (of its
        DV and B); else from the same optimizer's other methods' runs of that DV and B (``False``);
        ``(None, False)``: neither is recorded."""
        key = (task.method or task.optimizer, task.n_waypoints, task.base_budget)
        m = self.mean_wall.get(key)
        if m is not None:
            return m[0], True
        total = count = 0.0
        for (label, dv, b), (mean, k) in self.mean_wall.items():
            if (dv, b) == key[1:] and label.partition("[")[0] == task.optimizer:
                total += mean * k
                count += k
        return (total / count if count else None), False

    def rows(self) -> list[tuple[str, int, int, float, int, int]]:
        """Per method with runs to do, in the sweep's order: ``(name in tables, runs to do, runs of it
        recorded in the folder, estimated worker seconds of the runs to do, runs estimated from the
        same optimizer's other methods, runs without an estimate)``."""
        acc: dict[str, list[float]] = {}
        for t in self.todo:
            r = acc.setdefault(t.method or t.optimizer, [0, 0.0, 0, 0])
            est, own = self.estimate(t)
            r[0] += 1
            if est is None:
                r[3] += 1
            else:
                r[1] += est
                r[2] += 0 if own else 1
        counts: dict[str, int] = {}
        for (label, _, _), (_, k) in self.mean_wall.items():
            counts[label] = counts.get(label, 0) + k
        order = self.names or [(k, k) for k in acc]
        return [(name, int(acc[k][0]), counts.get(k, 0), float(acc[k][1]), int(acc[k][2]), int(acc[k][3]))
                for k, name in order if k in acc]

    def table(self, workers: int) -> str:
        """The plan as Markdown: a row per method with runs to do, and the time left with ``workers``."""
        def hours(s: float) -> str:
            return f"{s / 3600:.1f}"

        lines = [f"sweep plan: {self.total} run(s) in the grid, {self.recorded} recorded ({self.failed} failed), "
                 f"{len(self.todo)} to run -> {self.out_dir}"]
        if self.superseded or self.other_problem:
            lines.append(f"  of those to run, {self.superseded} are recorded by older optimizer revisions and "
                         f"{self.other_problem} on another problem (run again)")
        if not self.todo:
            lines.append("nothing to run: the grid is complete")
            return "\n".join(lines)
        lines += ["", "| method | to run | recorded in the folder | worker-hours left |", "|---|---:|---:|---:|"]
        secs = 0.0
        borrowed = unknown = 0
        for label, n, rec, s, other, unk in self.rows():
            secs += s
            borrowed += other
            unknown += unk
            left = hours(s) + ("*" if other else "") + (f" + {unk} run(s) without an estimate" if unk else "")
            lines.append(f"| {label} | {n} | {rec} | {left} |")
        lines += ["", f"about {hours(secs)} worker-hours left: {hours(secs / max(workers, 1))} h with {workers} "
                      "worker(s), from the mean run time of this folder's records per method, DV and B (they carry "
                      "the load of the machine that made them)"
                      + (f"; * {borrowed} run(s) estimated from the same optimizer's other methods" if borrowed else "")
                      + (f"; {unknown} run(s) have no recorded run of their optimizer, DV and B to estimate from"
                         if unknown else "")]
        return "\n".join(lines)


def plan_sweep(spec: SweepSpec, out_dir: str | os.PathLike[str], *, retry_failed: bool = False) -> SweepPlan:
    """What :func:`run_sweep` would run in ``out_dir``, without running or writing anything (a
    truncated file of a killed session is read as it is, not sealed).

    Raises:
        InvalidOptionError: ``out_dir`` is not a record folder (:func:`record_folder`).
        ResumeConflict: recorded runs of the grid have another master seed or time limit (the sweep
            would refuse to run).
    """
    from uavcore.study.method import study_label

    out = record_folder(out_dir)
    tasks = spec.tasks()
    other: list[str] = []
    recorded = _recorded(out, include_failed=True, instances=spec.instances, other_problem=other)
    check_resume(spec, recorded, tasks)
    done = {k for k, r in recorded.items() if r.ok or not retry_failed}  # a failed record counts unless retried
    todo = [t for t in tasks if t.run_id not in done]
    ids = {t.run_id for t in tasks}
    walls: dict[tuple[str, int, int], list[float]] = {}
    for rid, r in recorded.items():
        head = rid.partition("|")[0]
        if not r.ok or "@rev" in head or r.time_limit is not None or r.base_budget is None:
            continue
        walls.setdefault((head, int(r.n_waypoints), int(r.base_budget)), []).append(float(r.wall_time))
    todo_ids = {t.run_id for t in todo}
    return SweepPlan(total=len(tasks), recorded=sum(1 for k in ids if k in recorded),
                     failed=sum(1 for k in ids if k in recorded and not recorded[k].ok),
                     todo=todo, superseded=_superseded_in(recorded, todo_ids),
                     other_problem=len(todo_ids & set(other)),
                     mean_wall={k: (sum(v) / len(v), len(v)) for k, v in walls.items()}, out_dir=out,
                     names=[(k, study_label(o, opts)) for k, o, opts in spec.methods()])


def run_sweep(spec: SweepSpec, out_dir: str | os.PathLike[str], *, workers: int | None = None,
              backend: str = "process", scheduler: str | None = None, progress: bool = True,
              retry_failed: bool = False, on_record: Callable[[RunRecord], None] | None = None,
              connect_timeout: float = 5.0, worker_wait: float = 60.0) -> SweepSummary:
    """Run (or resume) a sweep, recording every run under ``out_dir``.

    Args:
        spec: the grid.
        out_dir: the record folder (created; earlier sessions' files are kept and honoured). The
            sweep writes only inside it (its ``.mcap`` files and its ``metadata.yaml``); a name
            ending in ``.mcap`` or an existing file is refused (:func:`record_folder`).
        workers: processes (default: ``os.cpu_count()``); for Dask, the LocalCluster's workers.
        backend: ``"process"`` (local ``ProcessPoolExecutor``), ``"dask"`` (a Dask
            ``LocalCluster``, or ``scheduler``), or ``"serial"`` (this process, for debugging).
        scheduler: address of a running Dask scheduler (implies ``backend="dask"``).
        progress: show a tqdm bar (runs done / total, ETA).
        retry_failed: also re-run runs recorded as failed.
        on_record: called in the driver with each new record after it is written.
        connect_timeout: seconds to wait for the Dask scheduler before :class:`DaskUnreachable`.
        worker_wait: seconds after which a warning is printed while no Dask worker has joined.

    Returns:
        a :class:`SweepSummary`.

    Raises:
        InvalidOptionError: ``out_dir`` names a file, not a folder.
        ResumeConflict: recorded runs of the grid have another master seed or time limit.
        DaskUnreachable: the scheduler did not answer within ``connect_timeout``.
    """
    if scheduler:
        backend = "dask"
    if backend not in ("process", "dask", "serial"):
        msg = f"backend must be 'process', 'dask' or 'serial', got {backend!r}"
        raise InvalidOptionError(msg)
    if workers is not None and workers < 1:
        msg = f"workers must be >= 1, got {workers}"
        raise InvalidOptionError(msg)
    out = record_folder(out_dir)
    if backend == "dask":
        dask_module()  # fail before touching the output folder when Dask is missing
    from uavcore.study.admission import stopped_early

    t0 = time.perf_counter()
    sealed = seal_truncated(out, min_age=0.0)  # files of a killed session become complete (readable by rosbag2)
    plan = plan_sweep(spec, out, retry_failed=retry_failed)  # what to run; refuses another configuration
    todo = plan.todo
    summary = SweepSummary(total=plan.total, skipped=plan.total - len(todo), ran=0, failed=0, wall_time=0.0,
                           out_dir=out, file=None, evaluations=0, sealed=len(sealed), superseded=plan.superseded,
                           other_problem=plan.other_problem)
    if not todo:
        summary.wall_time = time.perf_counter() - t0
        return summary
    meta = {"producer": "uavcore.bench.sweep", "master_seed": str(spec.master_seed),
            "optimizers": ",".join(spec.optimizers), "methods": ",".join(k for k, _, _ in spec.methods()),
            "dims": ",".join(map(str, spec.dims)),
            "base_budgets": ",".join(map(str, spec.base_budgets)), "seeds": str(spec.seeds)}
    args = [(t, spec.master_seed, spec.time_limit, spec.options_of(t)) for t in todo]
    client = None
    if backend == "dask":  # connect (or start the local cluster) before any file is written
        client = dask_client(workers, scheduler, connect_timeout)
    bar = progress_bar(summary.total, summary.skipped, progress)
    writer: RecordWriter | None = None

    def record(rec: RunRecord) -> None:
        nonlocal writer
        if writer is None:  # the file appears with the first finished run: no empty files
            writer = RecordWriter(out, metadata=meta)
            summary.file = writer.path
        writer.write_run(rec)
        summary.ran += 1
        summary.failed += 0 if rec.ok else 1
        summary.evaluations += rec.nfev
        summary.stopped_early += stopped_early(rec)
        bar.update(1)
        if not rec.ok:
            bar.write(f"run {rec.run_id} failed: {rec.error}")
        if on_record is not None:
            on_record(rec)

    try:
        run_tasks(args, record, backend=backend, workers=workers, client=client, scheduler=scheduler,
                  worker_wait=worker_wait, warn=bar.write)
    finally:
        if writer is not None:
            writer.close()
        bar.close()
        summary.wall_time = time.perf_counter() - t0
    return summary
