"""``uav-bench score``: the study's tables and figures from run records (sweeps and node bags)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "score", help="score MCAP run records: tables (Markdown/CSV/LaTeX) and figures",
        description="Read every .mcap run record under the given files/folders (sweep outputs and node bags "
                    "alike; truncated files keep their complete runs) and write the study's tables (mean "
                    "relative error, wins, Friedman ranks, Wilcoxon vs the best with Holm, budget "
                    "improvements, variable dimension) and figures into --out.")
    p.add_argument("paths", nargs="+", help="record files or folders")
    p.add_argument("--out", "-o", default="out/report", help="output folder (default out/report)")
    p.add_argument("--formats", default="md,csv,tex", help="table formats among md,csv,tex (default all)")
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level (default 0.05)")
    p.add_argument("--agg", choices=("mean", "median", "min"), default="mean",
                   help="aggregation of repeated runs per cell (default mean)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uavcore.reports import write_report

    for p in args.paths:
        if not Path(p).exists():
            msg = f"record path {p} does not exist"
            raise FileNotFoundError(msg)
    formats = [f.strip() for f in args.formats.split(",") if f.strip()]
    summary = write_report(args.paths, args.out, formats=formats, figures=not args.no_figures, alpha=args.alpha,
                           agg=args.agg)
    print(summary)
    if summary.report is not None:
        text = summary.report.read_text()
        print(text[:4000] + ("\n..." if len(text) > 4000 else ""))
    return 0 if summary.runs else 1
