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

__all__ = ["diagnostics", "result_values"]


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
