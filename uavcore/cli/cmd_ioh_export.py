"""``uav-bench ioh-export``: run records -> IOHanalyzer data, without re-running anything."""

from __future__ import annotations

import argparse

from uavcore.cli._common import add_out, command, positional

EXAMPLE = "uav-bench ioh-export out/sweep_B1e3 -o out/ioh_B1e3   # then load out/ioh_B1e3 (or a zip) in IOHanalyzer"


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = command(
        sub, "ioh-export", help="export recorded runs to IOHanalyzer format (no re-run)",
        description="Write the runs recorded under the given files/folders in IOHanalyzer's format, following "
                    "IOH's conventions: one function per problem class (f5615 UAV56v1_T15: the 15-threat "
                    "instances, f5630 UAV56v1_T30: the 30-threat ones), the suite's terrains as that function's "
                    "instances 1..28, dimension 3*DV, one algorithm folder per configuration (method label with "
                    "its non-default options; with several B, one per B). Writing into an existing folder merges "
                    "and never duplicates a run. Node requests and failed runs are not exported.",
        example=EXAMPLE)
    positional(p, "paths", nargs="+", help="record files or folders")
    add_out(p, "out/ioh_export", "output root folder (default out/ioh_export)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.ioh.export import export_ioh
    from uavcore.records import record_files

    for p in args.paths:
        record_files(p, require=True)
    errors: list[str] = []
    summary = export_ioh(args.paths, args.out, errors=errors)
    print(summary)
    for e in errors[:10]:
        print(f"warning: {e}")
    return 0 if summary.added + summary.already else 1
