"""Count what a per-(group, epoch) heap design of I-DTC-GL's lazy selection would visit.

Runs I-DTC-GL once and, before each lazy selection, counts the rectangles, the size groups, the
non-empty (group, epoch) buckets and the epochs, and after it the rectangles it recomputed
(docs/optimizers.md §12). Slow (``np.unique`` over the partition per iteration): about 30 s for
the default run.

    python scripts/idtcgl_buckets.py --waypoints 20 --evaluations 600000 --instance 1
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import uavcore
from uavcore import Problem
from uavcore.optim.algorithms import idtcgl
from uavcore.suite import load_instance


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--waypoints", "-n", type=int, default=20, help="DV (default 20)")
    ap.add_argument("--evaluations", "-e", type=int, default=600_000, help="budget in evaluations (default 600000)")
    ap.add_argument("--instance", "-i", type=int, default=1, help="suite index (default 1)")
    args = ap.parse_args()
    select = idtcgl.two_step_selection_lazy
    rows: list[tuple[int, int, int, int, int]] = []

    def counting(F, G, L, n, n_groups, max_level, C, dist, rt, ep, E, bests, shift):  # noqa: ANN001, ANN202
        g = G[:n].astype(np.int64)
        e = ep[:n].astype(np.int64)
        current = int(np.sum(e == E))
        sel = select(F, G, L, n, n_groups, max_level, C, dist, rt, ep, E, bests, shift)
        rows.append((n, np.unique(g).size, np.unique(g * (E + 1) + e).size, E, int(np.sum(ep[:n] == E)) - current))
        return sel

    idtcgl.two_step_selection_lazy = counting  # partition() looks it up in the module at each call
    try:
        t = time.perf_counter()
        res = uavcore.minimize(Problem(load_instance(args.instance), args.waypoints, parallel=False), "I-DTC-GL",
                               budget=args.evaluations)
        wall = time.perf_counter() - t
    finally:
        idtcgl.two_step_selection_lazy = select
    print(f"f = {res.f:.10g}, {wall:.1f} s with the counting, {len(rows)} lazy iterations")
    if not rows:
        print("the partition never reached idtcgl.LAZY_FROM: no lazy iteration")
        return
    a = np.array(rows, dtype=float)
    print("| share of the lazy iterations | rectangles | groups | buckets | epochs | recomputed |")
    print("|---|---:|---:|---:|---:|---:|")
    for q in (0.1, 0.5, 0.9):
        r = a[min(len(a) - 1, int(q * (len(a) - 1)))]
        print(f"| {q:.0%} | {r[0]:.0f} | {r[1]:.0f} | {r[2]:.0f} | {r[3]:.0f} | {r[4]:.0f} |")
    m = a.mean(axis=0)
    print(f"| mean | {m[0]:.0f} | {m[1]:.0f} | {m[2]:.0f} | | {m[4]:.0f} |")
    print(f"rectangle visits / bucket visits: {a[:, 0].sum() / a[:, 2].sum():.1f}; "
          f"recomputed in the run: {a[:, 4].sum():.0f}")


if __name__ == "__main__":
    main()
