"""The node's planner against what a Python user would pick instead (docs/route-oracle.md).

Peers (optional extra ``peers``: ``pip install 'uav-planner[peers]'``): pycma's IPOP-CMA-ES,
nevergrad's NGOpt and TwoPointsDE, pymoo's DE and GA, scipy's differential evolution and dual
annealing. Each sees the same :class:`uavcore.Problem` through :class:`BudgetedObjective`: the
box is scaled to ``[0, 1]^dim``, every row evaluated is counted, and rows beyond the budget are
refused (the peer is stopped by :class:`BudgetSpent`), so every method gets exactly the same
number of evaluations; the result of a run is the best row the wrapper saw. The study's optimizers
and the node's default (extended ``free_heading`` encoding plus route seeding) run through
``uavcore.minimize`` with the same budget and seeds.

:func:`peer_table` ranks the methods per instance by their mean cost over seeds and reports the
mean rank (overall and per instance class: some method found a threat-free path / none did), the
mean relative error to the best cost found on the instance (classes are decided by the methods other
than ``node-default``), the threat-free fraction of the runs
(collision count 0) and the mean wall time.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.bench.jsonl import done_keys
from uavcore.model.options import PLANNER_J_PEN

__all__ = ["PEERS", "STUDY", "BudgetSpent", "BudgetedObjective", "peer_table", "run_method", "run_peer_benchmark"]


class BudgetSpent(Exception):
    """Raised inside a peer when its evaluation budget is used up."""


class BudgetedObjective:
    """``problem`` seen in the unit box, counting rows and refusing those beyond ``budget``."""

    def __init__(self, problem, budget: int) -> None:
        self.problem = problem
        self.budget = int(budget)
        self.lo = np.asarray(problem.lower, dtype=np.float64)
        self.span = np.asarray(problem.upper, dtype=np.float64) - self.lo
        self.nfev = 0
        self.best_f = math.inf
        self.best_x: np.ndarray | None = None

    def batch(self, U: np.ndarray) -> np.ndarray:
        """Costs of the rows of ``U`` (unit box); raises :class:`BudgetSpent` once the budget is used."""
        U = np.atleast_2d(np.asarray(U, dtype=np.float64))
        left = self.budget - self.nfev
        if left <= 0:
            raise BudgetSpent
        take = U[:left]
        X = self.lo + np.clip(take, 0.0, 1.0) * self.span
        f = np.asarray(self.problem.evaluate(X), dtype=np.float64)
        self.nfev += len(take)
        i = int(np.argmin(f))
        if f[i] < self.best_f:
            self.best_f, self.best_x = float(f[i]), X[i].copy()
        if len(take) < len(U):
            raise BudgetSpent
        return f

    def one(self, u: np.ndarray) -> float:
        """Cost of one point (unit box)."""
        return float(self.batch(np.asarray(u)[None, :])[0])


def _pycma(obj: BudgetedObjective, seed: int) -> None:
    import cma

    d = obj.problem.dim
    opts = {"bounds": [0.0, 1.0], "seed": seed, "verbose": -9, "maxfevals": obj.budget}
    cma.fmin2(None, np.full(d, 0.5), 0.3, opts, restarts=9, incpopsize=2,
              parallel_objective=lambda X: obj.batch(np.array(X)).tolist())


def _nevergrad(name: str) -> Callable[[BudgetedObjective, int], None]:
    def run(obj: BudgetedObjective, seed: int) -> None:
        import nevergrad as ng

        param = ng.p.Array(shape=(obj.problem.dim,), lower=0.0, upper=1.0)
        param.random_state = np.random.RandomState(seed)
        opt = ng.optimizers.registry[name](parametrization=param, budget=obj.budget, num_workers=1)
        for _ in range(obj.budget):
            cand = opt.ask()
            opt.tell(cand, obj.one(cand.value))

    return run


def _pymoo(kind: str) -> Callable[[BudgetedObjective, int], None]:
    def run(obj: BudgetedObjective, seed: int) -> None:
        from pymoo.core.problem import Problem as MooProblem
        from pymoo.optimize import minimize

        class P(MooProblem):
            def __init__(self) -> None:
                super().__init__(n_var=obj.problem.dim, n_obj=1, xl=0.0, xu=1.0)

            def _evaluate(self, X: np.ndarray, out: dict, *args: Any, **kwargs: Any) -> None:
                out["F"] = obj.batch(X)[:, None]

        if kind == "DE":
            from pymoo.algorithms.soo.nonconvex.de import DE as Alg
        else:
            from pymoo.algorithms.soo.nonconvex.ga import GA as Alg
        minimize(P(), Alg(), ("n_evals", obj.budget + 10**6), seed=seed, verbose=False)

    return run


def _scipy_de(obj: BudgetedObjective, seed: int) -> None:
    from scipy.optimize import differential_evolution

    d = obj.problem.dim
    differential_evolution(lambda U: obj.batch(np.asarray(U).T), [(0.0, 1.0)] * d, seed=seed, maxiter=10**6,
                           vectorized=True, updating="deferred", polish=False, tol=0.0, atol=0.0)


def _scipy_da(obj: BudgetedObjective, seed: int) -> None:
    from scipy.optimize import dual_annealing

    d = obj.problem.dim
    dual_annealing(obj.one, [(0.0, 1.0)] * d, seed=seed, maxfun=10**9, maxiter=10**9)


PEERS: dict[str, Callable[[BudgetedObjective, int], None]] = {
    "pycma-IPOP": _pycma,
    "ng-NGOpt": _nevergrad("NGOpt"),
    "ng-TwoPointsDE": _nevergrad("TwoPointsDE"),
    "pymoo-DE": _pymoo("DE"),
    "pymoo-GA": _pymoo("GA"),
    "scipy-DE": _scipy_de,
    "scipy-DA": _scipy_da,
}
"""Peer methods: name -> runner(objective, seed). Each runs until the budget stops it."""

STUDY = {
    "EA4eig": ("EA4eig", False, False),
    "DE": ("DE", False, False),
    "node-default": (None, True, True),
}
NODE_J_PEN = PLANNER_J_PEN
"""Collision penalty of the node's default model (:data:`uavcore.model.options.PLANNER_J_PEN`)."""
"""uavcore methods: name -> (optimizer, free_heading, seed_route); ``None`` = the node's default optimizer."""


def run_method(method: str, instance, dv: int, budget: int, seed: int,
               node_optimizer: str = "EA4eig") -> dict[str, Any]:
    """One run of ``method`` (a :data:`PEERS` or :data:`STUDY` name); returns cost, evaluations,
    collision count of the best path and wall time."""
    import uavcore
    from uavcore.route.seed import seeded_start

    t = time.perf_counter()
    error = ""
    if method in PEERS:
        prob = uavcore.Problem(instance, dv)
        obj = BudgetedObjective(prob, budget)
        try:
            PEERS[method](obj, seed)
        except BudgetSpent:
            pass
        except Exception as exc:
            error = f"{type(exc).__name__}: {exc}"
        x, f, nfev = obj.best_x, obj.best_f, obj.nfev
    else:
        name, free, seeded = STUDY[method]
        opts = uavcore.ModelOptions(free_heading=True, j_pen=NODE_J_PEN) if free else None
        run_prob = uavcore.Problem(instance, dv, opts)
        res = uavcore.minimize(run_prob, name or node_optimizer, budget=budget, seed=seed,
                               x0=seeded_start(run_prob, seeded))
        prob = uavcore.Problem(instance, dv)  # the faithful cost of the same path, for the table
        x, f, nfev = res.x, prob.cost(res.x), res.nfev
    wall = time.perf_counter() - t
    coll = int(prob.collisions(x)[0]) if x is not None else -1
    return {"method": method, "instance": instance.id, "dv": dv, "budget": budget, "seed": seed,
            "f": float(f), "nfev": int(nfev), "collisions": int(coll), "wall": wall, "error": error}


def run_peer_benchmark(out: str | Path, methods: Sequence[str], instances: Iterable[int], *, dv: int = 10,
                       budget: int = 30_000, seeds: Sequence[int] = (1, 2, 3), node_optimizer: str = "EA4eig",
                       log: Callable[[str], None] | None = None) -> Path:
    """Run every (instance, method, seed), one JSON line each in ``out`` (resumes: lines present are kept)."""
    import uavcore

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = done_keys(out, ("instance", "method", "seed", "dv", "budget"))
    with out.open("a") as fh:
        for i in instances:
            inst = uavcore.load_instance(i)
            for m in methods:
                for s in seeds:
                    if (inst.id, m, s, dv, budget) in done:
                        continue
                    row = run_method(m, inst, dv, budget, s, node_optimizer)
                    fh.write(json.dumps(row) + "\n")
                    fh.flush()
                    if log:
                        log(f"{inst.id} {m} seed {s}: f = {row['f']:.1f}, collisions {row['collisions']}, "
                            f"{row['nfev']} evaluations, {row['wall']:.1f} s")
    return out


def peer_table(path: str | Path, seeds: Sequence[int] | None = None) -> list[dict[str, Any]]:
    """Per method: mean rank (all instances / instances where some run of a method other than
    ``node-default`` is threat-free / where none is),
    mean relative error ``(f - f_best) / f_best``, threat-free fraction, mean wall time."""
    runs = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    runs = [r for r in runs if seeds is None or r["seed"] in seeds]
    by: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for r in runs:
        by.setdefault(r["instance"], {}).setdefault(r["method"], []).append(r)
    methods = sorted({r["method"] for r in runs})
    ranks: dict[str, dict[str, list[float]]] = {m: {"all": [], "found": [], "none": []} for m in methods}
    rel: dict[str, list[float]] = {m: [] for m in methods}
    for _inst, per in by.items():
        if set(per) != set(methods):
            continue  # an instance not run by every method is left out of the ranks
        mean_f = {m: statistics.fmean(r["f"] for r in per[m]) for m in methods}
        order = sorted(methods, key=lambda m: mean_f[m])
        # instance class by the *other* methods: did any of them find a threat-free path?
        cls = "found" if any(r["collisions"] == 0 for m in methods if m != "node-default" for r in per[m]) else "none"
        best = min(r["f"] for m in methods for r in per[m])
        for m in methods:
            below = sum(mean_f[o] < mean_f[m] for o in order)
            ties = sum(mean_f[o] == mean_f[m] for o in order) - 1
            rank = 1 + below + 0.5 * ties
            ranks[m]["all"].append(rank)
            ranks[m][cls].append(rank)
            rel[m] += [(r["f"] - best) / best for r in per[m]]
    table = []
    for m in methods:
        rs = [r for per in by.values() for r in per.get(m, [])]
        table.append({
            "method": m, "runs": len(rs),
            "rank": statistics.fmean(ranks[m]["all"]) if ranks[m]["all"] else math.nan,
            "rank_found": statistics.fmean(ranks[m]["found"]) if ranks[m]["found"] else math.nan,
            "rank_none": statistics.fmean(ranks[m]["none"]) if ranks[m]["none"] else math.nan,
            "n_found": len(ranks[m]["found"]), "n_none": len(ranks[m]["none"]),
            "rel_error": statistics.fmean(rel[m]) if rel[m] else math.nan,
            "threat_free": sum(r["collisions"] == 0 for r in rs) / max(1, len(rs)),
            "wall": statistics.fmean(r["wall"] for r in rs) if rs else math.nan,
            "max_nfev": max((r["nfev"] for r in rs), default=0),
            "failed_runs": sum(bool(r.get("error")) for r in rs),
        })
    return sorted(table, key=lambda t: t["rank"])


def format_table(table: list[dict[str, Any]]) -> str:
    """Markdown table of :func:`peer_table`."""
    lines = ["| method | mean rank | rank (threat-free found) | rank (none found) | rel. error | threat-free | "
             "wall s | max evals |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for t in table:
        lines.append(f"| {t['method']} | {t['rank']:.2f} | {t['rank_found']:.2f} ({t['n_found']}) | "
                     f"{t['rank_none']:.2f} ({t['n_none']}) | {t['rel_error']:.3f} | {t['threat_free']:.2f} | "
                     f"{t['wall']:.2f} | {t['max_nfev']} |")
    return "\n".join(lines)
