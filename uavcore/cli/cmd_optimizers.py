"""``uav-bench optimizers``: the registry, with metadata and options."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import add_json, command

    p = command(sub, "optimizers", example="uav-bench optimizers --json",
                help="list the registered optimizers with their metadata and options",
                       description="List every registered optimizer: family, batch evaluation, determinism, "
                                   "whether it is one of the study's twelve, the revision of its results "
                                   "(records of another revision are scored apart), its reference and its "
                                   "options with defaults (pass them as -O NAME=VALUE to 'solve').")
    add_json(p, "the list as JSON")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import dataclasses

    from uavcore.optim.registry import OPTIMIZERS

    rows = []
    for name in OPTIMIZERS:
        info = OPTIMIZERS[name]
        opts = {f.name: f.default for f in dataclasses.fields(info.cls)
                if f.init and f.default is not dataclasses.MISSING}
        rows.append({"name": name, "family": info.family, "batchable": info.batchable,
                     "deterministic": info.deterministic, "in_study": info.in_study,
                     "warm_start": info.cls.warm_start, "revision": info.revision,
                     "summary": info.summary, "reference": info.reference, "options": opts})
    if args.json:
        from uavcore.cli._common import write_json

        write_json(args.json, json.dumps(rows, indent=1, default=str))
        return 0
    for r in rows:
        flags = ", ".join([k for k in ("batchable", "deterministic", "in_study") if r[k]]
                          + [f"x0: {r['warm_start']}", f"revision {r['revision']}"])
        print(f"{r['name']:<15} {r['family']:<19} [{flags}]")
        print(f"{'':15} {r['summary']}")
        if r["reference"]:
            print(f"{'':15} ref: {r['reference']}")
        if r["options"]:
            print(f"{'':15} options: " + ", ".join(f"{k}={v!r}" for k, v in r["options"].items()))
    return 0
