"""``uav-bench score``: the study's tables and figures from run records (sweeps and node bags)."""

from __future__ import annotations

import argparse

from uavcore.cli._common import add_out, command, flag, positional

EXAMPLE = "uav-bench score out/sweep_B1e3 bags/node_session -o out/report   # node requests get their own table"


def _targets(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        vals = ()
    if not vals or any(not v > 0 for v in vals):
        msg = f"expected positive relative errors like '1,0.1,0.01', got {text!r}"
        raise argparse.ArgumentTypeError(msg)
    return tuple(sorted(vals, reverse=True))


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = command(
        sub, "score", help="score MCAP run records: tables (Markdown/CSV/LaTeX), anytime analysis and figures",
        description="Read every .mcap run record under the given files/folders and write the study's tables "
                    "(mean relative error, wins, Friedman ranks, Wilcoxon vs the best with Holm, budget "
                    "improvements, variable dimension), the anytime analysis (fixed-budget convergence, "
                    "fixed-target ECDF and ERT, Nemenyi critical-difference diagrams per DV) and figures into "
                    "--out. A method is an optimizer with its non-default options (DE[pop_size=20]); runs are "
                    "identified by their whole configuration, so folders can be scored together without merging "
                    "runs. Planner-node requests are scored apart (their own table); rejected inputs are not "
                    "optimizer failures; records made by an older revision of an optimizer's code (one whose "
                    "results have changed since) are left out and counted. Truncated files keep their "
                    "complete runs.",
        example=EXAMPLE)
    positional(p, "paths", nargs="+", help="record files (.mcap) or folders holding them")
    add_out(p, "out/report", "output folder (default out/report)")
    flag(p, "--formats", default="md,csv,tex", help="table formats among md,csv,tex (default all)")
    flag(p, "--no-figures", action="store_true", help="tables only")
    flag(p, "--alpha", type=float, default=0.05, help="significance level (default 0.05)")
    flag(p, "--agg", choices=("mean", "median", "min"), default="mean",
         help="aggregation of repeated runs per cell (default mean)")
    flag(p, "--figures-dir", default=None, metavar="DIR",
         help="write the figures into DIR instead of OUT/figures (e.g. docs/img/b1e3 to refresh committed figures)")
    flag(p, "--trajectories", type=int, default=4, metavar="N",
         help="path figures for at most N instances (default 4; 0 for none)")
    flag(p, "--targets", type=_targets, default=None, metavar="TAU[,TAU...]",
         help="relative-error targets of the ECDF/ERT (default 10, 10^0.5, ..., 10^-3)")
    flag(p, "--keep-old-revisions", action="store_true",
         help="score records made by older revisions of an optimizer's code as methods of their own "
              "(EBOwithCMAR@rev1); by default they are left out and the report counts them")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.records import record_files
    from uavcore.reports import write_report
    from uavcore.stats.anytime import DEFAULT_TARGETS

    for p in args.paths:
        record_files(p, require=True)  # missing path, non-MCAP file, folder without .mcap: one clear error
    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    summary = write_report(args.paths, args.out, formats=formats, figures=not args.no_figures, alpha=args.alpha,
                           agg=args.agg, targets=args.targets or DEFAULT_TARGETS,
                           figures_dir=args.figures_dir, max_trajectories=max(0, args.trajectories),
                           keep_superseded=args.keep_old_revisions)
    print(summary)
    if summary.report is not None:
        text = summary.report.read_text()
        print(text[:4000] + ("\n..." if len(text) > 4000 else ""))
    return 0 if summary.runs else 1
