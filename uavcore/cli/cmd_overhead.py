"""``uav-bench overhead``: wall time / cost-kernel time of each registered optimizer."""

from __future__ import annotations

import argparse
import json
import sys

from uavcore.cli._common import flag


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import add_json, command

    p = command(
        sub, "overhead", example="uav-bench overhead -a DE,LSHADE -n 10 -B 1000 --json out/overhead.json",
        help="optimizer overhead: wall time / time inside the cost kernel",
        description="Run each registered optimizer once on one instance (default DV 10, budget 3*10*1000 = "
                    "30000, population 100 where the optimizer has a pop_size option) and print wall time, "
                    "time inside the cost function and their ratio (1.0 = no algorithm overhead).")
    flag(p, "--optimizers", default=None, help="comma-separated registry names (default: all)")
    flag(p, "--instance", default="0", help="suite id or index (default: %(default)s)")
    flag(p, "--waypoints", type=int, default=10, help="DV (default: %(default)s)")
    flag(p, "--budget-base", type=int, default=1000, help="B; budget = 3 n B (default: %(default)s)")
    flag(p, "--pop-size", type=int, default=100, help="population where configurable (default: %(default)s)")
    flag(p, "--seed", type=int, default=1, help="seed (default: %(default)s)")
    flag(p, "--repeats", type=int, default=1,
         help="runs per optimizer, fastest kept (default: %(default)s)")
    flag(p, "--serial", action="store_true", help="evaluate batches on one thread")
    add_json(p, "the rows as JSON")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.bench.machine import busy_note
    from uavcore.bench.overhead import bench_overhead, format_overhead

    if (note := busy_note()) is not None:
        print(note, file=sys.stderr)
    names = [s.strip() for s in args.optimizers.split(",") if s.strip()] if args.optimizers else None
    inst: int | str = int(args.instance) if args.instance.isdigit() else args.instance
    rows = bench_overhead(names, instance=inst, waypoints=args.waypoints, budget_base=args.budget_base,
                          pop_size=args.pop_size, seed=args.seed, repeats=args.repeats, parallel=not args.serial)
    print(format_overhead(rows))
    if args.json:
        from uavcore.cli._common import write_json

        write_json(args.json, json.dumps(rows, indent=1, default=float))
    return 0
