"""``uav-bench solve``: run one registered optimizer on one suite instance, print the result, write a PNG."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import add_json, add_option, command, flag, positional

    p = command(
        sub, "solve",
        example="uav-bench solve uav56-v1/07 -a LSHADE -n 10 -B 1000 --seed 3 -O pop_size=50 -o out/s.png",
        help="run one optimizer on one instance and plot the path and convergence",
        description="Run a registered optimizer on a suite instance (or an instance .npz) with "
                    "budget = 3 * waypoints * budget-base evaluations, print the result and its cost "
                    "breakdown, and write a PNG of the path (top and 3-D views) and the convergence curve.")
    positional(p, "instance", help="suite id ('uav56-v1/07'), index (7) or .npz instance file")
    flag(p, "--waypoints", type=int, default=10, help="number of waypoints DV (default: %(default)s)")
    flag(p, "--optimizer", default="DE", help="registry name, see 'uav-bench optimizers' "
                                                 "(default: %(default)s)")
    flag(p, "--budget-base", type=int, default=1000,
         help="B; the budget is 3 * n * B evaluations (default: %(default)s)")
    flag(p, "--seed", type=int, default=1, help="random seed (default: %(default)s)")
    flag(p, "--time-limit", type=float, default=None, help="optional wall-time limit in seconds")
    add_option(p, help="optimizer option (JSON value), repeatable, e.g. -O pop_size=50 -O mode=sync")
    flag(p, "--out", default=None,
         help="PNG path (default: out/solve/<instance>_<optimizer>_DV<n>_s<seed>.png)")
    add_json(p, "the result as JSON")
    flag(p, "--seed-route", action="store_true",
         help="warm-start from threat-free routes of the decision space, the terrain-aware one and the "
              "route oracle's shortest (see docs/route-oracle.md); their evaluations count in the budget")
    flag(p, "--x0", default=None, metavar="FILE",
         help="warm start: a result JSON written by --json (its best x), or a .npy/.txt array of "
              "one point or k points (k x 3n), inside the box; continues an earlier run")
    p.set_defaults(func=_run)


def load_start_points(path: str) -> Any:
    """Start points from a result JSON (its ``x``), a ``.npy`` file or a whitespace text file.

    Raises:
        InvalidOptionError: the file is missing or holds no usable array.
    """
    import numpy as np

    from uavcore.errors import InvalidOptionError

    f = Path(path)
    if not f.is_file():
        msg = f"--x0: no such file {path!r}"
        raise InvalidOptionError(msg)
    try:
        if f.suffix == ".json":
            data = json.loads(f.read_text())
            if not isinstance(data, dict) or "x" not in data:
                msg = f"--x0: {path!r} is JSON but has no 'x' (expected a result written by --json)"
                raise InvalidOptionError(msg)
            return np.asarray(data["x"], dtype=np.float64)
        if f.suffix == ".npy":
            return np.load(f, allow_pickle=False)
        return np.loadtxt(f, dtype=np.float64, ndmin=1)
    except (ValueError, OSError) as exc:
        if isinstance(exc, InvalidOptionError):
            raise
        msg = f"--x0: cannot read an array from {path!r}: {exc}"
        raise InvalidOptionError(msg) from None


def _run(args: argparse.Namespace) -> int:
    from uavcore.cli._common import breakdown_lines, resolve_instance
    from uavcore.errors import BudgetError, InvalidOptionError
    from uavcore.model.problem import Problem
    from uavcore.optim.registry import OPTIMIZERS, make_optimizer
    from uavcore.plots import plot_paths
    from uavcore.route.seed import seeded_start
    from uavcore.study.protocol import study_budget

    if args.budget_base < 1:
        msg = f"--budget-base must be >= 1, got {args.budget_base}"
        raise BudgetError(msg)
    if args.waypoints < 1:
        msg = f"--waypoints must be >= 1, got {args.waypoints}"
        raise InvalidOptionError(msg)
    info = OPTIMIZERS[args.optimizer]
    opt = make_optimizer(info.name, **dict(args.option))
    inst = resolve_instance(args.instance)
    prob = Problem(inst, args.waypoints)
    budget = study_budget(args.waypoints, args.budget_base)
    x0 = load_start_points(args.x0) if args.x0 else None
    x0 = seeded_start(prob, args.seed_route, x0)  # route oracle warm start (docs/route-oracle.md), in the budget
    res = opt.minimize(prob, budget, args.seed, time_limit=args.time_limit, x0=x0)
    print(res)
    print(f"  options: {json.dumps(res.options)}")
    print(f"  collisions: {res.extra.get('collisions')} (feasible means none: no threat within R + D of the path)")
    if "breakdown" in res.extra:
        print("cost breakdown (unweighted x weight):")
        print("\n".join(breakdown_lines(res.extra["breakdown"], prob.options.weights)))
    out = Path(args.out) if args.out else (
        Path("out/solve") / f"{inst.id.replace('/', '_')}_{res.optimizer}_DV{args.waypoints}_s{args.seed}.png")
    if res.nfev > 0 and res.x is not None:
        plot_paths(inst, prob.decode(res.x), [f"{res.optimizer} f={res.f:.1f}"], out=out,
                   title=f"{inst.id}, {res.optimizer}, DV {args.waypoints}, {res.nfev} evaluations",
                   history=res.history)
        print(f"wrote {out}")
    if args.json:
        from uavcore.cli._common import write_json

        write_json(args.json, json.dumps(res.to_dict(), indent=1))
    return 0
