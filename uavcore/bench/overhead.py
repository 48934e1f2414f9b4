"""Optimizer overhead: wall time of a run divided by the time spent inside the cost function.

For each registered optimizer, :func:`bench_overhead` runs it on one suite instance
(default: DV 10, budget ``3 * 10 * 1000 = 30 000``, population 100 for the optimizers that
take a ``pop_size`` option) and reports the wall time, the time inside the cost
(:attr:`uavcore.OptimizeResult.kernel_time`) and their ratio. A ratio of 1.0 means the
algorithm itself costs nothing next to the cost evaluations; the target of docs/requirements.md for the
population-based optimizers (those that evaluate whole batches) is <= 1.5, and <= 2.0 for
every optimizer.

BIRMIN and EBOwithCMAR run their local searches compiled by default
(``ls_backend="compiled"``); for them the scipy path (``ls_backend="scipy"``, the
reference) is timed too, in the same run, and shown beside it. The compiled local search
counts as kernel time as a whole (cost plus its own arithmetic, like NM below).

For the per-point optimizers that run compiled on the cost kernel (NM, exact SPSO) the
"kernel" time is the time of the whole compiled loop (cost plus the algorithm's own
arithmetic), so their ratio measures only the Python orchestration around it.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from uavcore.model.problem import Problem
from uavcore.optim.registry import OPTIMIZERS, make_optimizer
from uavcore.study.protocol import study_budget
from uavcore.suite import load_instance

__all__ = ["TARGET_ALL", "TARGET_BATCHABLE", "TARGET_SWEEP", "bench_overhead", "bench_sweep_rate", "format_overhead",
           "format_sweep_rate"]

TARGET_ALL = 2.0
"""Target ratio wall / kernel for every optimizer (DV 10, B = 1e3, pop 100, one thread)."""
TARGET_BATCHABLE = 1.5
"""Target ratio for the optimizers that evaluate whole populations as batches."""
TARGET_SWEEP = 0.70
"""Target of a sweep worker: evaluations/s of the study's twelve over the serial kernel's rate."""


def bench_overhead(names: Sequence[str] | None = None, *, instance: int | str = 0, waypoints: int = 10,
                   budget_base: int = 1000, pop_size: int = 100, seed: int = 1, repeats: int = 1,
                   warmup: bool = True, parallel: bool = True,
                   scipy_path: bool = True) -> list[dict[str, Any]]:
    """Measure wall / kernel time for each optimizer.

    Args:
        names: registry names (default: all registered optimizers).
        instance: suite instance (id or index).
        waypoints: DV; the dimension is ``3 * waypoints``.
        budget_base: B; the budget is ``3 * waypoints * B``.
        pop_size: population for optimizers that have a ``pop_size`` option.
        seed: seed of every run.
        repeats: runs per optimizer; the fastest (by wall time) is reported.
        warmup: first do a short run of each optimizer (Numba compilation, caches).
        parallel: evaluate batches on all Numba threads (the ``Problem`` default).
        scipy_path: for optimizers with an ``ls_backend`` option, also time the scipy path.

    Returns:
        One dict per optimizer: ``name, family, batchable, options, budget, nfev, wall_s,
        kernel_s, overhead_s, ratio, f``; with the scipy path also ``scipy_wall_s,
        scipy_kernel_s, scipy_ratio, scipy_f, scipy_nfev``.
    """
    if repeats < 1:
        msg = f"repeats must be >= 1, got {repeats}"
        raise ValueError(msg)
    names = list(OPTIMIZERS) if names is None else [OPTIMIZERS[n].name for n in names]
    prob = Problem(load_instance(instance), waypoints, parallel=parallel)
    budget = study_budget(waypoints, budget_base)
    rows: list[dict[str, Any]] = []
    for name in names:
        info = OPTIMIZERS[name]
        opts = {"pop_size": pop_size} if "pop_size" in info.cls.option_names() else {}
        opt = make_optimizer(name, **opts)
        wall, res = _time_runs(opt, prob, budget, seed, repeats, warmup, pop_size)
        row = {
            "name": name, "family": info.family, "batchable": info.batchable, "options": opt.options(),
            "budget": budget, "nfev": res.nfev, "wall_s": wall, "kernel_s": res.kernel_time,
            "overhead_s": wall - res.kernel_time,
            "ratio": wall / res.kernel_time if res.kernel_time > 0 else float("inf"), "f": res.f,
        }
        if scipy_path and "ls_backend" in info.cls.option_names():
            opt_s = make_optimizer(name, **opts, ls_backend="scipy")
            wall_s, res_s = _time_runs(opt_s, prob, budget, seed, repeats, warmup, pop_size)
            row.update({"scipy_wall_s": wall_s, "scipy_kernel_s": res_s.kernel_time, "scipy_nfev": res_s.nfev,
                        "scipy_ratio": wall_s / res_s.kernel_time if res_s.kernel_time > 0 else float("inf"),
                        "scipy_f": res_s.f})
        rows.append(row)
    return rows


def _time_runs(opt: Any, prob: Problem, budget: int, seed: int, repeats: int, warmup: bool,
               pop_size: int) -> tuple[float, Any]:
    """The fastest of ``repeats`` timed runs (after an optional short warm-up run)."""
    if warmup:
        opt.minimize(prob, min(budget, 2 * max(pop_size, 18 * prob.dim) + 7), seed)
    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = opt.minimize(prob, budget, seed)
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, res)
    assert best is not None
    return best


def format_overhead(rows: Sequence[dict[str, Any]]) -> str:
    """A plain-text table of :func:`bench_overhead` rows."""
    head = f"{'optimizer':<16}{'family':<20}{'batch':>6}{'nfev':>8}{'wall s':>9}{'kernel s':>10}{'ratio':>8}  best f"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['name']:<16}{r['family']:<20}{'yes' if r['batchable'] else 'no':>6}{r['nfev']:>8}"
                     f"{r['wall_s']:>9.3f}{r['kernel_s']:>10.3f}{r['ratio']:>8.2f}  {r['f']:.6g}")
    for r in rows:
        if "scipy_ratio" in r:
            lines.append(f"{r['name'] + ' [scipy LS]':<36}{'':>6}{r['scipy_nfev']:>8}{r['scipy_wall_s']:>9.3f}"
                         f"{r['scipy_kernel_s']:>10.3f}{r['scipy_ratio']:>8.2f}  {r['scipy_f']:.6g}"
                         f"   (compiled LS: {r['scipy_wall_s'] / r['wall_s']:.1f}x faster)")
    ratios = [r["ratio"] for r in rows if r["batchable"] and np.isfinite(r["ratio"])]
    if ratios:
        lines.append(f"batchable optimizers: median ratio {np.median(ratios):.2f}, max {max(ratios):.2f} "
                     f"(target <= {TARGET_BATCHABLE})")
    if rows:
        worst = max(rows, key=lambda r: r["ratio"])
        n_ok = sum(r["ratio"] <= TARGET_ALL for r in rows)
        lines.append(f"all optimizers: {n_ok}/{len(rows)} at ratio <= {TARGET_ALL}; max {worst['ratio']:.2f} "
                     f"({worst['name']})")
    return "\n".join(lines)


def bench_sweep_rate(instances: Sequence[int] = (1, 2, 29, 30), *, waypoints: int = 10, budget_base: int = 1000,
                     batch: int = 100, min_time: float = 0.5) -> dict[str, Any]:
    """What one sweep worker achieves: the study's twelve on ``instances`` (one run each, master
    seed 0), through the sweep's own task function (problem, run, run record) in this process,
    against the serial kernel's rate on ``batch``-row batches measured in the same process.

    Every optimizer runs once first, on the first instance at the same budget (every compiled
    kernel, local searches included, is loaded from Numba's cache, as in a worker that has
    done a few tasks); the timed pass is the steady state. The kernel's rate is the mean of
    two measurements, just before and just after the timed pass.

    Returns:
        ``runs, evaluations, wall_s, evals_per_s, kernel_evals_per_s, ratio`` (evals_per_s /
        kernel_evals_per_s), ``kernel_evals_per_s_before`` / ``_after``, ``target``
        (:data:`TARGET_SWEEP`), ``kernel_share`` (the runs' own kernel time over the wall time)
        and ``per_optimizer`` (``wall_s, kernel_s, evaluations, share, kernel_share`` each).
    """
    from uavcore.bench.task import SweepTask, run_task
    from uavcore.optim.registry import study_optimizers

    names = study_optimizers()
    for name in names:  # warm-up: compiled kernels loaded, instances cached in the worker
        run_task(SweepTask(name, int(instances[0]), waypoints, budget_base, 0, ""), 0)
    tasks = [SweepTask(name, int(i), waypoints, budget_base, 0, "") for name in names for i in instances]
    # the serial kernel's rate is measured just before and just after the timed pass (a load
    # that changes during the pass shows as a gap between the two), half the time each
    before = _kernel_rate(instances, waypoints, batch, min_time / 2)
    t0 = time.perf_counter()
    records, walls = [], []
    for t in tasks:
        t1 = time.perf_counter()
        records.append(run_task(t, 0))
        walls.append(time.perf_counter() - t1)
    wall = time.perf_counter() - t0
    after = _kernel_rate(instances, waypoints, batch, min_time / 2)
    failed = [r for r in records if r.status != "ok"]
    if failed:
        msg = f"{len(failed)} sweep run(s) failed: {failed[0].error}"
        raise RuntimeError(msg)
    evals = sum(t.budget for t in tasks)
    kernel_rate = 0.5 * (before + after)
    rate = evals / wall
    # where the worker's time goes: each optimizer's share of the wall time, and the part of
    # its time inside the cost (the runs' own kernel time, on the points they evaluated: those
    # cost ~10-20 % more than the random rows of the reference rate)
    per: dict[str, dict[str, float]] = {}
    for t, w, rec in zip(tasks, walls, records):
        d = per.setdefault(t.optimizer, {"wall_s": 0.0, "kernel_s": 0.0, "evaluations": 0})
        d["wall_s"] += w
        d["kernel_s"] += float(rec.kernel_time)
        d["evaluations"] += t.budget
    for d in per.values():
        d["share"] = d["wall_s"] / wall
        d["kernel_share"] = d["kernel_s"] / d["wall_s"]
    kernel_share = sum(d["kernel_s"] for d in per.values()) / wall
    return {"runs": len(tasks), "evaluations": evals, "wall_s": wall, "evals_per_s": rate,
            "kernel_evals_per_s": kernel_rate, "kernel_evals_per_s_before": before,
            "kernel_evals_per_s_after": after, "ratio": rate / kernel_rate, "target": TARGET_SWEEP,
            "kernel_share": kernel_share,
            "instances": [int(i) for i in instances], "waypoints": waypoints, "budget_base": budget_base,
            "per_optimizer": per}


def _kernel_rate(instances: Sequence[int], waypoints: int, batch: int, seconds: float) -> float:
    """Evaluations/s of the serial kernel on ``batch``-row batches, each instance with an equal
    share of the evaluations (as in the sweep): evaluations / the sum of the per-instance
    times for equal numbers of rows."""
    seconds_per_eval = []
    for i in instances:
        prob = Problem(load_instance(int(i)), waypoints, parallel=False)
        X = prob.random(batch, np.random.default_rng(0))
        prob.evaluate(X)
        n, t1 = 0, time.perf_counter()
        while time.perf_counter() - t1 < seconds / len(instances):
            prob.evaluate(X)
            n += batch
        seconds_per_eval.append((time.perf_counter() - t1) / n)
    return 1.0 / float(np.mean(seconds_per_eval))


def format_sweep_rate(row: dict[str, Any]) -> str:
    """One paragraph for :func:`bench_sweep_rate`: the verdict, the time inside the cost, then
    each optimizer's share of the worker's time and the part of it inside the cost."""
    verdict = "met" if row["ratio"] >= row["target"] else "NOT met"
    per = sorted(row["per_optimizer"].items(), key=lambda kv: -kv[1]["share"])
    detail = ", ".join(f"{name} {100 * d['share']:.0f} % ({100 * d['kernel_share']:.0f} % in the cost)"
                       for name, d in per)
    spread = (f" (kernel measured before / after the pass: {row['kernel_evals_per_s_before']:,.0f} / "
              f"{row['kernel_evals_per_s_after']:,.0f})")
    return (f"Sweep worker, the study's twelve on instances {', '.join(map(str, row['instances']))}, DV "
            f"{row['waypoints']}, B = {row['budget_base']} ({row['runs']} runs, {row['evaluations']:,} evaluations, "
            f"records included): {row['evals_per_s']:,.0f} evals/s = {100 * row['ratio']:.0f} % of the serial "
            f"kernel's {row['kernel_evals_per_s']:,.0f} evals/s on batches of 100 (target >= "
            f"{100 * row['target']:.0f} %: {verdict}){spread}"
            f"\n  time inside the cost (the runs' own kernel time; NM's and exact SPSO's whole compiled "
            f"loops count): {100 * row['kernel_share']:.0f} % of the worker's wall time"
            f"\n  share of the worker's time by optimizer: {detail}")
