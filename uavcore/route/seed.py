"""Route-seeded planning and the cached oracle report.

:func:`route_seed` returns start points ``x0`` for ``minimize(..., x0=...)``: routes in the
problem's decision space -- the terrain-aware lattice route (shortest for a path that keeps its
height above the terrain, so it follows valleys) and the oracle's shortest route fitted to the ``n``
waypoints, each once keeping the danger zone ``S`` clear (F2 = 0) when such a route exists and once
keeping only ``R + D`` clear. No cost is evaluated to build them; the optimizer evaluates the
returned rows inside its budget, so seeding costs one budget evaluation per row.

:func:`oracle_report` is the oracle's answer for an instance and a DV (planar and in-decision-space),
cached next to the suite cache (``<suite cache>/route/``) keyed by suite version, instance index and
digest, DV, encoding (and the finite-height switch) and :data:`ORACLE_REVISION`, and for any scene
in a small in-memory memo keyed on the instance's digest, so a plan that asks twice (seeding, then
the no-path message) computes once. Both accept a ``deadline`` (absolute :func:`time.monotonic`
seconds) and ``should_stop`` (a callable); a stopped computation answers ``"stopped"`` for what it
did not finish and is never cached.
"""

from __future__ import annotations

import copy
import json
import os
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.route.oracle import DecisionResult, PlanarResult, decision_route, planar_route, terrain_route
from uavcore.route.stop import STOPPED

__all__ = ["ORACLE_REVISION", "SeedOutcome", "no_path_message", "oracle_report", "route_seed", "seed_outcome",
           "with_route_seed"]

ORACLE_REVISION = 2
"""Bumped whenever the oracle's answers can change; part of every cache file name."""


def _encoding(options: ModelOptions) -> str:
    return "free" if options.free_heading else "cone"


def _variant(options: ModelOptions) -> str:
    """The cache name's model part: the encoding, and ``-fh`` with finite-height threats (whose
    answers differ when a threat is low enough to fly over)."""
    return _encoding(options) + ("-fh" if options.finite_height_threats else "")


def _cache_file(instance: Instance, n: int, options: ModelOptions) -> Path | None:
    from uavcore.suite import SUITE_VERSION, cache_dir

    if not instance.id.startswith(SUITE_VERSION + "/"):
        return None
    idx = instance.id.split("/", 1)[1]
    return cache_dir() / "route" / (f"oracle_{idx}_dv{n}_{_variant(options)}_r{ORACLE_REVISION}_"
                                    f"{instance.digest()[:16]}.json")


MEMO_SIZE = 32
"""Complete oracle reports kept in memory (least recently used dropped)."""

_MEMO: OrderedDict[tuple[Any, ...], dict[str, Any]] = OrderedDict()
_MEMO_LOCK = threading.Lock()


def _memo_key(problem) -> tuple[Any, ...]:
    inst = problem.instance
    return (inst.digest(), inst.id, problem.n_waypoints, _variant(problem.options), ORACLE_REVISION,
            tuple(np.asarray(problem.lower).tolist()), tuple(np.asarray(problem.upper).tolist()))


def _compute(problem, deadline: float | None, should_stop: Callable[[], bool] | None) -> dict[str, Any]:
    inst = problem.instance
    finite = problem.options.finite_height_threats
    out: dict[str, Any] = {"instance": inst.id, "dv": problem.n_waypoints,
                           "encoding": _encoding(problem.options), "revision": ORACLE_REVISION}
    seconds: dict[str, float] = {}
    stopped = ""
    # the threat-free question (R + D) first: under a deadline it is the one worth having
    for tag, clearance in (("RD", 0.0), ("S", float(inst.danger_dist))):
        if stopped:
            why = f"not started: the oracle was stopped before ({stopped})"
            pl = PlanarResult(STOPPED, why, clearance=clearance, stopped_by=stopped)
            ds = DecisionResult(STOPPED, why, clearance=clearance, stopped_by=stopped)
        else:
            t = time.perf_counter()
            pl = planar_route(inst, clearance=clearance, finite_height_threats=finite, deadline=deadline,
                              should_stop=should_stop)
            seconds[f"planar_{tag}"] = round(time.perf_counter() - t, 6)
            t = time.perf_counter()
            ds = decision_route(problem, clearance=clearance, planar=pl, deadline=deadline, should_stop=should_stop)
            seconds[f"decision_{tag}"] = round(time.perf_counter() - t, 6)
            stopped = pl.stopped_by or ds.stopped_by
        out[f"planar_{tag}"] = pl.to_dict()
        out[f"decision_{tag}"] = ds.to_dict()
    out["stopped"] = bool(stopped)
    out["stopped_by"] = stopped
    out["seconds"] = seconds
    return out


def oracle_report(problem, cache: bool = True, *, deadline: float | None = None,
                  should_stop: Callable[[], bool] | None = None, memo: bool = True) -> dict[str, Any]:
    """The oracle's answers for ``problem`` (its instance, DV and encoding), as a JSON-friendly dict.

    Keys ``planar_RD`` / ``decision_RD`` (routes keeping ``R + D`` clear: the threat-free question)
    and ``planar_S`` / ``decision_S`` (keeping also the danger zone ``S`` clear), each a
    :class:`PlanarResult` / :class:`DecisionResult` dict; ``seconds`` (wall seconds per part in this
    call), ``stopped`` / ``stopped_by`` and ``cached`` (``True`` when read from a cache).

    Suite instances are cached on disk (``cache``); complete reports of any scene are also kept in a
    small in-memory memo (``memo``). With ``deadline`` (absolute :func:`time.monotonic` seconds) or
    ``should_stop``, the parts not finished in time answer ``"stopped"`` (``stopped`` is ``True``),
    and such a report is never cached.
    """
    t0 = time.perf_counter()
    key = _memo_key(problem) if memo else None
    if key is not None:
        with _MEMO_LOCK:
            hit = _MEMO.get(key)
            if hit is not None:
                _MEMO.move_to_end(key)
        if hit is not None:
            rep = copy.deepcopy(hit)
            rep["cached"], rep["seconds"] = True, {"memo": round(time.perf_counter() - t0, 6)}
            return rep
    path = _cache_file(problem.instance, problem.n_waypoints, problem.options) if cache else None
    if path is not None and path.exists():
        try:
            rep = json.loads(path.read_text())
        except (OSError, ValueError):
            rep = None  # unreadable entry: recompute
        if rep is not None:
            rep.setdefault("stopped", False)
            rep.setdefault("stopped_by", "")
            _remember(key, rep)
            rep["cached"], rep["seconds"] = True, {"disk": round(time.perf_counter() - t0, 6)}
            return rep
    rep = _compute(problem, deadline, should_stop)
    rep["cached"] = False
    if rep["stopped"]:
        return rep
    _remember(key, rep)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(json.dumps({k: v for k, v in rep.items() if k not in ("seconds", "cached")}))
        os.replace(tmp, path)
    return rep


def _remember(key: tuple[Any, ...] | None, rep: dict[str, Any]) -> None:
    if key is None:
        return
    kept = copy.deepcopy({k: v for k, v in rep.items() if k not in ("seconds", "cached")})
    with _MEMO_LOCK:
        _MEMO[key] = kept
        while len(_MEMO) > MEMO_SIZE:
            _MEMO.popitem(last=False)


def clear_memo() -> None:
    """Forget the in-memory oracle reports (tests, benchmarks)."""
    with _MEMO_LOCK:
        _MEMO.clear()


def planar_result(rep: dict[str, Any]) -> PlanarResult:
    """The threat-free (``R + D``) planar answer of a report."""
    return PlanarResult.from_dict(rep["planar_RD"])


def decision_result(rep: dict[str, Any]) -> DecisionResult:
    """The threat-free (``R + D``) decision-space answer of a report."""
    return DecisionResult.from_dict(rep["decision_RD"])


@dataclass
class SeedOutcome:
    """What :func:`seed_outcome` found.

    Attributes:
        rows: warm-start rows ``(k, dim)`` (k <= 4), or ``None`` (none found, or stopped before any).
        status: ``"complete"`` or ``"stopped"`` (the deadline or ``should_stop`` ended the search;
            ``rows`` holds the routes found before).
        stopped_by: ``"deadline"`` or ``"should_stop"`` when stopped, else ``""``.
        seconds: wall seconds per stage (``oracle``, ``terrain_S``, ``terrain_RD``).
        report: the :func:`oracle_report` used.
    """

    rows: np.ndarray | None
    status: str = "complete"
    stopped_by: str = ""
    seconds: dict[str, float] = field(default_factory=dict)
    report: dict[str, Any] = field(default_factory=dict)

    @property
    def stopped(self) -> bool:
        """The search was stopped before it finished."""
        return self.status == STOPPED


def seed_outcome(problem, cache: bool = True, *, deadline: float | None = None,
                 should_stop: Callable[[], bool] | None = None) -> SeedOutcome:
    """:func:`route_seed` with its status and timings (see :class:`SeedOutcome`); ``deadline``
    (absolute :func:`time.monotonic` seconds) and ``should_stop`` bound the oracle and the
    terrain-aware searches."""
    t = time.perf_counter()
    rep = oracle_report(problem, cache=cache, deadline=deadline, should_stop=should_stop)
    seconds = {"oracle": round(time.perf_counter() - t, 6)}
    stopped_by = rep.get("stopped_by", "")
    shortest = [DecisionResult.from_dict(rep[k]).x for k in ("decision_S", "decision_RD")]
    if all(r is None for r in shortest):
        return SeedOutcome(None, STOPPED if stopped_by else "complete", stopped_by, seconds, rep)
    danger = float(problem.instance.danger_dist)
    terrain: list[np.ndarray | None] = []
    for tag, c in (("S", danger), ("RD", 0.0)):
        if stopped_by:
            break
        t = time.perf_counter()
        tr = terrain_route(problem, clearance=c, deadline=deadline, should_stop=should_stop)
        seconds[f"terrain_{tag}"] = round(time.perf_counter() - t, 6)
        stopped_by = tr.stopped_by
        terrain.append(tr.x)
    rows: list[np.ndarray] = []
    for r in terrain + shortest:
        if r is None:
            continue
        r = np.clip(np.asarray(r, dtype=np.float64), problem.lower, problem.upper)
        if not any(np.array_equal(r, q) for q in rows):
            rows.append(r)
    return SeedOutcome(np.array(rows) if rows else None, STOPPED if stopped_by else "complete", stopped_by,
                       seconds, rep)


def route_seed(problem, cache: bool = True, *, deadline: float | None = None,
               should_stop: Callable[[], bool] | None = None) -> np.ndarray | None:
    """Warm-start rows ``(k, dim)`` (k <= 4) for ``minimize(problem, ..., x0=...)``, or ``None`` when
    the oracle found no route in the decision space (the optimizer then starts as usual).

    First the terrain-aware routes (:func:`uavcore.route.oracle.terrain_route`: the decision-space
    lattice route that is shortest for a path keeping its height above the terrain), then the oracle's
    shortest routes; each keeping the danger zone ``S`` clear and keeping only ``R + D`` clear.
    Duplicate rows are dropped. The terrain-aware route is computed afresh (a fraction of a second);
    the oracle's answers come from its cache. With ``deadline`` / ``should_stop``, the rows found
    before the stop (:func:`seed_outcome` tells whether it stopped).
    """
    return seed_outcome(problem, cache, deadline=deadline, should_stop=should_stop).rows


def no_path_message(problem, cache: bool = True, *, deadline: float | None = None,
                    should_stop: Callable[[], bool] | None = None) -> str:
    """Text for a plan without a threat-free path: "no threat-free route exists (...)" only when the
    oracle proves it in the plane, otherwise "none found (...)" saying what the oracle knows (also
    when the oracle was stopped by ``deadline`` / ``should_stop``)."""
    rep = oracle_report(problem, cache=cache, deadline=deadline, should_stop=should_stop)
    pl, ds = planar_result(rep), decision_result(rep)
    if pl.stopped:
        return f"none found (the route oracle was stopped: {pl.reason})"
    if pl.status == "none":
        return f"no threat-free route exists ({pl.reason})"
    if ds.exists:
        return ("none found (a threat-free route exists within the decision space, length "
                f"{ds.length:.1f} cells; the optimizer did not reach it)")
    if pl.exists and ds.stopped:
        return (f"none found (a threat-free planar route exists, length {pl.length:.1f} cells; the search in the "
                f"decision space was stopped: {ds.reason})")
    if pl.exists:
        return (f"none found (a threat-free planar route exists, length {pl.length:.1f} cells, but none within "
                f"the encoding's bounds on the oracle's lattice: {ds.reason})")
    return f"none found ({pl.reason})"


def with_route_seed(problem, x0: Any = None, cache: bool = True, *, deadline: float | None = None,
                    should_stop: Callable[[], bool] | None = None) -> np.ndarray | None:
    """``x0`` with the :func:`route_seed` rows in front (what ``minimize(..., seed_route=True)`` uses);
    ``deadline`` / ``should_stop`` as in :func:`route_seed`.

    Raises:
        TypeError: ``problem`` is not a :class:`uavcore.Problem` (the oracle needs its instance).
    """
    from uavcore.model.problem import Problem

    if not isinstance(problem, Problem):
        msg = f"seed_route needs a uavcore Problem (an instance to search), got {type(problem).__name__}"
        raise TypeError(msg)
    seed = route_seed(problem, cache=cache, deadline=deadline, should_stop=should_stop)
    if seed is None:
        return x0
    if x0 is None:
        return seed
    return np.vstack([seed, np.atleast_2d(np.asarray(x0, dtype=np.float64))])


def oracle_summary(instance: Instance, n: int, cache: bool = True) -> dict[str, str]:
    """``{"planar", "cone", "free"}`` -> status of the threat-free (``R + D``) answers at DV ``n``:
    in the plane, in the faithful encoding's decision space, in the extended ``free_heading`` one."""
    from uavcore.model.problem import Problem

    cone = oracle_report(Problem(instance, n), cache=cache)
    free = oracle_report(Problem(instance, n, ModelOptions(free_heading=True)), cache=cache)
    return {"planar": cone["planar_RD"]["status"], "cone": cone["decision_RD"]["status"],
            "free": free["decision_RD"]["status"]}


def oracle_lines(instance: Instance, n: int, cache: bool = True) -> list[str]:
    """Human-readable oracle answers for ``uav-bench instances show``."""
    from uavcore.model.problem import Problem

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
