"""``uav-bench sweep``: run (or resume) a benchmark sweep and record every run to MCAP."""

from __future__ import annotations

import argparse

from uavcore.cli._common import (
    add_backend,
    add_instances,
    add_option,
    add_out,
    add_workers,
    backend_of,
    command,
    flag,
    options_by_optimizer,
    positive_int,
    positive_ints,
    sweep_methods,
)

EXAMPLE = ("uav-bench sweep -a study -i all -n 5,10,15,20 -B 1000 -j 2 -o out/sweep_B1e3\n"
           "  uav-bench sweep -a study -i all -n 5,10,15,20 -B 1000 -j 2 -o out/sweep_B1e3 --plan   # what is left, "
           "and about how long")


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = command(
        sub, "sweep", help="run a benchmark sweep (optimizers x instances x DV x B x repeats) recorded to MCAP",
        description="Run every combination of optimizers, instances, DVs, base budgets B (budget 3*DV*B) and "
                    "repeats as independent tasks (local process pool by default, Dask with --dask/--scheduler) "
                    "and record each run to MCAP under --out. Re-running with the same --out resumes: runs "
                    "already recorded are skipped; a run recorded with another --master-seed or --time-limit "
                    "makes the sweep refuse (naming the difference) before anything runs. Another --option "
                    "value is another method (e.g. DE[pop_size=20]): its runs are new runs of the same folder. "
                    "'-a study' runs the study's twelve as the study ran them (the study preset: 'uav-bench "
                    "optimizers' lists its settings); '-a study+fixed' adds the corrected variants "
                    "(EBOwithCMAR[fixed], DE[pop_size=100], ...) as extra methods. "
                    "Per-run seeds derive from --master-seed and the run's key. Optimizer names, options and "
                    "instances are validated before the first run.",
        example=EXAMPLE)
    flag(p, "--optimizers", required=True,
         help="'study' (the twelve as the study ran them), 'study+fixed' (and the corrected variants as extra "
              "methods), 'fixed', 'all', comma-separated registry names (their defaults) or method labels "
              "like 'EBOwithCMAR[fixed]' (see 'uav-bench optimizers')")
    add_instances(p, "all")
    flag(p, "--waypoints", "--dims", dest="dims", type=positive_ints, default=(5, 10, 15, 20),
         metavar="DV[,DV...]", help="DVs, e.g. '5,10' (default 5,10,15,20)")
    flag(p, "--budget-base", dest="budgets", type=positive_ints, default=(1000,),
         metavar="B[,B...]", help="base budgets B (budget 3*DV*B), e.g. '1000,10000' (default 1000)")
    flag(p, "--repeats", "--seeds", dest="seeds", type=positive_int, default=1, metavar="N",
         help="repetitions per cell (default 1)")
    flag(p, "--master-seed", type=int, default=0, help="seed every run's seed derives from (default 0)")
    flag(p, "--time-limit", type=float, default=None, help="wall-time cap per run in seconds")
    add_option(p, qualified=True)
    add_out(p, None, "record folder (a rosbag2 bag directory; the sweep writes nothing outside it; a name "
                     "ending in .mcap is refused)", required=True)
    add_workers(p, None, "worker processes (default: all cores)")
    add_backend(p, "run on a running Dask scheduler, e.g. tcp://h:8786 (fails within a few seconds if none answers)")
    flag(p, "--retry-failed", action="store_true", help="re-run runs recorded as failed")
    flag(p, "--no-progress", action="store_true", help="no progress bar")
    flag(p, "--plan", action="store_true",
         help="run nothing: print what the sweep would run in --out (runs in the grid, recorded, to run, per "
              "method) and about how long it would take with --workers, from the mean run time of the folder's "
              "own records per method, DV and B")
    p.set_defaults(func=_run)


class _NotAmong(ValueError):
    """An --option names an optimizer the sweep does not run."""


def _run(args: argparse.Namespace) -> int:
    from uavcore.bench.sweep import SweepOptionError, SweepSpec, plan_sweep, record_folder, run_sweep
    from uavcore.errors import InvalidOptionError, UnknownOptimizerError
    from uavcore.optim import OPTIMIZERS

    record_folder(args.out)  # a folder of the sweep's own, checked before anything runs
    names, preset, extras = sweep_methods(args.optimizers)
    if not names and not extras:
        msg = f"--optimizers {args.optimizers!r} names no method"
        raise InvalidOptionError(msg)
    try:
        opts = {OPTIMIZERS[k].name: v for k, v in options_by_optimizer(args.option).items()}
        for k in opts:
            if k not in names:
                msg = f"{k} is not among --optimizers ({', '.join(names)})"
                raise _NotAmong(msg)
        # -O overrides go over the study preset of a '-a study' sweep; validated once, by the
        # sweep's methods (uavcore.study.Method)
        merged = {n: {**preset.get(n, {}), **opts.get(n, {})} for n in names if preset.get(n) or opts.get(n)}
        spec = SweepSpec(optimizers=tuple(names), instances=args.instances, dims=args.dims,
                         base_budgets=args.budgets, seeds=args.seeds, master_seed=args.master_seed,
                         time_limit=args.time_limit, optimizer_options=merged, extra_methods=tuple(extras))
    except (SweepOptionError, UnknownOptimizerError, _NotAmong) as exc:
        msg = f"--option: {exc}"
        raise InvalidOptionError(msg) from None
    if args.plan:
        import os

        print(plan_sweep(spec, args.out, retry_failed=args.retry_failed).table(args.workers or os.cpu_count() or 1))
        return 0
    backend = backend_of(args)
    print(f"sweep: {len(spec)} run(s), {spec.total_evaluations():.3g} evaluations, backend {backend} -> {args.out}")
    summary = run_sweep(spec, args.out, workers=args.workers, backend=backend, scheduler=args.scheduler,
                        progress=not args.no_progress, retry_failed=args.retry_failed)
    print(summary)
    return 0 if summary.failed == 0 else 1
