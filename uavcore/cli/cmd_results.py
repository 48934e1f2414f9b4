"""``uav-bench results``: regenerate the DV 5 / B 1e3 results table (``docs/results-dv5.md``)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from uavcore.cli._common import flag


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import command

    p = command(sub, "results", help="median best cost of every optimizer vs random search (Markdown table)",
                       example="uav-bench results -i 2,10,20 -n 5 -B 1000 -r 5 -o docs/results-dv5.md",
                       description="Runs the study's twelve optimizers and uniform random search (RS) on a few "
                                   "suite instances at one DV and base budget B (budget 3*DV*B) over several seeds, "
                                   "and writes the median best costs as a Markdown table, with per optimizer the "
                                   "number of instances where its median beats RS's. --wins-on repeats that count "
                                   "on more instances (default: the whole suite; ~1 min of CPU per instance set "
                                   "of 56 per worker at the defaults).")
    flag(p, "--out", default="docs/results-dv5.md",
         help="Markdown file (default: %(default)s; '-' = stdout)")
    flag(p, "--instances", default="2,10,20", help="suite indices, ranges or ids (default: %(default)s)")
    flag(p, "--waypoints", "--dv", dest="dv", type=int, default=5,
         help="waypoints DV (default: %(default)s)")
    flag(p, "--budget-base", "--base", dest="base", type=int, default=1000,
         help="base budget B (default: %(default)s)")
    flag(p, "--repeats", "--seeds", dest="seeds", type=int, default=5,
         help="seeds 0..N-1 (default: %(default)s)")
    flag(p, "--optimizers", default=None,
         help="comma-separated names (default: the study's twelve and RS)")
    flag(p, "--wins-on", default="all",
         help="instances of the wider 'beats RS' count: 'all' (the 56), 'none', or comma-separated "
              "indices (default: %(default)s)")
    flag(p, "--workers", type=int, default=os.cpu_count() or 1, help="processes (default: %(default)s)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.bench.results_table import run_results_table
    from uavcore.cli._common import instance_selector

    try:
        instances = list(instance_selector(args.instances))
    except argparse.ArgumentTypeError as exc:
        raise ValueError(f"--instances: {exc}") from None
    names = [v.strip() for v in args.optimizers.split(",")] if args.optimizers else None
    wins_on = args.wins_on.strip().lower()
    if wins_on == "all":
        from uavcore.suite import N_INSTANCES

        wide = list(range(N_INSTANCES))
    elif wins_on in ("", "none"):
        wide = []
    else:
        try:
            wide = [int(v) for v in wins_on.split(",") if v.strip()]
        except ValueError:
            msg = f"--wins-on must be 'all', 'none' or comma-separated integers, got {args.wins_on!r}"
            raise ValueError(msg) from None

    from tqdm import tqdm

    bar: tqdm | None = None  # type: ignore[type-arg]

    def progress(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, desc="results table", unit="run", file=sys.stderr)
        bar.update(done - bar.n)

    try:
        table = run_results_table(instances, n_waypoints=args.dv, base=args.base, seeds=tuple(range(args.seeds)),
                                  optimizers=names, wins_over=wide, workers=args.workers, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    md = table.to_markdown()
    if args.out == "-":
        print(md, end="")
    else:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(md)
        print(f"wrote {out}")
    need = len(table.instances) // 2 + 1
    losers = [n for n in table.values if n != "RS" and table.wins_over_baseline(n) < need]
    if losers:
        print(f"note: median not below RS's on a majority ({need} of {len(table.instances)}) of the instances: "
              f"{', '.join(losers)}", file=sys.stderr)
    return 0
