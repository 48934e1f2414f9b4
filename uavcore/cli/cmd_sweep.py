"""``uav-bench sweep``: run (or resume) a benchmark sweep and record every run to MCAP."""

from __future__ import annotations

import argparse
import json
from typing import Any


def _ints(text: str) -> tuple[int, ...]:
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            a, b = part.split("-", 1)
            out += range(int(a), int(b) + 1)
        else:
            out.append(int(float(part)))
    if not out:
        msg = f"expected a list of integers like '5,10' or '0-3', got {text!r}"
        raise argparse.ArgumentTypeError(msg)
    return tuple(out)


def _instances(text: str) -> tuple[Any, ...]:
    if text.strip().lower() == "all":
        return tuple(range(56))
    parts = [p.strip() for p in text.split(",") if p.strip()]
    out: list[Any] = []
    for p in parts:
        if "/" in p:
            out.append(p)
        else:
            out += _ints(p)
    return tuple(out)


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "sweep", help="run a benchmark sweep (optimizers x instances x DV x B x seeds) recorded to MCAP",
        description="Run every combination of optimizers, instances, DVs, base budgets B (budget 3*DV*B) and "
                    "seeds as independent tasks (local process pool by default, Dask with --dask/--scheduler) "
                    "and record each run to MCAP under --out. Re-running with the same --out resumes: runs "
                    "already recorded are skipped. Per-run seeds derive from --master-seed and the run's key.")
    p.add_argument("--optimizers", "-a", required=True,
                   help="comma-separated registry names, 'study' (the study's twelve) or 'all' (every registered; see 'uav-bench optimizers')")
    p.add_argument("--instances", "-i", default="all", help="'all', indices/ranges like '0-3,7', or ids")
    p.add_argument("--dims", "-d", type=_ints, default=(5, 10, 15, 20), help="DVs, e.g. '5,10' (default 5,10,15,20)")
    p.add_argument("--budgets", "-B", type=_ints, default=(1000,), help="base budgets B, e.g. '1000,10000'")
    p.add_argument("--seeds", "-s", type=int, default=1, help="repetitions per cell (default 1)")
    p.add_argument("--master-seed", type=int, default=0, help="seed every run's seed derives from (default 0)")
    p.add_argument("--time-limit", type=float, default=None, help="wall-time cap per run in seconds")
    p.add_argument("--option", action="append", default=[], metavar="OPT.NAME=VALUE",
                   help="optimizer option override (JSON value), e.g. DE.pop_size=50; repeatable")
    p.add_argument("--out", "-o", required=True, help="record folder (a rosbag2 bag directory)")
    p.add_argument("--workers", "-j", type=int, default=None, help="worker processes (default: all cores)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--dask", action="store_true", help="run on a Dask LocalCluster")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on a Dask scheduler, e.g. tcp://h:8786")
    g.add_argument("--serial", action="store_true", help="run in this process (debugging)")
    p.add_argument("--retry-failed", action="store_true", help="re-run runs recorded as failed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _parse_options(items: list[str]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for it in items:
        key, sep, val = it.partition("=")
        opt, dot, name = key.partition(".")
        if not sep or not dot or not opt or not name:
            msg = f"--option must look like OPT.NAME=VALUE, got {it!r}"
            raise ValueError(msg)
        try:
            v = json.loads(val)
        except json.JSONDecodeError:
            v = val
        out.setdefault(opt, {})[name] = v
    return out


def _run(args: argparse.Namespace) -> int:
    from uavcore.bench.sweep import SweepSpec, run_sweep
    from uavcore.optim import OPTIMIZERS

    from uavcore.optim.registry import study_optimizers

    key = args.optimizers.strip().lower()
    if key == "study":
        names = study_optimizers()
    elif key == "all":
        names = list(OPTIMIZERS)
    else:
        names = [s.strip() for s in args.optimizers.split(",") if s.strip()]
    opts = _parse_options(args.option)
    opts = {OPTIMIZERS[k].name: v for k, v in opts.items()}
    spec = SweepSpec(optimizers=tuple(names), instances=_instances(args.instances), dims=args.dims,
                     base_budgets=args.budgets, seeds=args.seeds, master_seed=args.master_seed,
                     time_limit=args.time_limit, optimizer_options=opts)
    backend = "serial" if args.serial else ("dask" if (args.dask or args.scheduler) else "process")
    print(f"sweep: {len(spec)} run(s), {spec.total_evaluations():.3g} evaluations, backend {backend} -> {args.out}")
    summary = run_sweep(spec, args.out, workers=args.workers, backend=backend, scheduler=args.scheduler,
                        progress=not args.no_progress, retry_failed=args.retry_failed)
    print(summary)
    return 0 if summary.failed == 0 else 1
