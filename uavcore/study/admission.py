"""Admission: which run records count, and as what.

Records are read as they were written (:mod:`uavcore.records` is pure I/O); before any of them
is scored, :func:`admit` decides, in this order:

1. **Upgrade** (:func:`upgrade`): a record of an older format version is brought to the current
   one explicitly. Format 1 records written before the collision count existed get their count
   from their best ``x`` and the suite instance of their id (accepted only when its digest is the
   recorded one); otherwise the recorded threshold verdict ``f < J_pen`` stays and
   ``feasible_basis`` says why.
2. **Another problem** (:func:`other_model`, :data:`OTHER_INSTANCE`): a sweep record whose cost
   model differs from the one sweeps run, or whose instance content is not the suite's instance
   of that id while other records of the id hold the suite's, is left out with the reason.
3. **Superseded revisions** (:func:`uavcore.records.key.is_superseded`): records made by another
   revision of their optimizer than the registered one are left out (unless ``keep_superseded``:
   then they are methods of their own, ``EBOwithCMAR@rev1``).
4. **Dedup** by :func:`uavcore.records.key.run_key`: copies with the same content are one run; a
   finished record beats failed ones; finished records with different content are all kept (as
   repeats) with a warning naming both files.
5. **Node requests** are kept apart (their own table); **input rejections**
   (:func:`is_input_rejection`) are listed, never counted as optimizer failures; runs
   **stopped early** (:func:`stopped_early`) count, and are listed so reports can name them.
6. **Which value counts** (:func:`counted`): a run whose optimizer reported a value of its own
   (``reported_f``: e.g. EBOwithCMAR's ``bestold`` in the study preset) counts with that value,
   as the study counted what the reference code returned; every other run counts with the
   evaluator's best. The admitted records are then *counted views*: ``f``, ``x``, ``history``,
   ``collisions``, ``feasible``, ``breakdown`` and ``path`` are the counted value's, and
   ``counted_from`` is the record as written (the evaluator's best).

:func:`base_budget_of` is the study's B of any record (:func:`uavcore.study.protocol.base_budget_from`
for records without one).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavcore.records.key import is_superseded, run_key
from uavcore.records.record import FORMAT_VERSION, RunRecord
from uavcore.study.protocol import base_budget_from

__all__ = [
    "EARLY_STOPS",
    "INPUT_REJECTIONS",
    "OTHER_INSTANCE",
    "Admission",
    "admit",
    "base_budget_of",
    "counted",
    "is_input_rejection",
    "other_model",
    "stopped_early",
    "suite_digest",
    "upgrade",
]

_log = logging.getLogger("uavcore.records")


def base_budget_of(run: RunRecord) -> int:
    """The study's B of a run: its ``base_budget``; for records without one (e.g. node requests)
    ``budget / (3 DV)`` when that is a whole number, else the raw budget."""
    if run.base_budget is not None:
        return int(run.base_budget)
    b = base_budget_from(run.n_waypoints, run.budget)
    return int(run.budget) if b is None else b


INPUT_REJECTIONS = frozenset({
    "INVALID_PLANNER", "TF_ERROR", "START_OUTSIDE_MAP", "GOAL_OUTSIDE_MAP", "START_OCCUPIED", "GOAL_OCCUPIED",
    "INVALID_MAP", "INVALID_THREATS", "INVALID_CONFIG", "GOAL_ALTITUDE_OUT_OF_BAND", "START_ALTITUDE_OUT_OF_BAND"})
"""Node statuses (``config["status"]``) that reject the request's input before any optimizer runs
(the problem is refused: a pose off the map, in a threat, outside the altitude band, in another
frame; a bad map, threat set, option or planner id)."""

NOT_PLANNED = frozenset({"PREEMPTED", "CANCELLED", "QUEUE_FULL", "NOT_READY"})
"""Node statuses of requests answered without a plan of their own for a reason outside the
optimizer: a newer goal superseded it, it was cancelled, the queue was full, the node was not
active. Neither an input rejection nor an optimizer failure."""

_INPUT_ERRORS = ("InvalidOptionError", "InvalidInstanceError", "UnknownOptimizerError", "BudgetError")


def is_input_rejection(run: RunRecord) -> bool:
    """True for a failed run whose input was rejected (a goal inside a threat, an unknown option, ...).

    Such runs say nothing about the optimizer: they are listed, never counted as its failures.
    """
    if run.ok:
        return False
    status = str((run.config or {}).get("status", ""))
    if status in INPUT_REJECTIONS:
        return True
    return str(run.error or "").split(":", 1)[0].strip() in _INPUT_ERRORS


def is_not_planned(run: RunRecord) -> bool:
    """True for a failed node request that was superseded, cancelled or refused for the node's state
    (:data:`NOT_PLANNED`): it says nothing about the optimizer either."""
    return not run.ok and str((run.config or {}).get("status", "")) in NOT_PLANNED


EARLY_STOPS = ("time_limit", "cancelled")
"""Stop reasons that end a run from outside before its budget (not the algorithm's own)."""


def stopped_early(run: RunRecord) -> bool:
    """Whether a finished run was ended by a wall-time limit or a cancellation with evaluations
    of its budget left (its cost is the best it reached by then, not at its budget)."""
    return run.ok and run.stop_reason in EARLY_STOPS and run.nfev < run.budget


# ------------------------------------------------------------------ the suite's instances, once
@functools.lru_cache(maxsize=64)
def _suite_instance(instance_id: str) -> tuple[Any, str]:
    """``(instance, "")`` for a suite id, ``(None, why)`` otherwise: the one cache of resolved
    suite instances (their digest is computed once per object, :meth:`Instance.digest`)."""
    try:
        from uavcore.suite import load_instance

        return load_instance(instance_id), ""
    except Exception as exc:
        return None, f"instance {instance_id!r} is not a suite instance ({type(exc).__name__})"


def suite_digest(instance_id: str) -> str | None:
    """The digest of the suite's instance ``instance_id`` (``None`` for ids outside the suite)."""
    inst, _ = _suite_instance(instance_id)
    return None if inst is None else inst.digest()


@functools.lru_cache(maxsize=64)
def _problem(instance_id: str, n_waypoints: int, model: str) -> Any:
    from uavcore.model.options import ModelOptions
    from uavcore.model.problem import Problem

    inst, _ = _suite_instance(instance_id)
    opts = json.loads(model)
    return Problem(inst, n_waypoints, ModelOptions.from_dict(opts) if opts else None, parallel=False)


_WARNED: set[str] = set()


def upgrade(rec: RunRecord) -> RunRecord:
    """``rec`` brought to the current format version (in place; returned for convenience).

    A format-1 record without a collision count gets it from its best ``x`` on the suite instance
    of its id (``feasible_basis = "recounted"``), when that instance resolves and its digest is the
    recorded one; otherwise the recorded threshold verdict stays (``"threshold: <why>"``, logged once
    per instance id). Records of the current version are returned unchanged.
    """
    if rec.format_version >= FORMAT_VERSION:
        return rec
    if rec.ok and rec.collisions is None:
        inst, why = _suite_instance(rec.instance_id)
        if inst is not None and rec.instance_digest and inst.digest() != rec.instance_digest:
            inst, why = None, f"instance {rec.instance_id!r} differs from the recorded one (digest)"
        if inst is not None and rec.x.size != rec.dim:
            inst, why = None, f"the recorded x has {rec.x.size} values, not {rec.dim}"
        if inst is None:
            rec.feasible_basis = f"threshold: {why}"
            if rec.instance_id not in _WARNED:
                _WARNED.add(rec.instance_id)
                _log.warning("run %s (and others of %s): no collision count recorded and %s; feasible is the "
                             "older cost threshold f < J_pen", rec.run_id, rec.instance_id, why)
        else:
            prob = _problem(rec.instance_id, rec.n_waypoints, json.dumps(rec.model, sort_keys=True))
            rec.collisions = int(prob.collisions(rec.x)[0])
            rec.feasible = rec.collisions == 0
            rec.feasible_basis = "recounted"
    rec.format_version = FORMAT_VERSION
    return rec


# ------------------------------------------------------------------ which value counts
def counted(rec: RunRecord) -> RunRecord:
    """``rec`` as it counts in scoring: the method's own reported value when it has one.

    A record with a reported value (``rec.reported_f`` is not ``None``) gives a copy whose ``f``,
    ``x``, ``history``, ``collisions``, ``feasible``, ``breakdown``, ``path`` and
    ``evals_at_best`` are the reported point's (``feasible_basis`` ``"reported"``), with
    ``counted_from`` set to ``rec``; every other record is returned as it is (the evaluator's best
    counts). The view writes back as ``rec`` (:meth:`RunRecord.to_json_dict`).
    """
    if rec.reported_f is None or not rec.ok or rec.counted_from is not None:
        return rec
    hist = rec.reported_history if rec.reported_history is not None else np.empty((0, 2))
    coll = rec.reported_collisions
    view = dataclasses.replace(
        rec, f=float(rec.reported_f), x=rec.reported_x, history=hist, collisions=coll,
        feasible=bool(coll == 0) if coll is not None else False,
        feasible_basis="reported" if coll is not None else "threshold: no collision count of the reported point",
        breakdown=rec.reported_breakdown, path=rec.reported_path if rec.reported_path is not None else np.empty((0, 3)),
        evals_at_best=int(hist[-1, 0]) if len(hist) else rec.evals_at_best)
    view.format_version = rec.format_version
    view.counted_from = rec
    if getattr(rec, "file", None) is not None:
        view.file = rec.file
    return view


# ------------------------------------------------------------------ another problem
@functools.lru_cache(maxsize=1)
def _sweep_model() -> dict[str, Any]:
    from uavcore.model.options import ModelOptions

    return ModelOptions().to_dict()


def _canon(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return [_canon(u) for u in v]
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, (int, float)):
        return float(v)
    return v


def other_model(r: RunRecord) -> str:
    """Why a sweep record's cost model is not the one sweeps run ("" when it is): a key both
    have with another value (a key the record lacks is not a difference)."""
    if r.source != "sweep":
        return ""
    model = _sweep_model()
    bad = sorted(k for k, v in (r.model or {}).items() if k in model and _canon(v) != _canon(model[k]))
    return f"cost model differs from the sweeps' ({', '.join(bad)})" if bad else ""


OTHER_INSTANCE = "instance content differs from the suite's instance of that id (digest)"


def _same_content(a: RunRecord, b: RunRecord) -> bool:
    return a.status == b.status and a.nfev == b.nfev and (a.f == b.f or (math.isnan(a.f) and math.isnan(b.f)))


# ------------------------------------------------------------------ admission
@dataclass
class Admission:
    """What :func:`admit` decided (see the module docstring).

    Attributes:
        all_runs: every admitted record (sweep and node, one per run), by creation time.
        runs: the sweep (non-node) runs that count, input rejections excluded.
        node_runs: the planner-node requests.
        rejected: failed runs whose input was rejected.
        stopped_early: counted runs ended by a time limit or a cancellation before their budget.
        superseded: records of older optimizer revisions, left out.
        other_problem: ``(record, reason)`` of records of another problem, left out.
        warnings: duplicate-key and instance-digest warnings.
    """

    all_runs: list[RunRecord] = field(default_factory=list)
    runs: list[RunRecord] = field(default_factory=list)
    node_runs: list[RunRecord] = field(default_factory=list)
    rejected: list[RunRecord] = field(default_factory=list)
    stopped_early: list[RunRecord] = field(default_factory=list)
    superseded: list[RunRecord] = field(default_factory=list)
    other_problem: list[tuple[RunRecord, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _wrong_digests(runs: list[RunRecord], warnings: list[str]) -> dict[str, set[str]]:
    """Per instance id recorded (by sweeps) with several digests, the digests that are not the
    suite's; only such ids need the suite's instance."""
    digests: dict[str, set[str]] = {}
    for r in runs:
        if r.source == "sweep" and r.instance_digest:
            digests.setdefault(r.instance_id, set()).add(r.instance_digest)
    wrong: dict[str, set[str]] = {}
    for iid, ds in sorted(digests.items()):
        if len(ds) > 1:
            suite = suite_digest(iid)
            if suite is None:
                warnings.append(f"sweep records of instance {iid} (not a suite instance) hold {len(ds)} "
                                f"different instance digests ({', '.join(sorted(d[:12] for d in ds))}): "
                                "their cells pool runs on different instances")
            else:
                wrong[iid] = ds - {suite}
    return wrong


def _dedup(key: Any, recs: list[RunRecord], warnings: list[str]) -> list[RunRecord]:
    ok = [r for r in recs if r.ok]
    if not ok:
        return [max(recs, key=lambda r: r.created_ns)]
    distinct: list[RunRecord] = []
    for r in sorted(ok, key=lambda r: r.created_ns):
        if not any(_same_content(r, d) for d in distinct):
            distinct.append(r)
    if len(distinct) > 1:
        files = ", ".join(f"{getattr(d, 'file', None) or '?'} (f = {d.f:.6g}, nfev = {d.nfev}"
                          + (f", stopped at its {d.time_limit:g} s wall-time limit"
                             if d.stop_reason == "time_limit" and d.time_limit is not None else "") + ")"
                          for d in distinct)
        warnings.append(f"{len(distinct)} records of run {key.method} {key.instance_id} DV"
                        f"{key.n_waypoints} budget {key.budget} seed {key.seed} repeat {key.repeat} "
                        f"({key.source}) differ; all are kept as repeats: {files}")
    return distinct


def admit(runs: Iterable[RunRecord], warnings: list[str] | None = None, *,
          keep_superseded: bool = False) -> Admission:
    """Upgrade, filter and deduplicate ``runs`` (see the module docstring).

    Args:
        runs: the records as read.
        warnings: list that receives the warnings (also :attr:`Admission.warnings`).
        keep_superseded: admit records of older optimizer revisions as methods of their own.
    """
    out = Admission(warnings=warnings if warnings is not None else [])
    runs = [upgrade(r) for r in runs]
    wrong = _wrong_digests(runs, out.warnings)
    groups: dict[Any, list[RunRecord]] = {}
    for r in runs:
        why = other_model(r) or (OTHER_INSTANCE if r.source == "sweep" and r.instance_digest
                                 in wrong.get(r.instance_id, ()) else "")
        if why:
            out.other_problem.append((r, why))
            continue
        if not keep_superseded and is_superseded(r):
            out.superseded.append(r)
            continue
        groups.setdefault(run_key(r), []).append(r)
    kept: list[RunRecord] = []
    for key, recs in groups.items():
        kept += _dedup(key, recs, out.warnings)
    kept.sort(key=lambda r: r.created_ns)
    kept = [counted(r) for r in kept]
    out.all_runs = kept
    out.node_runs = [r for r in kept if r.source == "node"]
    out.rejected = [r for r in kept if r.source != "node" and is_input_rejection(r)]
    rej = {id(r) for r in out.rejected}
    out.runs = [r for r in kept if r.source != "node" and id(r) not in rej]
    out.stopped_early = [r for r in out.runs if stopped_early(r)]
    return out
