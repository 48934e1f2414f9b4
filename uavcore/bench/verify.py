"""Re-run recorded sweep runs with this code and compare them with their records.

A sweep run is a pure function of its key, its master seed and the code: :func:`verify_records`
rebuilds each selected record's task (optimizer, instance, DV, B, repeat, non-default options,
master seed), runs it as the sweep does (:func:`uavcore.bench.sweep.run_task`, one thread per
worker process) and compares the new run with the record **bit for bit**: best cost, breakdown,
evaluations, evaluations at the best, the convergence history and the best point.

A record of another optimizer revision than the registered one
(:func:`uavcore.records.key.is_superseded`) is expected to differ: it is checked and reported
apart ("changed by a revision"), and only differences of current-revision records count as
failures. Records that cannot be re-run are listed with the reason (node requests, failed runs,
time-limited runs, instances outside the suite, records without the master seed).
"""

from __future__ import annotations

import json
import math
import os
import random
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.records.record import RunRecord

__all__ = ["Check", "CheckCSV", "VerifyReport", "plan_checks", "verify_records"]

# what a check found
SAME, DIFFERS, CHANGED_BY_REVISION, SAME_ACROSS_REVISION = "same", "differs", "changed by a revision", \
    "same (other revision)"


@dataclass
class Check:
    """One recorded run, re-run and compared.

    Attributes:
        run_id: the record's run id; method: its method label (``@rev<k>`` for older code).
        file: the record's file; outcome: ``"same"``, ``"differs"``, ``"changed by a revision"``
            or ``"same (other revision)"``.
        what: the fields that differ (``f``, ``nfev``, ``history``, ``x``, ...), empty when same.
        f_recorded, f_now, nfev_recorded, nfev_now, collisions_recorded, collisions_now: the values.
        wall_time: seconds of the re-run.
    """

    run_id: str
    method: str
    file: str
    outcome: str
    what: list[str]
    f_recorded: float
    f_now: float
    nfev_recorded: int
    nfev_now: int
    collisions_recorded: int | None
    collisions_now: int | None
    wall_time: float

    @property
    def rel_diff(self) -> float:
        """``(f_now - f_recorded) / |f_recorded|`` (0 when both are equal, nan when undefined)."""
        if self.f_now == self.f_recorded:
            return 0.0
        if not (math.isfinite(self.f_now) and math.isfinite(self.f_recorded)) or self.f_recorded == 0:
            return math.nan
        return (self.f_now - self.f_recorded) / abs(self.f_recorded)


@dataclass
class VerifyReport:
    """What :func:`verify_records` found.

    Attributes:
        checks: one per re-run record.
        skipped: ``reason -> count`` of the records that were not re-run.
        versions: ``package -> (recorded, now)`` for packages whose recorded version differs from
            this environment's in any checked record (a different numpy or Numba can change bits).
    """

    checks: list[Check] = field(default_factory=list)
    skipped: dict[str, int] = field(default_factory=dict)
    versions: dict[str, tuple[str, str]] = field(default_factory=dict)

    @property
    def failures(self) -> list[Check]:
        """Current-revision records whose re-run differs."""
        return [c for c in self.checks if c.outcome == DIFFERS]

    @property
    def ok(self) -> bool:
        """True when every current-revision record re-ran to the same result."""
        return not self.failures

    def by_method(self) -> dict[str, dict[str, int]]:
        """``method -> outcome -> count``."""
        out: dict[str, dict[str, int]] = {}
        for c in self.checks:
            d = out.setdefault(c.method, {})
            d[c.outcome] = d.get(c.outcome, 0) + 1
        return dict(sorted(out.items()))

    def to_markdown(self, max_listed: int = 40) -> str:
        """A table per method, the differing runs (at most ``max_listed``) and what was skipped."""
        outcomes = (SAME, DIFFERS, SAME_ACROSS_REVISION, CHANGED_BY_REVISION)
        lines = ["| Method | re-run | " + " | ".join(outcomes) + " |", "|---|---:|" + "---:|" * len(outcomes)]
        for m, d in self.by_method().items():
            lines.append(f"| {m} | {sum(d.values())} | " + " | ".join(str(d.get(o, 0)) for o in outcomes) + " |")
        diff = [c for c in self.checks if c.outcome in (DIFFERS, CHANGED_BY_REVISION)]
        if diff:
            lines += ["", "| Run | outcome | fields | f recorded | f now | relative | nfev | collisions |",
                      "|---|---|---|---:|---:|---:|---|---|"]
            for c in sorted(diff, key=lambda c: (c.outcome, c.run_id))[:max_listed]:
                lines.append(f"| {c.run_id} | {c.outcome} | {', '.join(c.what)} | {c.f_recorded:.10g} | "
                             f"{c.f_now:.10g} | {c.rel_diff:+.3g} | {c.nfev_recorded} -> {c.nfev_now} | "
                             f"{c.collisions_recorded} -> {c.collisions_now} |")
            if len(diff) > max_listed:
                lines.append(f"| ... {len(diff) - max_listed} more (see the CSV) | | | | | | | |")
        if self.skipped:
            lines += ["", "Not re-run: " + "; ".join(f"{n} {why}" for why, n in sorted(self.skipped.items())) + "."]
        if self.versions:
            lines += ["", "Package versions differ from the records' (results may differ for that reason): "
                      + "; ".join(f"{p} {old} -> {new}" for p, (old, new) in sorted(self.versions.items())) + "."]
        return "\n".join(lines)

    def write_csv(self, path: str | os.PathLike[str]) -> Path:
        """One row per check (:class:`CheckCSV`)."""
        with CheckCSV(path) as out:
            for c in self.checks:
                out(c)
        return out.path


class CheckCSV:
    """A CSV file that gets one row per :class:`Check` as it is made, flushed at once, so a verify
    that is stopped part-way keeps what it checked. Use as a context manager; call it with a check.
    """

    HEADER = ("run_id", "method", "outcome", "fields", "f_recorded", "f_now", "rel_diff", "nfev_recorded",
              "nfev_now", "collisions_recorded", "collisions_now", "wall_time", "file")

    def __init__(self, path: str | os.PathLike[str], *, append: bool = False) -> None:
        self.path = Path(path)
        self.append = append

    def __enter__(self) -> CheckCSV:
        import csv

        self.path.parent.mkdir(parents=True, exist_ok=True)
        cont = self.append and self.path.exists() and self.path.stat().st_size > 0
        if cont:
            with self.path.open("rb+") as fh:  # a row cut short by a kill: drop it
                data = fh.read()
                if not data.endswith(b"\n"):
                    fh.truncate(data.rfind(b"\n") + 1)
        self._fh = self.path.open("a" if cont else "w", newline="")
        self._w = csv.writer(self._fh)
        if not cont:
            self._w.writerow(self.HEADER)
        self._fh.flush()
        return self

    @staticmethod
    def read(path: str | os.PathLike[str]) -> list[Check]:
        """The checks in a CSV written by this class (none when the file does not exist)."""
        import csv

        p = Path(path)
        if not p.exists():
            return []
        out = []
        with p.open(newline="") as fh:
            for row in csv.DictReader(fh):
                if any(row.get(k) is None for k in CheckCSV.HEADER):
                    continue  # a row cut short by a kill: its run is checked again
                coll = [None if row[k] in ("", "None") else int(row[k])
                        for k in ("collisions_recorded", "collisions_now")]
                out.append(Check(run_id=row["run_id"], method=row["method"], file=row["file"], outcome=row["outcome"],
                                 what=row["fields"].split(), f_recorded=float(row["f_recorded"]),
                                 f_now=float(row["f_now"]), nfev_recorded=int(row["nfev_recorded"]),
                                 nfev_now=int(row["nfev_now"]), collisions_recorded=coll[0],
                                 collisions_now=coll[1], wall_time=float(row["wall_time"])))
        return out

    def __call__(self, c: Check) -> None:
        self._w.writerow([c.run_id, c.method, c.outcome, " ".join(c.what), repr(c.f_recorded), repr(c.f_now),
                          repr(c.rel_diff), c.nfev_recorded, c.nfev_now, c.collisions_recorded, c.collisions_now,
                          f"{c.wall_time:.3f}", c.file])
        self._fh.flush()

    def __exit__(self, *exc: object) -> None:
        self._fh.close()


def _task_of(r: RunRecord) -> tuple[Any, int, dict[str, Any] | None] | str:
    """``(SweepTask, master_seed, options)`` of a record, or why it cannot be re-run."""
    from uavcore.bench.task import SweepTask, task_seed
    from uavcore.errors import InvalidInstanceError
    from uavcore.records.key import method_label, non_default_options
    from uavcore.suite import parse_instance_ref

    if r.source != "sweep":
        return f"{r.source} record(s) (not sweep runs)"
    if not r.ok:
        return "failed run(s)"
    if r.time_limit is not None:
        return "time-limited run(s) (a wall-time cap is not reproducible)"
    cfg = r.config or {}
    if cfg.get("master_seed") is None or cfg.get("repeat") is None or r.base_budget is None:
        return "record(s) without the master seed, repeat or base budget"
    try:
        idx = parse_instance_ref(r.instance_id)
    except InvalidInstanceError:
        return "run(s) on instances outside the suite"
    try:
        nd = {k: json.loads(v) for k, v in non_default_options(r.optimizer, r.options).items()}
        label = method_label(r.optimizer, r.options)
    except Exception:
        return "run(s) of optimizers this code does not have"
    if cfg.get("seed_route"):
        nd["seed_route"] = True
    task = SweepTask(r.optimizer, idx, int(r.n_waypoints), int(r.base_budget), int(cfg["repeat"]), label)
    if task.budget != int(r.budget):
        return "record(s) whose budget is not 3 * DV * B"
    ms = int(cfg["master_seed"])
    if r.seed is not None and str(r.seed) != str(task_seed(ms, task)):
        return "record(s) whose seed is not the sweep's seed of their key"
    return task, ms, (nd or None)


def plan_checks(runs: Iterable[RunRecord], *, optimizers: Sequence[str] | None = None,
                dims: Sequence[int] | None = None, instances: Sequence[int] | None = None,
                sample: int | None = None, seed: int = 0) -> tuple[list[tuple[RunRecord, tuple[Any, ...]]],
                                                                   dict[str, int]]:
    """The records to re-run (with their tasks) and ``reason -> count`` of those that cannot be.

    ``optimizers`` (registry names), ``dims`` and ``instances`` (suite indices) filter; ``sample``
    keeps that many of the re-runnable records, drawn with ``seed`` (the same draw every time).
    """
    from uavcore.optim import OPTIMIZERS
    from uavcore.suite import parse_instance_ref

    names = None if optimizers is None else {OPTIMIZERS[o].name for o in optimizers}
    dv = None if dims is None else {int(d) for d in dims}
    inst = None if instances is None else {int(i) for i in instances}
    todo: list[tuple[RunRecord, tuple[Any, ...]]] = []
    skipped: dict[str, int] = {}
    seen: set[tuple[Any, ...]] = set()
    for r in runs:
        if names is not None and r.optimizer not in names:
            continue
        if dv is not None and int(r.n_waypoints) not in dv:
            continue
        if inst is not None:
            try:
                if parse_instance_ref(r.instance_id) not in inst:
                    continue
            except Exception:
                continue
        key = (str(r.run_id), r.created_ns, r.source, r.status, str(r.seed), r.time_limit, repr(r.f), r.nfev)
        if key in seen:  # the same record read twice (a folder and a file in it)
            continue
        seen.add(key)
        t = _task_of(r)
        if isinstance(t, str):
            skipped[t] = skipped.get(t, 0) + 1
        else:
            todo.append((r, t))
    if sample is not None and sample < len(todo):
        todo = random.Random(seed).sample(todo, int(sample))
    return todo, skipped


def _compare(old: RunRecord, new: RunRecord) -> list[str]:
    what = []
    if not new.ok:
        return [f"failed now: {new.error}"]
    if not (old.f == new.f or (math.isnan(old.f) and math.isnan(new.f))):
        what.append("f")
    if (old.breakdown is None) != (new.breakdown is None) or (
            old.breakdown is not None and not np.array_equal(old.breakdown, new.breakdown, equal_nan=True)):
        what.append("breakdown")
    for name in ("nfev", "evals_at_best", "collisions"):
        if getattr(old, name) != getattr(new, name):
            what.append(name)
    for name in ("history", "x"):
        a, b = np.asarray(getattr(old, name)), np.asarray(getattr(new, name))
        if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
            what.append(name)
    return what


def verify_records(paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]], *,
                   optimizers: Sequence[str] | None = None, dims: Sequence[int] | None = None,
                   instances: Sequence[int] | None = None, sample: int | None = None, seed: int = 0,
                   workers: int | None = None, progress: bool = True,
                   on_check: Callable[[Check], None] | None = None,
                   done: Sequence[Check] = (), backend: str | None = None, scheduler: str | None = None,
                   connect_timeout: float = 5.0) -> VerifyReport:
    """Re-run the selected sweep records under ``paths`` and compare them with their records.

    Args:
        paths: record files or folders.
        optimizers, dims, instances, sample, seed: the selection (:func:`plan_checks`).
        workers: worker processes (default: all cores).
        backend: ``"process"`` (default), ``"serial"`` (this process) or ``"dask"`` (a Dask ``LocalCluster``
            of ``workers``, or the running ``scheduler``), as for sweeps.
        scheduler: address of a running Dask scheduler (implies ``backend="dask"``).
        connect_timeout: seconds to wait for the scheduler.
        progress: show a progress bar.
        on_check: called with each :class:`Check` as it is made.
        done: checks made before (a resumed verify: :meth:`CheckCSV.read`); their records (same
            run id and file) are not re-run, and they are part of the report.

    Returns:
        a :class:`VerifyReport` (``report.ok`` is False when a current-revision record differs).
    """
    from uavcore.bench.backends import dask_module, progress_bar, run_tasks
    from uavcore.records import read_runs
    from uavcore.records.key import is_superseded, method_label, record_revision
    from uavcore.records.record import package_versions
    from uavcore.study.admission import upgrade

    backend = "dask" if scheduler else (backend or "process")
    if backend not in ("process", "dask", "serial"):
        msg = f"backend must be 'process', 'dask' or 'serial', got {backend!r}"
        raise ValueError(msg)
    if backend == "dask":
        dask_module()  # a clear error naming the extra when Dask is missing
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    runs: list[RunRecord] = []
    for p in paths:  # older record versions upgraded as scoring upgrades them (their collision count)
        runs += [upgrade(r) for r in read_runs(p, errors=[])]
    todo, skipped = plan_checks(runs, optimizers=optimizers, dims=dims, instances=instances, sample=sample,
                                seed=seed)
    report = VerifyReport(skipped=skipped, checks=list(done))
    if done:
        before = {(c.run_id, c.file) for c in done}
        n0 = len(todo)
        todo = [(r, t) for r, t in todo if (str(r.run_id), str(getattr(r, "file", None) or "")) not in before]
        if n0 > len(todo):
            report.skipped["checked before (in the CSV)"] = n0 - len(todo)
    now = package_versions()
    for r, _ in todo:
        for pkg, v in (r.versions or {}).items():
            if pkg in now and v != now[pkg] and pkg != "uavcore":
                report.versions[pkg] = (str(v), now[pkg])
    waiting: dict[tuple[str, int], list[RunRecord]] = {}
    for r, (task, ms, _) in todo:
        waiting.setdefault((task.run_id, ms), []).append(r)
    bar = progress_bar(len(todo), 0, progress)

    def record(new: RunRecord) -> None:
        for old in waiting.pop((new.run_id, int(new.config["master_seed"])), []):
            what = _compare(old, new)
            old_code = is_superseded(old)
            outcome = (CHANGED_BY_REVISION if what else SAME_ACROSS_REVISION) if old_code else \
                (DIFFERS if what else SAME)
            c = Check(run_id=old.run_id, method=method_label(old.optimizer, old.options, record_revision(old)),
                      file=str(getattr(old, "file", None) or ""), outcome=outcome, what=what, f_recorded=old.f,
                      f_now=new.f, nfev_recorded=old.nfev, nfev_now=new.nfev, collisions_recorded=old.collisions,
                      collisions_now=new.collisions, wall_time=new.wall_time)
            report.checks.append(c)
            if on_check is not None:
                on_check(c)
            bar.update(1)

    unique = {(t.run_id, ms): (t, ms, None, o) for _, (t, ms, o) in todo}
    args = list(unique.values())
    try:
        run_tasks(args, record, backend=backend, workers=workers, scheduler=scheduler,
                  connect_timeout=connect_timeout, warn=bar.write)
    finally:
        bar.close()
    return report
