"""``uav-bench demo``: plan on the default instance, print the breakdown, write a PNG."""

from __future__ import annotations

import argparse
from pathlib import Path

from uavcore.cli._common import flag


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import command

    p = command(sub, "demo", help="plan one path on the default instance (no ROS)",
                       example="uav-bench demo -a DE -n 10 -B 1000 -o out/demo",
                       description="Plan one path on the default suite instance with a registered optimizer, "
                                   "print the result and cost breakdown, and write a PNG of the path.")
    flag(p, "--instance", default="uav56-v1/00", help="suite id/index or .npz file (default: %(default)s)")
    flag(p, "--waypoints", type=int, default=10, help="waypoints (default: %(default)s)")
    flag(p, "--optimizer", default="DE", help="registry name (default: %(default)s)")
    flag(p, "--budget-base", type=int, default=1000, help="B; budget = 3 * n * B (default: %(default)s)")
    flag(p, "--seed", type=int, default=1, help="seed (default: %(default)s)")
    flag(p, "--out", default="out/demo", help="output folder (default: %(default)s)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.cli._common import breakdown_lines, resolve_instance
    from uavcore.model.problem import Problem
    from uavcore.optim.registry import minimize
    from uavcore.plots import plot_paths
    from uavcore.study.protocol import study_budget

    inst = resolve_instance(args.instance)
    prob = Problem(inst, args.waypoints)
    budget = study_budget(args.waypoints, args.budget_base)
    res = minimize(prob, args.optimizer, budget=budget, seed=args.seed)
    print(res)
    print("cost breakdown (unweighted x weight):")
    print("\n".join(breakdown_lines(res.extra.get("breakdown"), prob.options.weights)))
    out = Path(args.out)
    png = out / f"{inst.id.replace('/', '_')}_{res.optimizer}_DV{args.waypoints}.png"
    plot_paths(inst, prob.decode(res.x), [f"{res.optimizer} f={res.f:.1f}"], out=png,
               title=f"{inst.id}, {res.optimizer}, DV {args.waypoints}, {res.nfev} evaluations",
               history=res.history)
    print(f"wrote {png}")
    return 0
