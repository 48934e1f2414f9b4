"""``uav-bench peers``: the node's planner against Python peers, and the route-seeding benchmark."""

from __future__ import annotations

import argparse
import json


def _ints(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-", 1)
            out += list(range(int(a), int(b) + 1))
        elif part.strip():
            out.append(int(part))
    return out


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "peers", help="compare the node's default planner with pycma, nevergrad, pymoo and scipy",
        description="Runs the node's default (extended free-heading encoding + route seeding), study optimizers "
                    "and the peers of the optional 'peers' extra (pip install 'uav-planner[peers]') on suite "
                    "instances with the same budget (counted exactly: evaluations beyond it are refused) and the "
                    "same seeds, appending one JSON line per run to --out (an interrupted run resumes), then "
                    "prints one table: mean rank (overall / on instances where some run found a threat-free "
                    "path / where none did), relative error to the best cost found, threat-free fraction "
                    "(collision count 0) and wall time. 'peers --seeding' instead runs the route-seeding "
                    "benchmark of docs/route-oracle.md.")
    p.add_argument("--instances", default="3,14,29,42", type=_ints,
                   help="suite indices, e.g. '0-55' or '3,14' (default: %(default)s)")
    p.add_argument("--waypoints", "-n", type=int, default=10, help="DV (default: %(default)s)")
    p.add_argument("--budget-base", "-B", type=int, default=1000,
                   help="budget = 3 * DV * B evaluations (default: %(default)s)")
    p.add_argument("--seeds", default="1,2,3", type=_ints, help="seeds (default: %(default)s)")
    p.add_argument("--methods", default=None,
                   help="comma-separated methods (default: node-default, EA4eig, DE and every peer)")
    p.add_argument("--node-optimizer", default="EA4eig", help="optimizer of 'node-default' (default: %(default)s)")
    p.add_argument("--out", default="out/peers/runs.jsonl", help="JSON-lines file (default: %(default)s)")
    p.add_argument("--table-only", action="store_true", help="only print the table of --out")
    p.add_argument("--json", action="store_true", help="with --seeding: also print the summary as JSON")
    p.add_argument("--seeding", action="store_true",
                   help="run the route-seeding benchmark (study optimizers, configs faithful / faithful+seed / "
                        "node) instead of the peers")
    p.add_argument("--optimizers", default="EA4eig", help="with --seeding: optimizers (default: %(default)s)")
    p.add_argument("--configs", default="faithful,faithful+seed,node",
                   help="with --seeding: configurations (default: %(default)s)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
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
            print(json.dumps(table, indent=1))
        return 0
    from uavcore.bench.peers import PEERS, STUDY, format_table, peer_table, run_peer_benchmark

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
                           budget=3 * args.waypoints * args.budget_base, seeds=args.seeds,
                           node_optimizer=args.node_optimizer, log=print)
    print(format_table(peer_table(args.out)))
    return 0
