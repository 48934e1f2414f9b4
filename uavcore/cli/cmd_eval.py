"""``uav-bench eval``: cost and breakdown of one decision vector."""

from __future__ import annotations

import argparse

from uavcore.cli._common import breakdown_lines, flag, load_vector, positional, resolve_instance


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import command

    p = command(sub, "eval", help="cost and breakdown of a decision vector",
                       example="uav-bench eval uav56-v1/07 -n 5 --x best_x.json",
                       description="Evaluate one decision vector [r1, psi1, phi1, r2, ...] (3 x waypoints values) "
                                   "on an instance with the faithful cost; prints the decoded path too.")
    positional(p, "id", help="index 0..55, id like uav56-v1/07, or an instance .npz file")
    flag(p, "--waypoints", type=int, required=True, help="number of waypoints n (dimension 3n)")
    flag(p, "--x", required=True,
         help="file with the vector: .npy, a .json list or the result JSON of 'solve --json', or text")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from uavcore.model.problem import Problem

    inst = resolve_instance(args.id)
    prob = Problem(inst, args.waypoints)
    x = load_vector(args.x)
    if x.size != prob.dim:
        msg = f"the vector has {x.size} values; {args.waypoints} waypoints need {prob.dim}"
        raise ValueError(msg)
    terms = prob.breakdown(x)[0]
    f = prob.cost(x)
    n = int(prob.collisions(x)[0])
    verdict = "feasible" if n == 0 else (f"{n} collision(s)" if n > 0 else "not a finite vector")
    print(f"{prob.name}: cost {f:.6f} ({verdict})")
    print("\n".join(breakdown_lines(terms, prob.options.weights)))
    outside = (x < prob.lower) | (x > prob.upper)
    if outside.any():
        print(f"  note: {int(outside.sum())} value(s) lie outside the bounds")
    print("path (x, y, z_abs):")
    for i, (px, py, pz) in enumerate(prob.decode(x)):
        print(f"  {i:2d}: {px:9.3f} {py:9.3f} {pz:9.3f}")
    return 0
