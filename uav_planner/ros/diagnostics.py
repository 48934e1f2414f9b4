"""The ``~/cost`` status: one ``DiagnosticStatus`` per request, with the cost terms as KeyValues."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header

import uavcore
from uav_planner.core.geometry import MAP_FRAME
from uav_planner.core.planner import PlanOutcome, PlanRequest
from uav_planner.core.settings import PlannerParams

__all__ = ["diagnostics", "outcome_values", "result_values"]


def _kv_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    if v is None:
        return ""
    return str(v)


def result_values(res: uavcore.OptimizeResult, weights: Sequence[float] | None = None) -> dict[str, Any]:
    """The KeyValues of an optimizer result: the total, each term raw and weighted, the counters.

    Args:
        res: the result.
        weights: the cost weights the problem used (``None``: the faithful model's,
            :data:`uavcore.FAITHFUL`).
    """
    w = tuple(weights) if weights is not None else uavcore.FAITHFUL.weights
    values: dict[str, Any] = {"total": res.f}
    if "breakdown" in res.extra:
        for name, term, wi in zip(uavcore.TERM_NAMES, res.extra["breakdown"], w):
            values[name] = float(term)
            values[f"{name}_weighted"] = float(term * wi)
    values.update({"feasible": res.feasible, "collisions": res.extra.get("collisions"), "nfev": res.nfev,
                   "budget": res.budget, "evals_at_best": res.evals_at_best,
                   "stop_reason": res.stop_reason.value, "optimizer_time": res.wall_time})
    return values


def outcome_values(request: PlanRequest, outcome: PlanOutcome, params: PlannerParams, *, instance: str,
                   poses: int, recording: str | None = None) -> dict[str, Any]:
    """The KeyValues of one answered request on ``~/cost``.

    Args:
        request: the request.
        outcome: its final outcome.
        params: the snapshot it ran with (optimizer, waypoints).
        instance: what the scene came from.
        poses: poses of the answer's path (0: none).
        recording: the ``recording`` value (``None``: recording is off, no key).
    """
    values: dict[str, Any] = {"status": outcome.status.name, "error_code": int(outcome.status),
                              "error_msg": "" if outcome.ok else outcome.message, "request_id": request.request_id,
                              "source": request.source}
    if outcome.result is not None:
        values.update(result_values(outcome.result,
                                    outcome.problem.options.weights if outcome.problem is not None else None))
    if outcome.stop_reason:  # also when the time ran out or a stop came before the optimizer's result
        values["stop_reason"] = outcome.stop_reason
    for stage, seconds in outcome.stages.items():
        values[f"stage_{stage}"] = seconds
    if outcome.seeding:
        values["seeding"] = outcome.seeding
    values.update({"planning_time": outcome.planning_time, "optimizer": params.optimizer, "seed": outcome.seed,
                   "waypoints": params.waypoints, "warm_start": bool(outcome.config.get("warm_start", False)),
                   "instance": instance, "poses": poses})
    if outcome.problem is not None:
        values["threats"] = outcome.n_threats
    if outcome.dropped_threats:
        values["dropped_threats"] = ",".join(f"{ns}/{i}" for ns, i in outcome.dropped_threats)
        values["dropped_threat_count"] = len(outcome.dropped_threats)
    if recording is not None:
        values["recording"] = recording
    return values


def diagnostics(level: int | bytes, message: str, values: Mapping[str, Any], *, name: str = "uav_planner: plan",
                hardware_id: str = "", stamp: Time | None = None) -> DiagnosticArray:
    """One ``DiagnosticStatus`` in a ``DiagnosticArray``, with ``values`` as ordered KeyValues.

    Args:
        level: ``DiagnosticStatus.OK``/``WARN``/``ERROR`` (one byte) or an int 0..3.
        message: one-line summary.
        values: key -> value (bools as ``true``/``false``, floats with full precision).
        name: the status name.
        hardware_id: e.g. the instance id.
        stamp: header stamp.
    """
    lv = level[0] if isinstance(level, (bytes, bytearray)) and len(level) == 1 else level
    if isinstance(lv, bool) or not isinstance(lv, int) or not 0 <= lv <= 3:
        msg = f"diagnostic level must be 0..3 (or DiagnosticStatus.OK/WARN/ERROR/STALE), got {level!r}"
        raise ValueError(msg)
    st = DiagnosticStatus()
    st.level = bytes([lv])
    st.name = name
    st.message = message
    st.hardware_id = hardware_id
    st.values = [KeyValue(key=str(k), value=_kv_text(v)) for k, v in values.items()]
    arr = DiagnosticArray()
    arr.header = Header(stamp=stamp or Time(), frame_id=MAP_FRAME)
    arr.status = [st]
    return arr
