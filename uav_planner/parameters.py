"""The node's parameters: one table of specs, declared with descriptors, validated on set.

:data:`SPECS` lists every parameter (name, default, range, read-only flag, description).
:func:`declare_parameters` declares them on a node with a ``ParameterDescriptor`` each and
returns a :class:`PlannerParams` plus the list of start-up problems (a value of the wrong
type or out of range in a params file or ``-p`` falls back to the default and is reported,
never a crash). :func:`validate_changes` is the on-set check that returns the rejection
reason; :func:`apply_changes` builds the new :class:`PlannerParams`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

import uavcore
from uavcore.errors import UnknownOptimizerError

__all__ = ["ParamSpec", "SPECS", "PlannerParams", "declare_parameters", "validate_changes", "apply_changes",
           "canonical_optimizer"]

_INT_MAX = 2**31 - 1


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter.

    Attributes:
        name: parameter name (also the :class:`PlannerParams` field).
        default: default value (its Python type fixes the ROS type).
        description: shown by ``describe_parameters``.
        lo, hi: inclusive range for numbers (``None``: unbounded).
        read_only: cannot be changed after start-up.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        """The ``ParameterDescriptor`` (type, description, range, read-only)."""
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if isinstance(self.default, bool):
            d.type = ParameterType.PARAMETER_BOOL
        elif isinstance(self.default, int):
            d.type = ParameterType.PARAMETER_INTEGER
            if self.lo is not None:
                d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)]
        elif isinstance(self.default, float):
            d.type = ParameterType.PARAMETER_DOUBLE
            if self.lo is not None:
                d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi),
                                                             step=0.0)]
        else:
            d.type = ParameterType.PARAMETER_STRING
        return d

    def check(self, value: Any) -> str | None:
        """The reason ``value`` is not acceptable for this parameter, or ``None``."""
        want = type(self.default)
        if want is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, want) or (want is int and isinstance(value, bool)):
            return f"{self.name} must be of type {want.__name__}, got {type(value).__name__} ({value!r})"
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name} must be finite, got {value}"
        if self.lo is not None and not (self.lo <= value <= self.hi):  # type: ignore[operator]
            return f"{self.name} = {value} is out of range [{_fmt(self.lo)}, {_fmt(self.hi)}]"
        if self.name == "optimizer":
            try:
                canonical_optimizer(value)
            except UnknownOptimizerError as exc:
                return str(exc)
        return None


def _fmt(v: float | None) -> str:
    return "-inf" if v is None else (str(int(v)) if float(v).is_integer() else str(v))


SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("optimizer", "DE", "optimizer: any uavcore registry name (uavcore.OPTIMIZERS), e.g. DE, LSHADE, RS"),
    ParamSpec("waypoints", 10, "free waypoints n (the study's DV); the path has n + 2 poses", 1, 100),
    ParamSpec("budget_base", 1000, "base budget B: evaluations = 3 * waypoints * B (used when budget_evaluations is 0)",
              1, 10_000_000),
    ParamSpec("budget_evaluations", 0, "evaluation budget per request; 0 = 3 * waypoints * budget_base",
              0, 1_000_000_000),
    ParamSpec("seed", 1, "optimizer seed (same seed and inputs => same path); -1 = fresh entropy per request",
              -1, _INT_MAX),
    ParamSpec("time_limit", 0.0, "wall-time limit per request in seconds (the best path so far is returned); 0 = none",
              0.0, 3600.0),
    ParamSpec("altitude_min", 100.0, "lower edge of the altitude band above the terrain (m)", 0.0, 100_000.0),
    ParamSpec("altitude_max", 200.0, "upper edge of the altitude band above the terrain (m)", 0.0, 100_000.0),
    ParamSpec("default_altitude", 150.0, "altitude above the terrain used for a start/goal pose with z = 0 (m)",
              0.0, 100_000.0),
    ParamSpec("instance", uavcore.DEFAULT_INSTANCE,
              "environment at start-up: a suite id (uav56-v1/07 or 7) or an instance .npz file", read_only=True),
    ParamSpec("heightmap_resolution", 1.0, "metres per cell of heightmaps received on the heightmap topic",
              1e-6, 1e6),
    ParamSpec("heightmap_origin_x", 0.0, "map x (m) of the outer corner of heightmap cell (row 0, col 0)",
              -1e9, 1e9),
    ParamSpec("heightmap_origin_y", 0.0, "map y (m) of the outer corner of heightmap cell (row 0, col 0)",
              -1e9, 1e9),
    ParamSpec("max_map_cells", 4_000_000, "largest accepted heightmap (rows * cols)", 4, 100_000_000),
    ParamSpec("progress_rate", 5.0, "maximum rate (Hz) of best-so-far paths on ~/progress; 0 = off", 0.0, 100.0),
    ParamSpec("terrain_clearance", False, "extended model: penalise segments below the terrain"),
    ParamSpec("finite_height_threats", False, "extended model: threats are cylinders of finite height"),
    ParamSpec("parallel_kernel", False, "evaluate large batches on all Numba threads (off: one thread; "
              "faster for population-sized batches when the CPU is shared)"),
    ParamSpec("warm_start", False, "re-planning with the same start, goal and waypoints starts from the previous "
              "request's best path (one row of the initial population; never worse than it on the new scene); "
              "off: every request is planned from scratch, so equal inputs give equal paths"),
    ParamSpec("record", False, "record every request/response to MCAP (uavcore.records)"),
    ParamSpec("record_dir", "out/node_bag", "folder (rosbag2 bag) that recordings are written to; start-up only "
              "(read-only at run time), normalised to an absolute path; never a .mcap file name", read_only=True),
    ParamSpec("warmup", True, "run a tiny planning call at start-up so the Numba kernels are loaded",
              read_only=True),
)

_BY_NAME = {s.name: s for s in SPECS}


def canonical_optimizer(name: str) -> str:
    """The registry's spelling of an optimizer name (``"de"`` -> ``"DE"``).

    Raises:
        UnknownOptimizerError: with the list of valid names.
    """
    return uavcore.OPTIMIZERS[name].name


@dataclass(frozen=True)
class PlannerParams:
    """A consistent snapshot of the parameters (replaced as a whole on every accepted set)."""

    optimizer: str = "DE"
    waypoints: int = 10
    budget_base: int = 1000
    budget_evaluations: int = 0
    seed: int = 1
    time_limit: float = 0.0
    altitude_min: float = 100.0
    altitude_max: float = 200.0
    default_altitude: float = 150.0
    instance: str = uavcore.DEFAULT_INSTANCE
    heightmap_resolution: float = 1.0
    heightmap_origin_x: float = 0.0
    heightmap_origin_y: float = 0.0
    max_map_cells: int = 4_000_000
    progress_rate: float = 5.0
    terrain_clearance: bool = False
    finite_height_threats: bool = False
    parallel_kernel: bool = False
    warm_start: bool = False
    record: bool = False
    record_dir: str = "out/node_bag"
    warmup: bool = True

    @property
    def budget(self) -> int:
        """Evaluations per request: ``budget_evaluations`` or ``3 * waypoints * budget_base``."""
        return self.budget_evaluations if self.budget_evaluations > 0 else 3 * self.waypoints * self.budget_base

    def model_options(self) -> uavcore.ModelOptions:
        """The cost-model options selected by the extended-mode switches."""
        return uavcore.ModelOptions(terrain_clearance=self.terrain_clearance,
                                    finite_height_threats=self.finite_height_threats)

    def to_dict(self) -> dict[str, Any]:
        """All values by name (for records and diagnostics)."""
        return dataclasses.asdict(self)


def _cross_check(values: Mapping[str, Any]) -> str | None:
    if not values["altitude_min"] < values["altitude_max"]:
        return (f"altitude band must satisfy altitude_min < altitude_max, got "
                f"{values['altitude_min']} >= {values['altitude_max']}")
    return None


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
            p = node.declare_parameter(spec.name, spec.default, spec.descriptor())
            value = p.value
        except ParameterException as exc:  # wrong type / out of range override
            problems.append(f"parameter {spec.name}: {exc}; using the default {spec.default!r}")
            if node.has_parameter(spec.name):
                node.undeclare_parameter(spec.name)
            p = node.declare_parameter(spec.name, spec.default, spec.descriptor(), ignore_override=True)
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
    reason = _cross_check(values)
    if reason is not None:
        problems.append(f"{reason}; using the defaults {_BY_NAME['altitude_min'].default}, "
                        f"{_BY_NAME['altitude_max'].default}")
        values["altitude_min"] = _BY_NAME["altitude_min"].default
        values["altitude_max"] = _BY_NAME["altitude_max"].default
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
        spec = _BY_NAME.get(p.name)
        if spec is None:
            continue
        if spec.read_only:
            return f"{p.name} is read-only (set it at start-up with -p or --params-file)"
        reason = spec.check(p.value)
        if reason is not None:
            return reason
        values[p.name] = p.value
    return _cross_check(values)


def apply_changes(changes: Iterable[Parameter], current: PlannerParams) -> PlannerParams:
    """The parameters after an accepted change set (numbers coerced, optimizer canonical)."""
    kw: dict[str, Any] = {}
    for p in changes:
        spec = _BY_NAME.get(p.name)
        if spec is None:
            continue
        v = p.value
        if isinstance(spec.default, float):
            v = float(v)
        if p.name == "optimizer":
            v = canonical_optimizer(v)
        kw[p.name] = v
    return dataclasses.replace(current, **kw)
