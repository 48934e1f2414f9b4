"""``uav-bench peers``: the node's planner against Python peers, and the route-seeding benchmark."""

from __future__ import annotations

import argparse
import json

from uavcore.cli._common import add_instances, add_json, add_out, command, flag, positive_int, write_json


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = command(
        sub, "peers", help="compare the node's default planner with pycma, nevergrad, pymoo and scipy",
        description="Runs the node's default (extended free-heading encoding + route seeding), study optimizers "
                    "and the peers of the optional 'peers' extra (pip install 'uav-planner[peers]') on suite "
                    "instances with the same budget (counted exactly: evaluations beyond it are refused) and the "
                    "same seeds, appending one JSON line per run to --out (an interrupted run resumes), then "
                    "prints one table: mean rank (overall / on instances where some run found a threat-free "
                    "path / where none did), relative error to the best cost found, threat-free fraction "
                    "(collision count 0) and wall time. 'peers --seeding' instead runs the route-seeding "
                    "benchmark of docs/route-oracle.md.",
        example="uav-bench peers -i 3,14 -n 10 -B 1000 --seed 1 --repeats 3 -o out/peers/runs.jsonl")
    add_instances(p, "3,14,29,42")
    flag(p, "--waypoints", type=positive_int, default=10, help="DV (default: %(default)s)")
    flag(p, "--budget-base", type=positive_int, default=1000,
         help="budget = 3 * DV * B evaluations (default: %(default)s)")
    flag(p, "--seed", type=positive_int, default=1, help="first seed (default: %(default)s)")
    flag(p, "--repeats", type=positive_int, default=3, help="consecutive seeds from --seed (default: %(default)s)")
    flag(p, "--methods", default=None,
         help="comma-separated methods (default: node-default, EA4eig, DE and every peer)")
    flag(p, "--node-optimizer", default="EA4eig", help="optimizer of 'node-default' (default: %(default)s)")
    add_out(p, "out/peers/runs.jsonl", "JSON-lines file of the runs (default: %(default)s)")
    flag(p, "--table-only", action="store_true", help="only print the table of --out")
    add_json(p, "with --seeding: the summary as JSON")
    flag(p, "--seeding", action="store_true",
         help="run the route-seeding benchmark (study optimizers, configs faithful / faithful+seed / "
              "node) instead of the peers")
    flag(p, "--optimizers", default="EA4eig", help="with --seeding: optimizers (default: %(default)s)")
    flag(p, "--configs", default="faithful,faithful+seed,node",
         help="with --seeding: configurations (default: %(default)s)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    args.seeds = list(range(args.seed, args.seed + args.repeats))
    args.instances = list(args.instances)
    if args.seeding:
        from uavcore.bench.seeding import CONFIGS, format_summary, run_seeding_benchmark, summarise

        configs = [c for c in args.configs.split(",") if c]
        bad = [c for c in configs if c not in CONFIGS]
        if bad:
            msg = f"unknown configuration(s) {bad}; valid: {sorted(CONFIGS)}"
            raise ValueError(msg)
        if not args.table_only:
            run_seeding_benchmark(args.out, dvs=(args.waypoints,), budget_base=args.budget_base,
                                  optimizers=[o for o in args.optimizers.split(",") if o], configs=configs,
                                  seeds=args.seeds, instances=args.instances)
        table = summarise(args.out, args.waypoints, args.seeds)
        print(format_summary(table, args.waypoints))
        if args.json:
            write_json(args.json, json.dumps(table, indent=1))
        return 0
    from uavcore.bench.peers import PEERS, STUDY, format_table, peer_table, run_peer_benchmark
    from uavcore.study.protocol import study_budget

    methods = args.methods.split(",") if args.methods else ["node-default", "EA4eig", "DE", *PEERS]
    bad = [m for m in methods if m not in PEERS and m not in STUDY]
    if bad:
        msg = f"unknown method(s) {bad}; valid: {[*STUDY, *PEERS]}"
        raise ValueError(msg)
    if not args.table_only:
        missing = []
        for mod in ("cma", "nevergrad", "pymoo"):
            try:
                __import__(mod)
            except ImportError:
                missing.append(mod)
        if missing and any(m in PEERS and not m.startswith("scipy") for m in methods):
            msg = f"the peers need {missing}: pip install 'uav-planner[peers]'"
            raise ValueError(msg)
        run_peer_benchmark(args.out, methods, args.instances, dv=args.waypoints,
                           budget=study_budget(args.waypoints, args.budget_base), seeds=args.seeds,
                           node_optimizer=args.node_optimizer, log=print)
    print(format_table(peer_table(args.out)))
    return 0
