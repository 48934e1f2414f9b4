"""``uav-bench ioh``: run a registered optimizer on UAV instances through ioh, with
IOHanalyzer logs."""

from __future__ import annotations

import argparse
import json
import os


def _option_value(text: str) -> object:
    try:
        return json.loads(text)
    except ValueError:
        return text


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "ioh", help="run an optimizer on UAV instances via ioh and write IOHanalyzer logs",
        description="Expose the suite instances as ioh problems (function id 5600 + index, name "
                    "UAV56v1_<II>_DV<n>, per-dimension bounds, unknown optimum) and run a registered optimizer "
                    "on them; every evaluation goes through ioh and is logged by ioh.logger.Analyzer "
                    "(improvements; load the folder or a zip of it in IOHanalyzer). The evaluation count "
                    "logged by ioh equals the result's nfev.")
    p.add_argument("optimizer", help="registered optimizer name (see 'uav-bench optimizers' or uavcore.OPTIMIZERS)")
    p.add_argument("--instances", "-i", default="0", help="instance indices, e.g. 0-55 or 0,7,12-15 (default 0)")
    p.add_argument("--waypoints", "-n", type=int, default=10, help="waypoints n (dimension 3n; default 10)")
    p.add_argument("--budget", "-b", type=int, default=None,
                   help="evaluations per run (default: the study's 3 x n x 1000)")
    p.add_argument("--runs", "-r", type=int, default=1, help="runs per instance (seeds SEED..SEED+runs-1)")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--option", "-o", action="append", default=[], metavar="KEY=VALUE",
                   help="optimizer option (value parsed as JSON when possible); repeatable")
    p.add_argument("--time-limit", type=float, default=None, help="per-run wall-time limit (s)")
    p.add_argument("--store-positions", action="store_true", help="also log the x of each logged evaluation")
    p.add_argument("--out", default="out/ioh", help="root folder of the logs (default out/ioh)")
    p.add_argument("--folder", default=None, help="log folder name (default <OPTIMIZER>_DV<n>)")
    p.add_argument("--workers", "-j", type=int, default=1,
                   help="processes; >1 writes one folder per instance (<folder>_i<II>)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.ela.problems import parse_selection
    from uavcore.errors import InvalidOptionError
    from uavcore.iohbridge import output_files, run_ioh, summarise

    options = {}
    for item in args.option:
        if "=" not in item:
            msg = f"--option must be KEY=VALUE, got {item!r}"
            raise InvalidOptionError(msg)
        k, v = item.split("=", 1)
        options[k.strip()] = _option_value(v.strip())
    if args.waypoints < 1:
        msg = f"--waypoints must be >= 1, got {args.waypoints}"
        raise InvalidOptionError(msg)
    budget = args.budget if args.budget is not None else 3 * args.waypoints * 1000
    instances = parse_selection(args.instances)
    if not instances:
        msg = "--instances selects no instance"
        raise InvalidOptionError(msg)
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
