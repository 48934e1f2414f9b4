"""``uav-bench bench``: the performance targets of docs/requirements.md, as ratios measured in one run."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from typing import Any

from uavcore.cli._common import flag


def _int_list(text: str) -> list[int]:
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        msg = f"expected a comma-separated list of integers, got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import add_json, command

    p = command(sub, example="uav-bench bench --quick --json out/bench.json",
        name=
        "bench", help="benchmarks: batch cost vs baselines, terrain/suite, optimizer overhead",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Measure the performance targets of docs/requirements.md on this machine and print them with\n"
            "ratios measured in the same run (wall times on a loaded machine are noisy; the ratios are\n"
            "what to compare).\n\n"
            "1. Batch cost (DV 10, 30 threats, batch 1000 by default): the Numba kernel on one thread\n"
            "   (serial variant) and over 1, 2, ... threads (parallel variant, with the scaling\n"
            "   efficiency), against the straightforward Numba port of the MATLAB code (DistP2S on\n"
            "   2-vectors as in MATLAB, and on scalars) and the plain-Python reference (small batch).\n"
            "   Every implementation is checked against the kernel (largest relative difference).\n"
            "2. Terrain: one 900 x 900 McClure terrain, fast vs the naive reference, and optionally\n"
            "   the whole suite cold and cached (uavcore.bench.terrain).\n"
            "3. Optimizer overhead: wall time / time inside the cost kernel per optimizer, pop 100,\n"
            "   DV 10 (uavcore.bench.overhead), and one sweep worker's throughput: the study's twelve\n"
            "   through the sweep's task function, as a fraction of the serial kernel's rate.\n\n"
            "Not a test: nothing fails when a target is missed; the table says 'NOT met'."),
        epilog="examples:\n  uav-bench bench\n  uav-bench bench --quick --skip-terrain --skip-overhead\n"
               "  uav-bench bench --threads 1,2 --json out/bench.json",
    )
    g = p.add_argument_group("batch cost")
    flag(g, "--instance", default="1", help="suite instance (index or id; default 1: 30 threats)")
    flag(g, "--waypoints", type=int, default=10, help="DV, waypoints (default 10)")
    flag(g, "--batch", type=int, default=1000, help="rows per kernel call (default 1000)")
    flag(g, "--reference-batch", type=int, default=20,
         help="rows timed with the plain-Python reference (default 20)")
    flag(g, "--threads", type=_int_list, default=None,
         help="thread counts for the parallel kernel, e.g. 1,2 (default 1, 2, 4, ... up to "
              "NUMBA_NUM_THREADS)")
    flag(g, "--min-time", type=float, default=0.5, help="seconds per timing run (default 0.5)")
    flag(g, "--repeats", type=int, default=3, help="timing runs per figure, best kept (default 3)")
    flag(g, "--skip-naive", action="store_true", help="do not time the straightforward Numba ports")
    flag(g, "--skip-cost", action="store_true", help="skip the batch-cost benchmark")
    g = p.add_argument_group("terrain and suite")
    flag(g, "--skip-terrain", action="store_true", help="skip the terrain/suite timings")
    flag(g, "--terrain-suite", action="store_true",
         help="also time the whole suite cold (minutes) and cached")
    flag(g, "--skip-terrain-reference", action="store_true",
         help="do not time the naive terrain generator (tens of seconds)")
    g = p.add_argument_group("optimizer overhead")
    flag(g, "--skip-overhead", action="store_true", help="skip the optimizer-overhead timings")
    flag(g, "--overhead-optimizers", default=None,
         help="comma-separated optimizer names (default: all registered)")
    flag(g, "--skip-sweep-rate", action="store_true",
         help="skip the sweep-worker throughput (the study's twelve on instances 1, 2, 29, 30 through "
              "the sweep's task function, against the serial kernel rate)")
    flag(g, "--overhead-budget-base", type=int, default=1000,
         help="B of the overhead runs; budget 3 * DV * B (default 1000)")
    flag(p, "--quick", action="store_true",
         help="small and short: batch 200, reference 5 rows, 0.1 s timings, 1 repeat, "
              "no terrain reference, overhead budget base 100")
    add_json(p, "all figures as JSON")
    p.set_defaults(func=_run)


def _optional(module: str) -> Any | None:
    try:
        return importlib.import_module(module)
    except ImportError:
        return None


def _run(args: argparse.Namespace) -> int:
    from uavcore.bench.cost import bench_cost, format_cost

    if args.quick:
        args.batch = min(args.batch, 200)
        args.reference_batch = min(args.reference_batch, 5)
        args.min_time = min(args.min_time, 0.1)
        args.repeats = 1
        args.skip_terrain_reference = True
        args.overhead_budget_base = min(args.overhead_budget_base, 100)
    from uavcore.bench.machine import busy_note, load_average, usable_cores

    report: dict[str, Any] = {"load_average": load_average(), "usable_cores": usable_cores()}
    if (note := busy_note(report["load_average"], report["usable_cores"])) is not None:
        print(note + "\n")
        report["busy"] = note
    if not args.skip_cost:
        ref = int(args.instance) if args.instance.isdigit() else args.instance
        res = bench_cost(instance=ref, waypoints=args.waypoints, batch=args.batch,
                         reference_batch=args.reference_batch, threads=args.threads, min_time=args.min_time,
                         repeats=args.repeats, naive=not args.skip_naive)
        print(format_cost(res))
        print()
        report["cost"] = res
        sys.stdout.flush()
    if not args.skip_terrain:
        mod = _optional("uavcore.bench.terrain")
        if mod is None or not hasattr(mod, "bench_terrain"):
            print("terrain: uavcore.bench.terrain is not available; skipped\n")
        else:
            t = mod.bench_terrain(reference=not args.skip_terrain_reference, suite=args.terrain_suite)
            report["terrain"] = t
            print(_format_terrain(t))
            print()
        sys.stdout.flush()
    if not args.skip_overhead:
        mod = _optional("uavcore.bench.overhead")
        if mod is None or not hasattr(mod, "bench_overhead"):
            print("overhead: uavcore.bench.overhead is not available; skipped")
        else:
            names = None if args.overhead_optimizers is None else \
                [n.strip() for n in args.overhead_optimizers.split(",") if n.strip()]
            rows = mod.bench_overhead(names, waypoints=args.waypoints, budget_base=args.overhead_budget_base,
                                      parallel=False)
            report["overhead"] = rows
            print(f"Optimizer overhead (wall / time in the cost kernel, one thread), DV {args.waypoints}, "
                  f"budget 3 x {args.waypoints} x {args.overhead_budget_base}; targets <= "
                  f"{getattr(mod, 'TARGET_BATCHABLE', 1.5)} for the batchable population methods, <= "
                  f"{getattr(mod, 'TARGET_ALL', 2.0)} for every optimizer; the scipy local-search path "
                  "is timed beside the compiled one")
            print(mod.format_overhead(rows))
            if not args.skip_sweep_rate and args.overhead_optimizers is None:
                sw = mod.bench_sweep_rate(waypoints=args.waypoints, budget_base=args.overhead_budget_base)
                report["sweep_rate"] = sw
                print(mod.format_sweep_rate(sw))
    if args.json is not None:
        from uavcore.cli._common import write_json

        write_json(args.json, json.dumps(report, indent=2, default=str))
    return 0


def _format_terrain(t: dict[str, Any]) -> str:
    lines = [f"Terrain: suite terrain {t['terrain']} (n0 = {t['n0']}, {t['points']:,} points), 900 x 900, n = 8",
             f"  fast generator        {t['fast_s']:8.2f} s wall, {t['fast_cpu_s']:.2f} s CPU   (target <= 6 s)"]
    if "reference_s" in t:
        lines.append(f"  naive reference       {t['reference_s']:8.2f} s wall   -> {t['speedup']:.1f}x, "
                     f"max rel diff {t['max_rel_diff']:.1e}")
    if "suite_cold_s" in t:
        lines.append(f"  suite cold ({t['suite_workers']} workers) {t['suite_cold_s']:8.1f} s   (target <= 180 s)")
        lines.append(f"  suite cached          {t['suite_cached_s']:8.2f} s for {t['suite_instances']} instances "
                     "(target <= 2 s)")
    return "\n".join(lines)
