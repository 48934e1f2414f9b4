"""Route-seeded planning and the cached oracle report.

:func:`route_seed` returns start points ``x0`` for ``minimize(..., x0=...)``: routes in the
problem's decision space -- the terrain-aware lattice route (shortest for a path that keeps its
height above the terrain, so it follows valleys) and the oracle's shortest route fitted to the ``n``
waypoints, each once keeping the danger zone ``S`` clear (F2 = 0) when such a route exists and once
keeping only ``R + D`` clear. No cost is evaluated to build them; the optimizer evaluates the
returned rows inside its budget, so seeding costs one budget evaluation per row.

:func:`oracle_report` is the oracle's answer for an instance and a DV (planar and in-decision-space),
cached next to the suite cache (``<suite cache>/route/``) keyed by suite version, instance index and
digest, DV, encoding and :data:`ORACLE_REVISION`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.model.problem import Problem
from uavcore.route.oracle import DecisionResult, PlanarResult, decision_route, planar_route, terrain_route

__all__ = ["ORACLE_REVISION", "no_path_message", "oracle_report", "route_seed", "seeded_start", "with_route_seed"]

ORACLE_REVISION = 2
"""Bumped whenever the oracle's answers can change; part of every cache file name."""


def _encoding(options: ModelOptions) -> str:
    return "free" if options.free_heading else "cone"


def _cache_file(instance: Instance, n: int, options: ModelOptions) -> Path | None:
    from uavcore.suite import SUITE_VERSION, cache_dir

    if not instance.id.startswith(SUITE_VERSION + "/"):
        return None
    idx = instance.id.split("/", 1)[1]
    return cache_dir() / "route" / (f"oracle_{idx}_dv{n}_{_encoding(options)}_r{ORACLE_REVISION}_"
                                    f"{instance.digest()[:16]}.json")


def _compute(problem) -> dict[str, Any]:
    inst = problem.instance
    out: dict[str, Any] = {"instance": inst.id, "dv": problem.n_waypoints,
                           "encoding": _encoding(problem.options), "revision": ORACLE_REVISION}
    for tag, clearance in (("S", float(inst.danger_dist)), ("RD", 0.0)):
        pl = planar_route(inst, clearance=clearance)
        ds = decision_route(problem, clearance=clearance, planar=pl)
        out[f"planar_{tag}"] = pl.to_dict()
        out[f"decision_{tag}"] = ds.to_dict()
    return out


def oracle_report(problem, cache: bool = True) -> dict[str, Any]:
    """The oracle's answers for ``problem`` (its instance, DV and encoding), as a JSON-friendly dict.

    Keys ``planar_RD`` / ``decision_RD`` (routes keeping ``R + D`` clear: the threat-free question)
    and ``planar_S`` / ``decision_S`` (keeping also the danger zone ``S`` clear), each a
    :class:`PlanarResult` / :class:`DecisionResult` dict. Suite instances are cached.
    """
    path = _cache_file(problem.instance, problem.n_waypoints, problem.options) if cache else None
    if path is not None and path.exists():
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            pass  # unreadable entry: recompute
    rep = _compute(problem)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps(rep))
        os.replace(tmp, path)
    return rep


def planar_result(rep: dict[str, Any]) -> PlanarResult:
    """The threat-free (``R + D``) planar answer of a report."""
    return PlanarResult.from_dict(rep["planar_RD"])


def decision_result(rep: dict[str, Any]) -> DecisionResult:
    """The threat-free (``R + D``) decision-space answer of a report."""
    return DecisionResult.from_dict(rep["decision_RD"])


def route_seed(problem, cache: bool = True) -> np.ndarray | None:
    """Warm-start rows ``(k, dim)`` (k <= 4) for ``minimize(problem, ..., x0=...)``, or ``None`` when
    the oracle found no route in the decision space (the optimizer then starts as usual).

    First the terrain-aware routes (:func:`uavcore.route.oracle.terrain_route`: the decision-space
    lattice route that is shortest for a path keeping its height above the terrain), then the oracle's
    shortest routes; each keeping the danger zone ``S`` clear and keeping only ``R + D`` clear.
    Duplicate rows are dropped. The terrain-aware route is computed afresh (a fraction of a second);
    the oracle's answers come from its cache.
    """
    rep = oracle_report(problem, cache=cache)
    shortest = [DecisionResult.from_dict(rep[k]).x for k in ("decision_S", "decision_RD")]
    if all(r is None for r in shortest):
        return None
    danger = float(problem.instance.danger_dist)
    terrain = [terrain_route(problem, clearance=c).x for c in (danger, 0.0)]
    rows: list[np.ndarray] = []
    for r in terrain + shortest:
        if r is None:
            continue
        r = np.clip(np.asarray(r, dtype=np.float64), problem.lower, problem.upper)
        if not any(np.array_equal(r, q) for q in rows):
            rows.append(r)
    return np.array(rows)


def no_path_message(problem, cache: bool = True) -> str:
    """Text for a plan without a threat-free path: "no threat-free route exists (...)" only when the
    oracle proves it in the plane, otherwise "none found (...)" saying what the oracle knows."""
    rep = oracle_report(problem, cache=cache)
    pl, ds = planar_result(rep), decision_result(rep)
    if pl.status == "none":
        return f"no threat-free route exists ({pl.reason})"
    if ds.exists:
        return ("none found (a threat-free route exists within the decision space, length "
                f"{ds.length:.1f} cells; the optimizer did not reach it)")
    if pl.exists:
        return (f"none found (a threat-free planar route exists, length {pl.length:.1f} cells, but none within "
                f"the encoding's bounds on the oracle's lattice: {ds.reason})")
    return f"none found ({pl.reason})"


def with_route_seed(problem, x0: Any = None, cache: bool = True) -> np.ndarray | None:
    """``x0`` with the :func:`route_seed` rows in front: the start points of a route-seeded run
    (``minimize(problem, ..., x0=with_route_seed(problem, x0))``; the optimizer evaluates the rows
    inside its budget). ``x0`` unchanged when the oracle found no route.

    Raises:
        TypeError: ``problem`` is not a :class:`uavcore.Problem` (the oracle needs its instance).
    """
    if not isinstance(problem, Problem):
        msg = f"seed_route needs a uavcore Problem (an instance to search), got {type(problem).__name__}"
        raise TypeError(msg)
    seed = route_seed(problem, cache=cache)
    if seed is None:
        return x0
    if x0 is None:
        return seed
    return np.vstack([seed, np.atleast_2d(np.asarray(x0, dtype=np.float64))])


def seeded_start(problem, seed_route: bool, x0: Any = None) -> np.ndarray | None:
    """The start points of a run: ``x0``, with the route oracle's rows in front when ``seed_route``
    (:func:`with_route_seed`). What the sweeps, the CLI and the node pass as ``minimize(..., x0=...)``."""
    return with_route_seed(problem, x0) if seed_route else x0


def oracle_summary(instance: Instance, n: int, cache: bool = True) -> dict[str, str]:
    """``{"planar", "cone", "free"}`` -> status of the threat-free (``R + D``) answers at DV ``n``:
    in the plane, in the faithful encoding's decision space, in the extended ``free_heading`` one."""
    cone = oracle_report(Problem(instance, n), cache=cache)
    free = oracle_report(Problem(instance, n, ModelOptions(free_heading=True)), cache=cache)
    return {"planar": cone["planar_RD"]["status"], "cone": cone["decision_RD"]["status"],
            "free": free["decision_RD"]["status"]}


def oracle_lines(instance: Instance, n: int, cache: bool = True) -> list[str]:
    """Human-readable oracle answers for ``uav-bench instances show``."""
    lines = []
    encodings = (("faithful (phi0 +- 45 deg)", None), ("extended free_heading", ModelOptions(free_heading=True)))
    for label, opts in encodings:
        rep = oracle_report(Problem(instance, n, opts), cache=cache)
        if not lines:
            pl = PlanarResult.from_dict(rep["planar_RD"])
            lines.append(f"  plane:            {pl.status} - {pl.reason}"
                         + (f" (length {pl.length:.1f})" if pl.exists else ""))
        ds = DecisionResult.from_dict(rep["decision_RD"])
        lines.append(f"  DV {n}, {label}: {ds.status} - {ds.reason}"
                     + (f" (length {ds.length:.1f}, {ds.method})" if ds.exists else ""))
    return lines
