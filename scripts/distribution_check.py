"""Is an optimizer's new revision the same algorithm as its previous one, in distribution?

A change that only moves the last bits of the arithmetic (our own eigensolver instead of
LAPACK's, fixed-order products instead of BLAS) makes every run of a stochastic optimizer take
another path after a few generations, so the pins change; what must not change is the
distribution of its results. This script measures that:

``run``      final best costs of one optimizer over seeds x instances x DVs (study budget
             ``3 * DV * B``), written as JSON. Run it once with the code of each revision: the
             previous revision from a checkout of its commit, e.g.
             ``PYTHONPATH=/path/to/old/checkout .venv/bin/python scripts/distribution_check.py run ...``.
``compare``  two such files cell by cell: two-sample Kolmogorov-Smirnov and Mann-Whitney U
             tests per (instance, DV), Holm's correction over the cells of one optimizer, and
             the verdict ``same`` when no cell is rejected at the family-wise level ``--alpha``.

A deliberately wrong variant (``run --option KEY=VALUE``, e.g. a halved population) run the same
way must be rejected, which shows that the test has the power to see a real change at this
number of seeds (docs/optimizers.md, "Machine-independent results", lists the measured tables).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text


def cmd_run(args: argparse.Namespace) -> int:
    import uavcore
    from uavcore import Problem, load_instance, minimize

    options = {}
    for item in args.option or []:
        key, sep, value = item.partition("=")
        if not sep:
            print(f"--option needs KEY=VALUE, got {item!r}", file=sys.stderr)
            return 2
        options[key] = _parse_value(value)
    out: dict[str, Any] = {"optimizer": args.optimizer, "options": options, "base_budget": args.base_budget,
                           "seeds": list(range(1, args.seeds + 1)), "uavcore": str(Path(uavcore.__file__).parent),
                           "cells": {}}
    t0 = time.perf_counter()
    for inst in args.instances:
        instance = load_instance(inst)
        for dv in args.dvs:
            problem = Problem(instance, dv)
            costs = []
            for seed in out["seeds"]:
                res = minimize(problem, args.optimizer, budget=3 * dv * args.base_budget, seed=seed, **options)
                costs.append(float(res.f))
            out["cells"][f"{inst}@DV{dv}"] = costs
            print(f"{args.optimizer} inst {inst} DV {dv}: {len(costs)} runs, "
                  f"{time.perf_counter() - t0:.0f} s so far", file=sys.stderr, flush=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


def _holm(pvalues: list[float]) -> list[float]:
    """Holm-adjusted p-values (step-down, monotone)."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    adj = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adj[i] = running
    return adj


def compare(a: dict[str, Any], b: dict[str, Any], alpha: float = 0.05) -> dict[str, Any]:
    """Per-cell KS and Mann-Whitney tests of the final costs in ``a`` and ``b`` (Holm over cells)."""
    from scipy import stats

    cells = [c for c in a["cells"] if c in b["cells"]]
    rows = []
    for c in cells:
        x, y = a["cells"][c], b["cells"][c]
        ks = stats.ks_2samp(x, y)
        mw = stats.mannwhitneyu(x, y, alternative="two-sided")
        rows.append({"cell": c, "n": (len(x), len(y)), "median_a": float(sorted(x)[len(x) // 2]),
                     "median_b": float(sorted(y)[len(y) // 2]), "ks_p": float(ks.pvalue), "mw_p": float(mw.pvalue)})
    ks_adj = _holm([r["ks_p"] for r in rows])
    mw_adj = _holm([r["mw_p"] for r in rows])
    for r, k, m in zip(rows, ks_adj, mw_adj):
        r["ks_p_holm"], r["mw_p_holm"] = k, m
    rejected = [r["cell"] for r in rows if r["ks_p_holm"] < alpha or r["mw_p_holm"] < alpha]
    return {"rows": rows, "rejected": rejected, "verdict": "different" if rejected else "same", "alpha": alpha}


def cmd_compare(args: argparse.Namespace) -> int:
    a = json.loads(Path(args.a).read_text())
    b = json.loads(Path(args.b).read_text())
    res = compare(a, b, args.alpha)
    print(f"{a['optimizer']} {a.get('options') or ''} vs {b['optimizer']} {b.get('options') or ''}: "
          f"B = {a['base_budget']}, {len(a['seeds'])} vs {len(b['seeds'])} seeds per cell")
    print("| cell | median A | median B | KS p (Holm) | MW p (Holm) |")
    print("|---|---:|---:|---:|---:|")
    for r in res["rows"]:
        print(f"| {r['cell']} | {r['median_a']:.1f} | {r['median_b']:.1f} | {r['ks_p']:.3f} ({r['ks_p_holm']:.3f}) "
              f"| {r['mw_p']:.3f} ({r['mw_p_holm']:.3f}) |")
    print(f"verdict at family-wise alpha = {res['alpha']}: {res['verdict']}"
          + (f" (rejected: {', '.join(res['rejected'])})" if res["rejected"] else ""))
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="final best costs over seeds x instances x DVs, as JSON")
    r.add_argument("optimizer")
    r.add_argument("-o", "--out", required=True, help="JSON file to write")
    r.add_argument("--instances", type=int, nargs="+", default=[0, 17, 40], help="suite instances (default 0 17 40)")
    r.add_argument("--dvs", type=int, nargs="+", default=[5, 10], help="waypoint counts (default 5 10)")
    r.add_argument("--seeds", type=int, default=30, help="seeds 1..N per cell (default 30)")
    r.add_argument("--base-budget", type=int, default=1000, help="B of the budget 3 * DV * B (default 1000)")
    r.add_argument("--option", action="append", metavar="KEY=VALUE", help="an optimizer option (JSON value)")
    r.set_defaults(func=cmd_run)
    c = sub.add_parser("compare", help="two run files, cell by cell")
    c.add_argument("a")
    c.add_argument("b")
    c.add_argument("--alpha", type=float, default=0.05, help="family-wise level over the cells (default 0.05)")
    c.set_defaults(func=cmd_compare)
    args = p.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
