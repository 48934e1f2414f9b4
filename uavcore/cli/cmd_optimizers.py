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
                                   "options with defaults (pass them as -O NAME=VALUE to 'solve'); for the study's "
                                   "twelve, the settings of the study preset ('-a study': the reference behaviours "
                                   "it turns on, with their reference lines) and the extra methods ('-a study+fixed': "
                                   "the corrected variants).")
    add_json(p, "the list as JSON")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    import dataclasses

    from uavcore.optim.registry import OPTIMIZERS
    from uavcore.study.method import Method
    from uavcore.study.preset import EXTRA, STUDY, VARIANTS

    rows = []
    for name in OPTIMIZERS:
        info = OPTIMIZERS[name]
        opts = {f.name: f.default for f in dataclasses.fields(info.cls)
                if f.init and f.default is not dataclasses.MISSING}
        rows.append({"name": name, "family": info.family, "batchable": info.batchable,
                     "deterministic": info.deterministic, "in_study": info.in_study,
                     "warm_start": info.cls.warm_start, "revision": info.revision,
                     "summary": info.summary, "reference": info.reference, "options": opts,
                     "study_preset": [{"option": st.option, "value": st.value, "what": st.what,
                                       "reference": st.reference} for st in STUDY.get(name, ())],
                     "variants": {v.name: v.what for v in VARIANTS.get(name, ())},
                     "extra_methods": [lab for labs in EXTRA.values() for lab in labs
                                       if Method.from_label(lab).optimizer == name]})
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
        if r["in_study"]:
            if r["study_preset"]:
                print(f"{'':15} study preset (-a study, label {r['name']}):")
                for st in r["study_preset"]:
                    print(f"{'':17} {st['option']}={json.dumps(st['value'])}: {st['what']} [{st['reference']}]")
            else:
                print(f"{'':15} study preset (-a study): the defaults (the reference's behaviour)")
            for v, what in r["variants"].items():
                print(f"{'':15} variant {r['name']}[{v}]: {what}")
            if r["extra_methods"]:
                print(f"{'':15} extra methods (-a study+fixed): {', '.join(r['extra_methods'])}")
    return 0
