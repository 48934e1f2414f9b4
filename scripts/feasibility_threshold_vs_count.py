"""Feasibility by the old threshold (f < J_pen) vs the collision count, on fresh B = 1e3, DV 5 runs.

The runs of the docs/results-dv5.md table (the study's twelve optimizers and RS on uav56-v1/02,
/10, /20, seeds 0-4; the same runs, bit for bit) plus RS and DE (seed 0) on the other 53 suite
instances. One JSON line per run, then a summary line with the runs where the two verdicts differ.
About 3 minutes on the 2-core development machine:

    nice .venv/bin/python scripts/feasibility_threshold_vs_count.py > out/feas_compare.log
"""
import json
import time

import uavcore
from uavcore.model.problem import Problem

rows = []
t0 = time.time()
opts = sorted(uavcore.OPTIMIZERS)
plan = [(o, i, s) for i in (2, 10, 20) for o in opts for s in range(5)]
plan += [(o, i, 0) for i in range(56) for o in ("RS", "DE") if i not in (2, 10, 20)]
for o, i, s in plan:
    inst = uavcore.load_instance(i)
    prob = Problem(inst, 5, parallel=False)
    res = uavcore.minimize(prob, o, budget=3 * 5 * 1000, seed=s)
    rows.append({"opt": o, "inst": i, "seed": s, "f": res.f, "collisions": res.extra["collisions"],
                 "threshold": bool(res.f < prob.j_pen), "count": res.extra["collisions"] == 0})
    print(json.dumps(rows[-1]), flush=True)
diff = [r for r in rows if r["threshold"] != r["count"]]
print(json.dumps({"runs": len(rows), "differ": diff, "seconds": time.time() - t0,
                  "max_f_collision_free": max((r["f"] for r in rows if r["count"]), default=None),
                  "min_f_colliding": min((r["f"] for r in rows if not r["count"]), default=None)}), flush=True)
