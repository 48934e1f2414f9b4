"""How the route oracle's time grows with the number of threats (docs/route-oracle.md).

Scenes of many small threats, the kind a perception stack produces: the default instance's map,
start and goal with ``n`` random discs (radius uniform in ``[3, 10]`` cells, centres uniform over
the map, none covering the start or the goal with its danger zone). For each scene
:func:`run_oracle_scale` times :func:`uavcore.route.seed.oracle_report` at one DV with the default
options: once cold (the per-scene index cleared first) and once warm (the same scene again, a new
request). A benchmark, not a test: it prints a table and asserts nothing.

    python -m uavcore.bench.oracle_scale                 # 100 / 1 000 / 10 000 threats at DV 10
    python -m uavcore.bench.oracle_scale -n 100,1000 --dv 5 --seeds 0,1
    python -m uavcore.bench.oracle_scale -n 10000 --radius 1,3 --latency   # stop requests
"""

from __future__ import annotations

import argparse
import inspect
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from uavcore.model.instance import Instance

__all__ = ["format_table", "run_oracle_scale", "scale_scene", "stop_latency"]


def scale_scene(n_threats: int, seed: int = 0, radius: tuple[float, float] = (3.0, 10.0),
                base: Instance | None = None) -> Instance:
    """The base instance (default: the suite's default instance) with ``n_threats`` random small
    threats instead of its own, reproducible from ``seed``."""
    if base is None:
        import uavcore

        base = uavcore.load_instance(uavcore.DEFAULT_INSTANCE)
    rng = np.random.default_rng(seed)
    xmin, xmax, ymin, ymax = base.limits
    keep = float(base.drone_size + base.danger_dist + 1.0)
    rows: list[np.ndarray] = []
    while len(rows) < n_threats:
        m = 2 * (n_threats - len(rows)) + 16
        c = np.column_stack([rng.uniform(xmin, xmax, m), rng.uniform(ymin, ymax, m)])
        r = rng.uniform(radius[0], radius[1], m)
        ok = np.ones(m, dtype=bool)
        for p in (base.start[:2], base.goal[:2]):
            ok &= np.hypot(c[:, 0] - p[0], c[:, 1] - p[1]) > r + keep
        for (x, y), rad in zip(c[ok], r[ok], strict=True):
            rows.append(np.array([x, y, base.terrain_at(x, y), rad]))
    threats = np.array(rows[:n_threats]).reshape(-1, 4)
    return base.with_changes(threats=threats, threat_heights=None, id=f"scale-{n_threats}-s{seed}")


def _statuses(rep: dict[str, Any]) -> str:
    return "/".join(str(rep[k]["status"]) for k in ("planar_RD", "decision_RD", "planar_S", "decision_S"))


def run_oracle_scale(counts: Sequence[int] = (100, 1000, 10000), dv: int = 10, seeds: Sequence[int] = (0,),
                     free_heading: bool = False, radius: tuple[float, float] = (3.0, 10.0)) -> list[dict[str, Any]]:
    """Time :func:`~uavcore.route.seed.oracle_report` (not cached on disk) on :func:`scale_scene` scenes.

    Returns one row per (count, seed): ``threats``, ``seed``, ``cold`` (seconds, the per-scene
    index built in the call), ``warm`` (seconds, the same scene again), ``cold_cpu`` / ``warm_cpu``
    (the same in CPU seconds of the thread: what one core spends, also on a loaded machine),
    ``answers`` (the statuses
    ``planar_RD/decision_RD/planar_S/decision_S``) and, when the oracle reports them, the seconds per
    stage of the cold call (``stages``).
    """
    import uavcore
    from uavcore.route import seed as route_seed_mod

    try:
        from uavcore.route.index import clear_scene_cache
    except ImportError:  # an oracle without the per-scene index (for before/after comparisons)
        clear_scene_cache = None
    # every call computes (no in-memory memo of whole reports, where the oracle has one)
    no_memo = {"memo": False} if "memo" in inspect.signature(route_seed_mod.oracle_report).parameters else {}
    # compile (or load) the kernels outside the timings
    try:
        from uavcore.route.oracle import warm_up
    except ImportError:  # an older oracle: small scenes through its kernels
        for n in (50, 3000):
            route_seed_mod.oracle_report(uavcore.Problem(scale_scene(n, 99, radius), dv), cache=False)
    else:
        warm_up()
    rows = []
    for n in counts:
        for s in seeds:
            inst = scale_scene(n, s, radius)
            prob = uavcore.Problem(inst, dv, uavcore.ModelOptions(free_heading=free_heading))
            if clear_scene_cache is not None:
                clear_scene_cache()
            t, c = time.perf_counter(), time.thread_time()
            rep = route_seed_mod.oracle_report(prob, cache=False, **no_memo)
            cold, cold_cpu = time.perf_counter() - t, time.thread_time() - c
            t, c = time.perf_counter(), time.thread_time()
            route_seed_mod.oracle_report(uavcore.Problem(inst, dv, prob.options), cache=False, **no_memo)
            warm, warm_cpu = time.perf_counter() - t, time.thread_time() - c
            rows.append({"threats": n, "seed": s, "dv": dv, "radius": list(radius), "cold": cold, "warm": warm,
                         "cold_cpu": cold_cpu, "warm_cpu": warm_cpu, "answers": _statuses(rep),
                         "stages": rep.get("seconds", {})})
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of :func:`run_oracle_scale`, with the growth exponent between successive counts
    (``log(t2 / t1) / log(n2 / n1)`` of the cold times)."""
    lines = ["| threats | seed | DV | cold s (CPU s) | warm s (CPU s) | growth (cold CPU) "
             "| answers planar_RD/decision_RD/planar_S/decision_S |",
             "|---:|---:|---:|---:|---:|---:|---|"]
    prev: dict[int, tuple[int, float]] = {}
    for r in rows:
        g = ""
        if r["seed"] in prev:
            n0, t0 = prev[r["seed"]]
            if n0 != r["threats"] and t0 > 0:
                g = f"{np.log(r['cold_cpu'] / t0) / np.log(r['threats'] / n0):.2f}"
        prev[r["seed"]] = (r["threats"], r["cold_cpu"])
        lines.append(f"| {r['threats']} | {r['seed']} | {r['dv']} | {r['cold']:.3f} ({r['cold_cpu']:.3f}) | "
                     f"{r['warm']:.3f} ({r['warm_cpu']:.3f}) | {g} | {r['answers']} |")
    return "\n".join(lines)


def stop_latency(n_threats: int = 10000, dv: int = 10, free_heading: bool = True,
                 radius: tuple[float, float] = (1.0, 3.0), polls: Sequence[int] = (1, 2, 5, 10, 20, 50, 100, 200),
                 seed: int = 1) -> list[dict[str, Any]]:
    """How soon a stop request takes effect: :func:`~uavcore.route.seed.oracle_report` on a
    :func:`scale_scene` scene with ``should_stop`` answering yes from its ``k``-th call on, for each
    ``k`` in ``polls``. Returns per ``k``: the wall and thread-CPU seconds from the first yes to the
    return, the part that was stopped and the stage it was in (``""`` when the run ended first)."""
    import uavcore
    from uavcore.route.oracle import warm_up
    from uavcore.route.seed import oracle_report

    warm_up()
    prob = uavcore.Problem(scale_scene(n_threats, seed, radius), dv, uavcore.ModelOptions(free_heading=free_heading))
    out = []
    for k in polls:
        seen: dict[str, float] = {}
        calls = [0]

        def flag(k: int = k, seen: dict[str, float] = seen, calls: list[int] = calls) -> bool:
            calls[0] += 1
            if calls[0] >= k and not seen:
                seen["wall"], seen["cpu"] = time.perf_counter(), time.thread_time()
            return calls[0] >= k

        t0 = time.perf_counter()
        rep = oracle_report(prob, cache=False, memo=False, should_stop=flag)
        part = next((p for p in ("planar_RD", "decision_RD", "planar_S", "decision_S")
                     if rep[p]["status"] == "stopped"), "")
        reason = rep[part]["reason"] if part else ""
        stage = reason.split("in stage ")[-1].strip("'") if "in stage " in reason else ""
        out.append({"k": k, "run_s": time.perf_counter() - t0, "part": part, "stage": stage,
                    "latency_s": time.perf_counter() - seen["wall"] if seen else None,
                    "latency_cpu_s": time.thread_time() - seen["cpu"] if seen else None})
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: print the table."""
    ap = argparse.ArgumentParser(prog="python -m uavcore.bench.oracle_scale", description=__doc__.split("\n")[0])
    ap.add_argument("-n", "--counts", default="100,1000,10000", help="threat counts, comma-separated")
    ap.add_argument("--dv", type=int, default=10)
    ap.add_argument("--seeds", default="0", help="scene seeds, comma-separated")
    ap.add_argument("--free-heading", action="store_true", help="the extended encoding (the node's default)")
    ap.add_argument("--radius", default="3,10", help="threat radius range in cells (default 3,10)")
    ap.add_argument("--stages", action="store_true", help="also print the seconds per stage of each cold call")
    ap.add_argument("--latency", action="store_true",
                    help="instead: how soon a stop request ends the oracle on the first count's scene "
                         "(the node's encoding unless --dv/--radius say otherwise)")
    a = ap.parse_args(argv)
    lo, hi = (float(v) for v in a.radius.split(","))
    if a.latency:
        print("| stop at check | part | stage | latency s (thread CPU s) | run s |")
        print("|---:|---|---|---:|---:|")
        for r in stop_latency(int(a.counts.split(",")[0]), a.dv, True, (lo, hi)):
            lat = "finished first" if r["latency_s"] is None else f"{r['latency_s']:.4f} ({r['latency_cpu_s']:.4f})"
            print(f"| {r['k']} | {r['part'] or '-'} | {r['stage'] or '-'} | {lat} | {r['run_s']:.3f} |")
        return 0
    rows = run_oracle_scale([int(v) for v in a.counts.split(",")], a.dv, [int(v) for v in a.seeds.split(",")],
                            a.free_heading, (lo, hi))
    print(format_table(rows))
    if a.stages:
        for r in rows:
            print(r["threats"], r["seed"], {k: round(v, 4) for k, v in r["stages"].items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
