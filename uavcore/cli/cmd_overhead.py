"""``uav-bench overhead``: wall time / cost-kernel time of each registered optimizer."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "overhead", help="optimizer overhead: wall time / time inside the cost kernel",
        description="Run each registered optimizer once on one instance (default DV 10, budget 3*10*1000 = "
                    "30000, population 100 where the optimizer has a pop_size option) and print wall time, "
                    "time inside the cost function and their ratio (1.0 = no algorithm overhead).")
    p.add_argument("--optimizers", default=None, help="comma-separated registry names (default: all)")
    p.add_argument("--instance", default="0", help="suite id or index (default: %(default)s)")
    p.add_argument("--waypoints", "-n", type=int, default=10, help="DV (default: %(default)s)")
    p.add_argument("--budget-base", "-B", type=int, default=1000, help="B; budget = 3 n B (default: %(default)s)")
    p.add_argument("--pop-size", type=int, default=100, help="population where configurable (default: %(default)s)")
    p.add_argument("--seed", type=int, default=1, help="seed (default: %(default)s)")
    p.add_argument("--repeats", type=int, default=1, help="runs per optimizer, fastest kept (default: %(default)s)")
    p.add_argument("--serial", action="store_true", help="evaluate batches on one thread")
    p.add_argument("--json", default=None, help="also write the rows as JSON to this path")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.bench.overhead import bench_overhead, format_overhead

    names = [s.strip() for s in args.optimizers.split(",") if s.strip()] if args.optimizers else None
    inst: int | str = int(args.instance) if args.instance.isdigit() else args.instance
    rows = bench_overhead(names, instance=inst, waypoints=args.waypoints, budget_base=args.budget_base,
                          pop_size=args.pop_size, seed=args.seed, repeats=args.repeats, parallel=not args.serial)
    print(format_overhead(rows))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1, default=float))
        print(f"wrote {args.json}")
    return 0
