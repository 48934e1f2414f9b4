"""``uav-bench instances list|show|plot|generate``."""

from __future__ import annotations

import argparse
import json

from uavcore.cli._common import flag, positional, resolve_instance


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import add_json, command

    p = command(sub, "instances", example="uav-bench instances plot uav56-v1/07 -o out/i07.png",
                help="list, show, plot or pre-generate the 56 suite instances",
                       description="The 56-instance suite (28 McClure terrains x {15, 30} threats). "
                                   "Instances are generated on first use and cached.")
    s = p.add_subparsers(dest="action", metavar="ACTION")
    s.required = True
    ls = command(s, "list", help="one line per instance (generates missing ones)",
                 description="One line per suite instance (generates missing ones).",
                 example="uav-bench instances list --json out/suite.json")
    add_json(ls, "the table as JSON")
    flag(ls, "--oracle", type=int, default=None, metavar="DV",
         help="add the route oracle's answers at this DV: threat-free route in the plane / in the "
              "faithful decision space / in the extended free-heading one (cached with the suite)")
    ls.set_defaults(func=_list)
    sh = command(s, "show", help="details of one instance", description="Details of one instance.",
                 example="uav-bench instances show uav56-v1/07")
    positional(sh, "id", help="index 0..55, id like uav56-v1/07, or an instance .npz file")
    flag(sh, "--waypoints", type=int, default=10, help="DV of the route oracle (default: %(default)s)")
    sh.set_defaults(func=_show)
    pl = command(s, "plot", help="terrain, threats, start/goal: top view and 3-D view",
                 description="Terrain, threats, start and goal: top view and 3-D view as a PNG.",
                 example="uav-bench instances plot 7 -o out/i07.png")
    positional(pl, "id", help="index 0..55, id like uav56-v1/07, or an instance .npz file")
    flag(pl, "--out", default=None, help="PNG file (default: <id>.png)")
    pl.set_defaults(func=_plot)
    ge = command(s, "generate", help="generate and cache the whole suite (both cores)",
                 description="Generate and cache the whole suite.", example="uav-bench instances generate -j 2")
    flag(ge, "--workers", type=int, default=None, help="processes (default: all cores)")
    ge.set_defaults(func=_generate)
    sv = command(s, "save", help="save an instance as one compressed .npz file",
                 description="Save an instance as one compressed .npz file (usable wherever an instance is asked).",
                 example="uav-bench instances save 7 -o out/i07.npz")
    positional(sv, "id")
    flag(sv, "--out", required=True)
    sv.set_defaults(func=_save)


def _list(args: argparse.Namespace) -> int:
    from uavcore.suite import generate_suite, suite_table

    generate_suite(progress=True)
    rows = suite_table()
    if args.oracle is not None:  # route oracle (uavcore.route)
        from uavcore.route.seed import oracle_summary
        from uavcore.suite import load_instance

        for r in rows:
            r["oracle"] = oracle_summary(load_instance(r["id"]), args.oracle)
    if args.json:
        from uavcore.cli._common import write_json

        write_json(args.json, json.dumps(rows, indent=1))
        return 0
    print(f"{'id':<14}{'terr':>5}{'thr':>5}{'r0':>9}{'rr':>9}{'H min':>9}{'H max':>9}  start -> goal")
    for r in rows:
        print(f"{r['id']:<14}{r['terrain']:>5}{r['threats']:>5}{r['r0']:>9.1f}{r['rr']:>9.1f}"
              f"{r['H_min']:>9.1f}{r['H_max']:>9.1f}  {r['start']} -> {r['goal']}"
              + (f"  route plane/cone/free: {'/'.join(r['oracle'].values())}" if "oracle" in r else ""))
    return 0


def _show(args: argparse.Namespace) -> int:
    inst = resolve_instance(args.id)
    meta = inst.metadata()
    print(f"id:          {inst.id}")
    print(f"map:         {inst.rows} x {inst.cols} cells, resolution {inst.resolution} m/cell")
    print(f"terrain:     min {inst.H.min():.2f}, max {inst.H.max():.2f}, mean {inst.H.mean():.2f}")
    print(f"start/goal:  {inst.start.tolist()} -> {inst.goal.tolist()} (z relative)")
    print(f"band:        z in [{inst.zmin}, {inst.zmax}] above terrain; D = {inst.drone_size}, "
          f"S = {inst.danger_dist}, J_pen = {inst.j_pen}")
    print(f"threats:     {inst.n_threats} ([x, y, z_base, R])")
    for i, t in enumerate(inst.threats):
        print(f"  {i:2d}: {t.tolist()}")
    print(f"provenance:  {json.dumps(inst.provenance)}")
    print(f"digest:      {meta['digest']}")
    from uavcore.route.seed import oracle_lines

    print("route oracle (threat-free = distance >= R + D from every threat):")
    print("\n".join(oracle_lines(inst, args.waypoints)))
    return 0


def _plot(args: argparse.Namespace) -> int:
    from uavcore.plots import plot_instance

    inst = resolve_instance(args.id)
    out = args.out or f"{inst.id.replace('/', '_')}.png"
    plot_instance(inst, out)
    print(f"wrote {out}")
    return 0


def _generate(args: argparse.Namespace) -> int:
    import time

    from uavcore.suite import cache_dir, generate_suite

    t = time.perf_counter()
    generate_suite(workers=args.workers, progress=True)
    print(f"suite ready in {cache_dir()} ({time.perf_counter() - t:.1f} s)")
    return 0


def _save(args: argparse.Namespace) -> int:
    inst = resolve_instance(args.id)
    print(f"wrote {inst.save(args.out)}")
    return 0
