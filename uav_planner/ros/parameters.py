"""The node's parameters on a ROS node: declared with descriptors, validated on set.

The table itself (:data:`SPECS`, :class:`PlannerParams`, both built from one list of
fields) is ROS-free and lives in :mod:`uav_planner.core.settings`; it is re-exported here.
:func:`declare_parameters` declares every spec on a node with a ``ParameterDescriptor``
each and returns a :class:`PlannerParams` plus the list of start-up problems (a value of
the wrong type or out of range in a params file or ``-p`` falls back to the default and is
reported, never a crash). :func:`validate_changes` is the on-set check that returns the
rejection reason; :func:`apply_changes` builds the new :class:`PlannerParams`.
:class:`NodeParameters` puts the three together on a node for its whole life: the snapshot,
the on-set callback and the listeners of accepted changes.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Iterable
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from uav_planner.core.settings import BY_NAME, SPECS, ParamSpec, PlannerParams, canonical_optimizer, cross_check

__all__ = [
    "SPECS",
    "NodeParameters",
    "ParamSpec",
    "PlannerParams",
    "apply_changes",
    "canonical_optimizer",
    "declare_parameters",
    "descriptor",
    "validate_changes",
]


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of a spec (type from its default, description, range, read-only)."""
    d = ParameterDescriptor(name=spec.name, description=spec.description, read_only=spec.read_only)
    if isinstance(spec.default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(spec.default, int):
        d.type = ParameterType.PARAMETER_INTEGER
        if spec.lo is not None:
            d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    elif isinstance(spec.default, float):
        d.type = ParameterType.PARAMETER_DOUBLE
        if spec.lo is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi),
                                                         step=0.0)]
    else:
        d.type = ParameterType.PARAMETER_STRING
    return d


def declare_parameters(node: Node) -> tuple[PlannerParams, list[str]]:
    """Declare every parameter of :data:`SPECS` on ``node``.

    A start-up value (params file or ``-p``) of the wrong type, out of range or naming an
    unknown optimizer is replaced by the default; the reason is returned (never raised).

    Returns:
        ``(params, problems)``.
    """
    problems: list[str] = []
    values: dict[str, Any] = {}
    for spec in SPECS:
        try:
            p = node.declare_parameter(spec.name, spec.default, descriptor(spec))
            value = p.value
        except ParameterException as exc:  # wrong type / out of range override
            problems.append(f"parameter {spec.name}: {exc}; using the default {spec.default!r}")
            if node.has_parameter(spec.name):
                node.undeclare_parameter(spec.name)
            p = node.declare_parameter(spec.name, spec.default, descriptor(spec), ignore_override=True)
            value = p.value
        reason = spec.check(value)
        if reason is not None:
            problems.append(f"parameter {spec.name}: {reason}")
            if spec.name != "optimizer":  # an unknown optimizer is reported again on every request
                value = spec.default
                node.set_parameters([Parameter(spec.name, value=value)])
        if spec.name == "optimizer" and reason is None:
            value = canonical_optimizer(value)  # "lshade" -> "LSHADE": what is reported is the registry's name
        values[spec.name] = value
    reason = cross_check(values)
    if reason is not None:
        problems.append(f"{reason}; using the defaults {BY_NAME['altitude_min'].default}, "
                        f"{BY_NAME['altitude_max'].default}")
        values["altitude_min"] = BY_NAME["altitude_min"].default
        values["altitude_max"] = BY_NAME["altitude_max"].default
        node.set_parameters([Parameter("altitude_min", value=values["altitude_min"]),
                             Parameter("altitude_max", value=values["altitude_max"])])
    return PlannerParams(**values), problems


def validate_changes(changes: Iterable[Parameter], current: PlannerParams) -> str | None:
    """The on-set check: the reason the whole change set is rejected, or ``None`` to accept.

    The set is checked as a whole against ``current``: every value alone, then the
    cross-parameter rules (``altitude_min < altitude_max``) on the values the set would
    leave. rclpy hands the callback one set per ``set_parameters_atomically`` call, but one
    set *per parameter* for ``set_parameters`` (``ros2 param set``): a change that is only
    valid together (e.g. moving the whole band above the old ``altitude_max``) must be sent
    atomically, or in an order where each step is valid. Unknown names (other than
    ``use_sim_time``) are accepted untouched.
    """
    values = current.to_dict()
    for p in changes:
        spec = BY_NAME.get(p.name)
        if spec is None:
            continue
        if spec.read_only:
            return f"{p.name} is read-only (set it at start-up with -p or --params-file)"
        reason = spec.check(p.value)
        if reason is not None:
            return reason
        values[p.name] = p.value
    return cross_check(values)


def apply_changes(changes: Iterable[Parameter], current: PlannerParams) -> PlannerParams:
    """The parameters after an accepted change set (numbers coerced, optimizer canonical)."""
    kw: dict[str, Any] = {}
    for p in changes:
        spec = BY_NAME.get(p.name)
        if spec is None:
            continue
        v = p.value
        if isinstance(spec.default, float):
            v = float(v)
        if p.name == "optimizer":
            v = canonical_optimizer(v)
        kw[p.name] = v
    return dataclasses.replace(current, **kw)


class NodeParameters:
    """The planner's parameters on ``node``: declared once (:func:`declare_parameters`), checked on
    every set (:func:`validate_changes`, the whole set or nothing) and kept as one snapshot.

    Constructing it declares the parameters and installs the on-set callback for the node's
    whole life (a managed node validates them in every state).

    Attributes:
        problems: the start-up problems of :func:`declare_parameters`, to report.
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._lock = threading.Lock()
        self._params, self.problems = declare_parameters(node)
        self._listeners: list[Callable[[set[str]], None]] = []
        node.add_on_set_parameters_callback(self._on_set)

    @property
    def current(self) -> PlannerParams:
        """The current snapshot (replaced as a whole by every accepted set)."""
        with self._lock:
            return self._params

    def subscribe(self, listener: Callable[[set[str]], None]) -> Callable[[], None]:
        """Call ``listener(names)`` after each accepted set; returns the function that unsubscribes it."""
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    def _on_set(self, changes: list[Parameter]) -> SetParametersResult:
        # one change set is validated and applied as a whole, under the lock: concurrent
        # parameter calls (reentrant group) cannot interleave
        with self._lock:
            reason = validate_changes(changes, self._params)
            if reason is None:
                self._params = apply_changes(changes, self._params)
        if reason is not None:
            self._node.get_logger().warning(f"parameter change rejected: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        names = {c.name for c in changes}
        for listener in list(self._listeners):
            listener(names)
        return SetParametersResult(successful=True)
