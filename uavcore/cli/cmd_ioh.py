"""``uav-bench ioh``: run a registered optimizer on UAV instances through ioh, with
IOHanalyzer logs."""

from __future__ import annotations

import argparse
import os

from uavcore.cli._common import add_instances, add_option, add_out, add_workers, command, flag, positive_int

EXAMPLE = "uav-bench ioh -a DE -i 0-3 -n 5 -B 1000 -r 5 -o out/ioh   # runs DE again; see ioh-export for records"


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = command(
        sub, "ioh", help="run an optimizer on UAV instances via ioh and write IOHanalyzer logs",
        description="Expose the suite instances as ioh problems (numbered as ioh-export numbers them: function "
                    "f5615 UAV56v1_T15 for the 15-threat instances, f5630 UAV56v1_T30 for the 30-threat ones, "
                    "IOH instance index // 2 + 1, dimension 3*DV; per-dimension bounds, unknown optimum) and run "
                    "a registered optimizer "
                    "on them; every evaluation goes through ioh and is logged by ioh.logger.Analyzer "
                    "(improvements; load the folder or a zip of it in IOHanalyzer). The evaluation count "
                    "logged by ioh equals the result's nfev. To export runs already recorded by a sweep "
                    "(no re-run), use 'uav-bench ioh-export'.",
        example=EXAMPLE)
    flag(p, "--optimizer", required=True, help="registered optimizer name (see 'uav-bench optimizers')")
    add_instances(p, "0")
    flag(p, "--waypoints", type=positive_int, default=10, help="DV, waypoints (dimension 3 DV; default 10)")
    flag(p, "--budget-base", type=positive_int, default=1000, help="B: each run gets 3 * DV * B evaluations "
                                                        "(default 1000)")
    flag(p, "--evaluations", type=positive_int, default=None, help="exact evaluations per run (overrides -B)")
    flag(p, "--repeats", "--runs", dest="runs", type=positive_int, default=1,
         help="runs per instance, seeds SEED..SEED+N-1 (default 1)")
    flag(p, "--seed", type=int, default=0, help="first seed (default 0)")
    add_option(p)
    flag(p, "--time-limit", type=float, default=None, help="per-run wall-time limit (s)")
    flag(p, "--store-positions", action="store_true", help="also log the x of each logged evaluation")
    add_out(p, "out/ioh", "root folder of the logs (default out/ioh)")
    flag(p, "--folder", default=None, help="log folder name (default <OPTIMIZER>_DV<n>)")
    add_workers(p, 1, "processes; >1 writes one folder per instance (<folder>_i<II>) (default 1)")
    flag(p, "--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.ioh.bridge import output_files, run_ioh, summarise
    from uavcore.study.protocol import study_budget

    options = dict(args.option)
    budget = args.evaluations if args.evaluations is not None else study_budget(args.waypoints, args.budget_base)
    instances = list(args.instances)
    results = run_ioh(args.optimizer, instances, args.waypoints, budget, runs=args.runs, seed=args.seed,
                      root=args.out, folder_name=args.folder, workers=args.workers,
                      progress=not args.no_progress, options=options, time_limit=args.time_limit,
                      store_positions=args.store_positions)
    for line in summarise(results):
        f = "inf" if line["f"] is None else f"{line['f']:.6g}"
        print(f"{line['problem']:<20} seed {line['seed']!s:<6} f = {f:<12} nfev = {line['nfev']:<8} "
              f"{'feasible' if line['feasible'] else 'INFEASIBLE'}")
    files = output_files(args.out)
    print(f"{len(files)} IOHprofiler files under {os.path.abspath(args.out)} (load the folder in IOHanalyzer)")
    return 0
