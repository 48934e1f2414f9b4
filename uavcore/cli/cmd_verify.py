"""``uav-bench verify``: re-run recorded sweep runs with this code and compare them bit for bit."""

from __future__ import annotations

import argparse

from uavcore.cli._common import (
    add_backend,
    add_instances,
    add_out,
    add_workers,
    backend_of,
    command,
    flag,
    optimizer_names,
    positional,
    positive_int,
    positive_ints,
)

EXAMPLE = ("uav-bench verify out/sweep_B1e4 -a EBOwithCMAR,BIRMIN -n 5 --sample 50 -o out/verify.csv   "
           "# exit 1 if a run no longer reproduces")


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = command(
        sub, "verify", help="re-run recorded sweep runs with this code and compare them with their records",
        description="Rebuild each selected sweep record's run from its key and master seed, run it again as the "
                    "sweep does (one thread per worker process) and compare it bit for bit with the record: best "
                    "cost, breakdown, evaluations, evaluations at the best, collisions, the convergence history "
                    "and the best point. Prints a table per method and the runs that differ. Records of an older "
                    "revision of an optimizer's code are expected to differ and are reported apart; the exit "
                    "code is 1 when a record of the current code does not reproduce. Node requests, failed and "
                    "time-limited runs cannot be re-run and are counted.",
        example=EXAMPLE)
    positional(p, "paths", nargs="+", help="record files (.mcap) or folders holding them")
    flag(p, "--optimizers", default=None,
         help="only these optimizers: comma-separated registry names, 'study' or 'all' (default all recorded)")
    add_instances(p, "all")
    flag(p, "--waypoints", dest="dims", type=positive_ints, default=None, metavar="DV[,DV...]",
         help="only these DVs (default all recorded)")
    flag(p, "--sample", type=positive_int, default=None, metavar="N",
         help="re-run a random sample of N of the selected records (drawn with --seed; default all)")
    flag(p, "--seed", type=int, default=0, help="seed of the --sample draw (default 0)")
    add_workers(p, None, "worker processes (default: all cores)")
    add_backend(p, "run on a running Dask scheduler, e.g. tcp://h:8786 (workers with 'dask worker --nthreads 1')")
    add_out(p, None, "also write one CSV row per re-run record to this file (written as the runs finish)")
    flag(p, "--resume", action="store_true",
         help="continue the CSV of --out: records it already holds are not re-run and count in the result")
    flag(p, "--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.bench.verify import verify_records
    from uavcore.records import record_files

    for p in args.paths:
        record_files(p, require=True)
    import contextlib

    from uavcore.bench.verify import CheckCSV

    if args.resume and not args.out:
        msg = "--resume continues the CSV of --out: give --out"
        raise ValueError(msg)
    names = optimizer_names(args.optimizers) if args.optimizers else None
    done = CheckCSV.read(args.out) if args.resume else []
    with CheckCSV(args.out, append=args.resume) if args.out else contextlib.nullcontext() as csv_out:
        report = verify_records(args.paths, optimizers=names, dims=args.dims, instances=args.instances,
                                sample=args.sample, seed=args.seed, workers=args.workers,
                                progress=not args.no_progress, on_check=csv_out, done=done,
                                backend=backend_of(args), scheduler=args.scheduler)
    if not report.checks:
        print("verify: no re-runnable sweep record matches the selection"
              + (" (" + "; ".join(f"{n} {why}" for why, n in sorted(report.skipped.items())) + ")"
                 if report.skipped else ""))
        return 1
    print(report.to_markdown())
    if args.out:
        print(f"wrote {args.out}")
    n_bad = len(report.failures)
    print(f"verify: {len(report.checks)} run(s) re-run, {n_bad} of the current code differ"
          + ("" if n_bad else " (all reproduce)"))
    return 1 if n_bad else 0
