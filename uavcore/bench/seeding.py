"""Benchmark of route-seeded planning (docs/route-oracle.md): the study's optimizers with and without the route
oracle's warm start, in the faithful encoding and in the extended ``free_heading`` encoding.

Each run is ``minimize(Problem(instance, DV, options), optimizer, budget=3 DV B, seed, x0=seeded_start(...))``;
a line of JSON per run records the cost, whether the path is threat-free (collision count 0), the
oracle's answers and the wall time. :func:`summarise` turns the lines into the table of
``docs/route-oracle.md``.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from uavcore.bench.jsonl import done_keys
from uavcore.model.options import PLANNER_J_PEN
from uavcore.study.protocol import study_budget

__all__ = ["CONFIGS", "NODE_J_PEN", "run_seeding_benchmark", "summarise"]

NODE_J_PEN = PLANNER_J_PEN
"""The node's collision penalty in the "node" configuration (:data:`uavcore.model.options.PLANNER_J_PEN`).
Costs are reported with the faithful cost (``J_pen = 1e4``) of the same path, so configurations compare."""

CONFIGS = {
    "faithful": {"free_heading": False, "seed_route": False},
    "faithful+seed": {"free_heading": False, "seed_route": True},
    "free+seed": {"free_heading": True, "seed_route": True},
    "free": {"free_heading": True, "seed_route": False},
    "node": {"free_heading": True, "seed_route": True, "j_pen": NODE_J_PEN},
}
"""Encoding and seeding of each benchmark configuration."""


def run_seeding_benchmark(out: str | Path, *, dvs: Sequence[int] = (10,), budget_base: int = 1000,
                          optimizers: Sequence[str] = ("EA4eig",), configs: Sequence[str] = ("faithful",),
                          seeds: Sequence[int] = (1, 2, 3), instances: Iterable[int] = range(56)) -> Path:
    """Run every (DV, instance, config, optimizer, seed) and append one JSON line each to ``out``.

    Lines already in ``out`` (same key) are skipped, so an interrupted run resumes.
    """
    import uavcore
    from uavcore.route.seed import oracle_report, seeded_start

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = done_keys(out, ("dv", "instance", "config", "optimizer", "seed"))
    with out.open("a") as fh:
        for dv in dvs:
            for i in instances:
                inst = uavcore.load_instance(i)
                for cfg in configs:
                    c = CONFIGS[cfg]
                    prob = uavcore.Problem(inst, dv, uavcore.ModelOptions(free_heading=c["free_heading"],
                                                                          j_pen=c.get("j_pen")))
                    faithful = uavcore.Problem(inst, dv)
                    t = time.perf_counter()
                    rep = oracle_report(prob)
                    t_oracle = time.perf_counter() - t
                    for name in optimizers:
                        for s in seeds:
                            if (dv, i, cfg, name, s) in done:
                                continue
                            t = time.perf_counter()
                            res = uavcore.minimize(prob, name, budget=study_budget(dv, budget_base), seed=s,
                                                   x0=seeded_start(prob, c["seed_route"]))
                            wall = time.perf_counter() - t
                            n_coll = int(prob.collisions(res.x)[0])
                            fh.write(json.dumps({
                                "dv": dv, "instance": i, "threats": inst.n_threats, "config": cfg,
                                "optimizer": name, "seed": s, "f": faithful.cost(res.x), "f_run": res.f,
                                "nfev": res.nfev,
                                "budget": study_budget(dv, budget_base), "collisions": n_coll, "wall": wall,
                                "oracle_wall": t_oracle, "planar": rep["planar_RD"]["status"],
                                "decision": rep["decision_RD"]["status"],
                            }) + "\n")
                            fh.flush()
    return out


def summarise(path: str | Path, dv: int, seeds: Sequence[int] | None = None) -> list[dict[str, Any]]:
    """Per (config, optimizer) at ``dv``: runs, threat-free runs, instances threat-free in every seed /
    in some seed, instances where the oracle found a route in that decision space and among them those
    not threat-free in every seed (misses), and the median faithful cost (``J_pen = 1e4``) of the
    paths found."""
    rows: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for line in Path(path).read_text().splitlines():
        d = json.loads(line)
        if d["dv"] == dv and (seeds is None or d["seed"] in seeds):
            rows.setdefault((d["config"], d["optimizer"]), []).append(d)
    table = []
    for (cfg, name), rs in sorted(rows.items()):
        by_inst: dict[int, list[dict[str, Any]]] = {}
        for r in rs:
            by_inst.setdefault(r["instance"], []).append(r)
        all_free = [i for i, v in by_inst.items() if all(r["collisions"] == 0 for r in v)]
        some_free = [i for i, v in by_inst.items() if any(r["collisions"] == 0 for r in v)]
        oracle_yes = [i for i, v in by_inst.items() if v[0]["decision"] == "exists"]
        planar_yes = [i for i, v in by_inst.items() if v[0]["planar"] == "exists"]
        table.append({
            "config": cfg, "optimizer": name, "instances": len(by_inst), "runs": len(rs),
            "threat_free_runs": sum(r["collisions"] == 0 for r in rs),
            "instances_free_all_seeds": len(all_free), "instances_free_some_seed": len(some_free),
            "oracle_decision_exists": len(oracle_yes), "planar_exists": len(planar_yes),
            "misses_vs_oracle": sorted(set(oracle_yes) - set(all_free)),
            "misses_vs_planar": sorted(set(planar_yes) - set(all_free)),
            "median_f": statistics.median(r["f"] for r in rs),
            "mean_wall": statistics.fmean(r["wall"] for r in rs),
            "max_nfev_over_budget": max(r["nfev"] - r["budget"] for r in rs),
        })
    return table


def format_summary(table: list[dict[str, Any]], dv: int) -> str:
    """Markdown table of :func:`summarise`."""
    lines = ["| DV | config | optimizer | instances threat-free (every seed) | threat-free runs | oracle: route in "
             "this decision space | misses vs oracle | misses vs plane | median cost | mean wall s |",
             "|---|---|---|---:|---:|---:|---|---|---:|---:|"]
    for t in table:
        lines.append(f"| {dv} | {t['config']} | {t['optimizer']} | "
                     f"{t['instances_free_all_seeds']} / {t['instances']} | "
                     f"{t['threat_free_runs']} / {t['runs']} | {t['oracle_decision_exists']} | "
                     f"{', '.join(map(str, t['misses_vs_oracle'])) or '—'} | "
                     f"{len(t['misses_vs_planar'])} | {t['median_f']:.0f} | {t['mean_wall']:.2f} |")
    return "\n".join(lines)
