"""The node's parameters as plain data: one table, no ROS.

:class:`PlannerParams` is the table: each field carries its default and, in its metadata,
the description, the inclusive range and the read-only flag. :data:`SPECS` is derived from
it (one :class:`ParamSpec` per field, in field order), so a parameter's default exists once.
:mod:`uav_planner.ros.parameters` declares these specs on a node; :mod:`uav_planner.core.planner`
reads a :class:`PlannerParams` without importing ROS.

Defaults that belong to the cost model are taken from :mod:`uavcore`, never re-typed: the
altitude band is :class:`uavcore.Instance`'s default ``zmin``/``zmax`` and the default
start/goal altitude is the suite's endpoint altitude (:data:`uavcore.suite.START_Z`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import uavcore
from uavcore.errors import UnknownOptimizerError
from uavcore.model.options import PLANNER_J_PEN
from uavcore.suite import START_Z

__all__ = ["SPECS", "ParamSpec", "PlannerParams", "canonical_optimizer", "cross_check"]

_INT_MAX = 2**31 - 1
_INSTANCE_DEFAULTS = {f.name: f.default for f in dataclasses.fields(uavcore.Instance)}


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


def canonical_optimizer(name: str) -> str:
    """The registry's spelling of an optimizer name (``"de"`` -> ``"DE"``).

    Raises:
        UnknownOptimizerError: with the list of valid names.
    """
    return uavcore.OPTIMIZERS[name].name


def _param(default: Any, description: str, lo: float | None = None, hi: float | None = None, *,
           read_only: bool = False) -> Any:
    """A :class:`PlannerParams` field: its default plus the rest of its :class:`ParamSpec`."""
    return field(default=default, metadata={"description": description, "lo": lo, "hi": hi, "read_only": read_only})


@dataclass(frozen=True)
class PlannerParams:
    """A consistent snapshot of the parameters (replaced as a whole on every accepted set).

    The fields are the parameter table: name, default, and (in the metadata) description,
    range and read-only flag of every declared parameter.
    """

    optimizer: str = _param("EA4eig", "optimizer: any uavcore registry name (uavcore.OPTIMIZERS), e.g. EA4eig, "
                            "LSHADE, DE, RS (default chosen by measurement: docs/route-oracle.md)")
    waypoints: int = _param(10, "free waypoints n (the study's DV); the path has n + 2 poses (fewer where "
                            "consecutive waypoints coincide)", 1, 100)
    budget_base: int = _param(1000, "base budget B: evaluations = 3 * waypoints * B (used when budget_evaluations "
                              "is 0)", 1, 10_000_000)
    budget_evaluations: int = _param(0, "evaluation budget per request; 0 = 3 * waypoints * budget_base",
                                     0, 1_000_000_000)
    seed: int = _param(1, "optimizer seed (same seed and inputs => same path); -1 = fresh entropy per request",
                       -1, _INT_MAX)
    time_limit: float = _param(0.0, "wall-time limit per request in seconds (the best path so far is returned); "
                               "0 = none", 0.0, 3600.0)
    altitude_min: float = _param(float(_INSTANCE_DEFAULTS["zmin"]),
                                 "lower edge of the altitude band above the terrain (m)", 0.0, 100_000.0)
    altitude_max: float = _param(float(_INSTANCE_DEFAULTS["zmax"]),
                                 "upper edge of the altitude band above the terrain (m)", 0.0, 100_000.0)
    default_altitude: float = _param(float(START_Z),
                                     "altitude above the terrain used for a start/goal pose with z = 0 (m)",
                                     0.0, 100_000.0)
    instance: str = _param(uavcore.DEFAULT_INSTANCE,
                           "environment at start-up: a suite id (uav56-v1/07 or 7) or an instance .npz file",
                           read_only=True)
    heightmap_resolution: float = _param(1.0, "metres per cell of heightmaps received on the heightmap topic",
                                         1e-6, 1e6)
    heightmap_origin_x: float = _param(0.0, "map x (m) of the outer corner of heightmap cell (row 0, col 0)",
                                       -1e9, 1e9)
    heightmap_origin_y: float = _param(0.0, "map y (m) of the outer corner of heightmap cell (row 0, col 0)",
                                       -1e9, 1e9)
    max_map_cells: int = _param(4_000_000, "largest accepted heightmap (rows * cols)", 4, 100_000_000)
    progress_rate: float = _param(5.0, "maximum rate (Hz) of best-so-far paths on ~/progress; 0 = off", 0.0, 100.0)
    progress_log_interval: float = _param(3.0, "seconds between the log lines of a plan in progress (optimizer, "
                                          "evaluations, best cost); 0 = off", 0.0, 3600.0)
    terrain_clearance: bool = _param(uavcore.FAITHFUL.terrain_clearance,
                                     "extended model: penalise segments below the terrain")
    finite_height_threats: bool = _param(uavcore.FAITHFUL.finite_height_threats,
                                         "extended model: threats are cylinders of finite height")
    free_heading: bool = _param(True, "extended model: any heading for every step (the turning penalty smooths), "
                                "so every planar route is expressible; false: the study's cone of +-45 deg around "
                                "the start-goal direction")
    seed_route: bool = _param(True, "warm-start each request from threat-free routes of the decision space: the "
                              "terrain-aware one (follows valleys) and the route oracle's shortest, fitted to the "
                              "waypoints (their evaluations count in the budget); also lets NO_VALID_PATH say whether "
                              "a route exists")
    collision_penalty: float = _param(PLANNER_J_PEN, "cost of one collision (J_pen): the planner's default makes a "
                                      "colliding path costlier than any threat-free one; the study's value is 1e4",
                                      1.0, 1e15)
    parallel_kernel: bool = _param(False, "evaluate large batches on all Numba threads (off: one thread; "
                                   "faster for population-sized batches when the CPU is shared)")
    warm_start: bool = _param(False, "re-planning with the same start, goal and waypoints starts from the previous "
                              "request's best path (one row of the initial population; never worse than it on "
                              "the new scene); off: every request is planned from scratch, so equal inputs give "
                              "equal paths")
    record: bool = _param(False, "record every request/response to MCAP (uavcore.records)")
    record_dir: str = _param("out/node_bag", "folder (rosbag2 bag) that recordings are written to; start-up only "
                             "(read-only at run time), normalised to an absolute path; never a .mcap file name",
                             read_only=True)
    warmup: bool = _param(True, "run a tiny planning call at start-up so the Numba kernels are loaded",
                          read_only=True)

    @property
    def budget(self) -> int:
        """Evaluations per request: ``budget_evaluations`` or ``3 * waypoints * budget_base``."""
        return self.budget_evaluations if self.budget_evaluations > 0 else 3 * self.waypoints * self.budget_base

    def model_options(self) -> uavcore.ModelOptions:
        """The cost-model options selected by the extended-mode switches, the heading encoding and the
        collision penalty (the rest: :data:`uavcore.FAITHFUL`)."""
        return dataclasses.replace(uavcore.FAITHFUL, terrain_clearance=self.terrain_clearance,
                                   finite_height_threats=self.finite_height_threats,
                                   free_heading=self.free_heading, j_pen=self.collision_penalty)

    def to_dict(self) -> dict[str, Any]:
        """All values by name (for records and diagnostics)."""
        return dataclasses.asdict(self)


SPECS: tuple[ParamSpec, ...] = tuple(ParamSpec(f.name, f.default, **f.metadata)
                                     for f in dataclasses.fields(PlannerParams))
"""Every declared parameter, derived from the fields of :class:`PlannerParams`."""

BY_NAME: dict[str, ParamSpec] = {s.name: s for s in SPECS}
"""The specs by parameter name."""


def cross_check(values: Mapping[str, Any]) -> str | None:
    """The cross-parameter rule (``altitude_min < altitude_max``): the reason it fails, or ``None``."""
    if not values["altitude_min"] < values["altitude_max"]:
        return (f"altitude band must satisfy altitude_min < altitude_max, got "
                f"{values['altitude_min']} >= {values['altitude_max']}")
    return None
