"""Batch-cost throughput (docs/requirements.md: Performance): the kernel against its baselines, measured in one run.

:func:`bench_cost` times, on one suite instance and one batch of random decision vectors:

* the optimised kernel (:mod:`uavcore.model._kernels`): the serial variant on one thread,
  and the ``parallel=True`` variant on 1, 2, ... threads (scaling over cores);
* the straightforward Numba port of the MATLAB code (:mod:`uavcore.bench.naive_numba`),
  both as written in MATLAB (``DistP2S`` on 2-vectors) and with ``DistP2S`` on scalars;
* the plain-Python reference (:mod:`uavcore.model._reference`) on a small batch.

Every implementation is checked against the kernel on the same rows (largest relative
difference), and the speed-ups are ratios of rates measured in the same call. It returns
numbers and prints nothing; :func:`format_cost` makes the table ``uav-bench bench`` prints.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence
from typing import Any

import numba
import numpy as np

from uavcore.model import _kernels as K
from uavcore.model import _reference as R
from uavcore.model.problem import Problem
from uavcore.rng import as_generator
from uavcore.suite import load_instance

__all__ = ["TARGET_EVALS_PER_S", "TARGET_SPEEDUP_VS_NAIVE", "bench_cost", "format_cost"]

TARGET_EVALS_PER_S = 700_000
"""docs/requirements.md: Performance: batch cost, DV = 10, 30 threats, batch 1000, one thread."""

TARGET_SPEEDUP_VS_NAIVE = 5.0
"""Issue "Core": at least 5x the straightforward Numba port."""


def _rate(fn: Callable[[], object], rows: int, min_time: float, repeats: int) -> tuple[float, float]:
    """Best evaluations per second over ``repeats`` timing runs of at least ``min_time`` s each.

    Returns ``(per wall second, per CPU second of this thread)``. The second is robust to a
    loaded machine for single-threaded code (time spent descheduled is not counted); for
    multi-threaded code only the first is meaningful.
    """
    fn()  # warm-up (compilation is done by the caller; this warms caches)
    best_wall = best_cpu = 0.0
    for _ in range(max(1, repeats)):
        calls = 0
        t0 = time.perf_counter()
        c0 = time.thread_time()
        while True:
            fn()
            calls += 1
            dt = time.perf_counter() - t0
            if dt >= min_time:
                break
        dc = time.thread_time() - c0
        best_wall = max(best_wall, calls * rows / dt)
        best_cpu = max(best_cpu, calls * rows / dc if dc > 0 else 0.0)
    return best_wall, best_cpu


def _max_rel(a: np.ndarray, b: np.ndarray) -> float:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    scale = np.maximum(np.abs(a), np.abs(b))
    return float(np.max(np.abs(a - b) / np.where(scale > 0, scale, 1.0))) if a.size else 0.0


def _thread_counts(threads: Sequence[int] | None) -> list[int]:
    top = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        counts = [1]
        while counts[-1] * 2 <= top:
            counts.append(counts[-1] * 2)
        if counts[-1] != top:
            counts.append(top)
        return counts
    bad = [t for t in threads if not (1 <= int(t) <= top)]
    if bad:
        msg = f"thread counts must be in [1, {top}] (NUMBA_NUM_THREADS), got {bad}"
        raise ValueError(msg)
    return sorted({int(t) for t in threads})


def bench_cost(*, instance: int | str = 1, waypoints: int = 10, batch: int = 1000, reference_batch: int = 20,
               naive_batch: int | None = None, threads: Sequence[int] | None = None, min_time: float = 0.3,
               repeats: int = 3, naive: bool = True, seed: int = 0) -> dict[str, Any]:
    """Measure batch-cost throughput of the kernel and its baselines.

    Args:
        instance: suite instance (index or id); the default, 1, has 30 threats.
        waypoints: DV (dimension ``3 * waypoints``).
        batch: rows per kernel call (docs/requirements.md: Performance: 1000).
        reference_batch: rows timed with the plain-Python reference (slow: ~ms per row).
        naive_batch: rows per call of the straightforward Numba ports (default: ``batch``).
        threads: thread counts for the parallel kernel (default 1, 2, 4, ... up to
            ``NUMBA_NUM_THREADS``).
        min_time: seconds of each timing run (repeated calls until reached).
        repeats: timing runs per figure; the best rate is reported.
        naive: also time the straightforward Numba ports.
        seed: seed of the random decision vectors (uniform in the bounds).

    Returns:
        A flat dict: the setup (``instance``, ``n_threats``, ``waypoints``, ``batch``,
        ``cpu_count``, ``machine``), rates in evaluations per second (``kernel_serial``,
        ``kernel_parallel`` as ``{threads: rate}``, ``naive_matlab``, ``naive_scalar``,
        ``reference``), the ratios ``speedup_vs_naive_matlab``, ``speedup_vs_naive_scalar``,
        ``speedup_vs_reference``, ``scaling`` (``{threads: rate / (threads * rate at 1)}``),
        and the largest relative differences to the kernel (``max_rel_diff_*``).

    Raises:
        ValueError: a non-positive size or an invalid thread count.
    """
    for name, v in (("waypoints", waypoints), ("batch", batch), ("reference_batch", reference_batch),
                    ("repeats", repeats)):
        if int(v) < 1:
            msg = f"{name} must be >= 1, got {v}"
            raise ValueError(msg)
    if not min_time > 0:
        msg = f"min_time must be positive, got {min_time}"
        raise ValueError(msg)
    counts = _thread_counts(threads)
    inst = load_instance(instance)
    prob = Problem(inst, waypoints)
    X = prob.random(batch, as_generator(seed))
    args = prob.kernel_args
    H, start, goal, threats, _heights, params = args
    none = np.empty((0, 4))
    out = np.empty(batch)
    res: dict[str, Any] = {
        "instance": inst.id, "n_threats": inst.n_threats, "waypoints": waypoints, "dim": prob.dim,
        "batch": batch, "reference_batch": min(reference_batch, batch), "cpu_count": os.cpu_count(),
        "numba_threads": numba.config.NUMBA_NUM_THREADS, "machine": f"{platform.machine()} {platform.processor()}",
    }

    # the kernel (serial variant, then the parallel one over thread counts)
    K.cost_batch_serial(X, *args, out, none)
    f_kernel = out.copy()
    res["kernel_serial"], res["kernel_serial_cpu"] = _rate(lambda: K.cost_batch_serial(X, *args, out, none),
                                                           batch, min_time, repeats)
    saved = numba.get_num_threads()
    par: dict[int, float] = {}
    try:
        K.cost_batch_parallel(X, *args, out, none)
        res["max_rel_diff_parallel"] = _max_rel(out, f_kernel)
        for t in counts:
            numba.set_num_threads(t)
            par[t] = _rate(lambda: K.cost_batch_parallel(X, *args, out, none), batch, min_time, repeats)[0]
    finally:
        numba.set_num_threads(saved)
    res["kernel_parallel"] = par
    res["scaling"] = {t: r / (t * par[1]) for t, r in par.items()} if 1 in par else {}

    # the plain-Python reference
    nref = res["reference_batch"]
    Xr = X[:nref]
    f_ref = np.array([R.cost(x, inst) for x in Xr])
    res["max_rel_diff_reference"] = _max_rel(f_ref, f_kernel[:nref])
    res["reference"], res["reference_cpu"] = _rate(lambda: [R.cost(x, inst) for x in Xr], nref, min_time, 1)
    res["speedup_vs_reference"] = res["kernel_serial"] / res["reference"]
    res["speedup_vs_reference_cpu"] = res["kernel_serial_cpu"] / res["reference_cpu"]

    if naive:
        from uavcore.bench.naive_numba import naive_cost_batch

        nn = batch if naive_batch is None else max(1, min(int(naive_batch), batch))
        Xn = X[:nn]
        on = np.empty(nn)
        for key, vector in (("naive_matlab", True), ("naive_scalar", False)):
            naive_cost_batch(Xn, H, start, goal, threats, params, on, vector)
            res[f"max_rel_diff_{key}"] = _max_rel(on, f_kernel[:nn])
            res[key], res[f"{key}_cpu"] = _rate(
                lambda v=vector: naive_cost_batch(Xn, H, start, goal, threats, params, on, v), nn, min_time, repeats)
            res[f"speedup_vs_{key}"] = res["kernel_serial"] / res[key]
            res[f"speedup_vs_{key}_cpu"] = res["kernel_serial_cpu"] / res[f"{key}_cpu"]
    return res


def format_cost(res: dict[str, Any]) -> str:
    """A plain-text table of :func:`bench_cost` results, with the target (docs/requirements.md)s.

    Single-threaded figures are given per wall second and per CPU second (the latter is
    what to trust on a machine shared with other work).
    """
    def rate(v: float | None) -> str:
        return f"{v:>13,.0f}" if v is not None else f"{'-':>13}"

    ks, kc = res["kernel_serial"], res["kernel_serial_cpu"]
    lines = [
        f"Batch cost: {res['instance']} ({res['n_threats']} threats), DV {res['waypoints']} (dim {res['dim']}), "
        f"batch {res['batch']}; {res['cpu_count']} CPUs, NUMBA_NUM_THREADS={res['numba_threads']}",
        f"{'implementation':<44}{'evals/s':>13}{'evals/CPU-s':>13}{'kernel is':>11}{'rel diff':>10}",
        "-" * 91,
        f"{'kernel, serial (1 thread)':<44}{rate(ks)}{rate(kc)}{'1.0x':>11}{'-':>10}",
    ]
    for t, r in res["kernel_parallel"].items():
        eff = res["scaling"].get(t)
        note = f"  {r / ks:.2f}x serial" + (f", efficiency {eff:.0%}" if eff is not None else "")
        label = f"kernel, parallel ({t} thread{'s' if t > 1 else ''})"
        lines.append(f"{label:<44}{rate(r)}{rate(None)}{'':>11}{res['max_rel_diff_parallel']:>10.0e}{note}")
    for key, label in (("naive_scalar", "straightforward Numba port, scalar DistP2S"),
                       ("naive_matlab", "straightforward Numba port, MATLAB DistP2S"),
                       ("reference", f"plain-Python reference ({res['reference_batch']} rows)")):
        if key in res:
            lines.append(f"{label:<44}{rate(res[key])}{rate(res[key + '_cpu'])}"
                         f"{kc / res[key + '_cpu']:>10.1f}x{res['max_rel_diff_' + key]:>10.0e}")
    lines.append("('kernel is': serial kernel / that implementation, per CPU second, measured in this run)")
    lines.append("")
    best = max(ks, kc)
    lines.append(f"target (docs/requirements.md: Performance): >= {TARGET_EVALS_PER_S:,} evals/s on one thread: "
                 f"{'met' if best >= TARGET_EVALS_PER_S else 'NOT met'} ({ks:,.0f} per wall s, {kc:,.0f} per CPU s)")
    if "naive_matlab" in res:
        for key, label in (("naive_matlab", "MATLAB-structure port"), ("naive_scalar", "scalar port")):
            sp = res[f"speedup_vs_{key}_cpu"]
            lines.append(f"target: >= {TARGET_SPEEDUP_VS_NAIVE:g}x the straightforward {label}: "
                         f"{'met' if sp >= TARGET_SPEEDUP_VS_NAIVE else 'NOT met'} ({sp:.1f}x)")
    return "\n".join(lines)
