"""The constants of the cost model in one place.

:class:`ModelOptions` holds everything that is not part of an instance (weights, angle
thresholds) plus the switches of the *extended* mode (docs/cost-model.md). The default is the
benchmark's faithful MATLAB cost. The options are packed into a flat float64 array
(:meth:`ModelOptions.pack`) that the Numba kernel reads by the ``P_*`` indices below,
so new switches extend the array without changing the kernel's signature.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from uavcore.errors import InvalidOptionError

__all__ = ["FAITHFUL", "PLANNER_J_PEN", "ModelOptions"]

# Indices into the packed parameter array read by the kernels.
P_XMIN, P_XMAX, P_YMIN, P_YMAX, P_ZMIN, P_ZMAX = 0, 1, 2, 3, 4, 5
P_DRONE, P_DANGER, P_JPEN = 6, 7, 8
P_W1, P_W2, P_W3, P_W4 = 9, 10, 11, 12
P_TURN_MAX, P_CLIMB_MAX = 13, 14
P_CLEARANCE, P_CLEAR_MARGIN, P_CLEAR_SAMPLES = 15, 16, 17
P_FINITE_THREATS = 18
P_LEN = 19


@dataclass(frozen=True, kw_only=True)
class ModelOptions:
    """Options of the cost model.

    Args:
        weights: (b1, b2, b3, b4) for length, threat, altitude, smoothness. Faithful: (5, 1, 10, 1).
        turning_max: turning angle (degrees) above which the angle is added to F4. Faithful: 45.
        climb_max: change of climb angle (degrees) above which it is added to F4. Faithful: 45.
        j_pen: override of the instance's collision penalty (``None`` keeps the instance's;
            ``math.inf`` reproduces SPSO's infinite penalty).
        terrain_clearance: extended mode: sample each segment and penalise (J_pen per segment)
            an absolute altitude below terrain + ``clearance_margin`` (the study's limitation 1).
        clearance_margin: metres of required clearance above the terrain (extended mode).
        clearance_samples: samples per segment for the clearance check (end points excluded).
        finite_height_threats: extended mode: a threat only counts where the segment's lower
            end point is below the threat's top (base + height); faithful threats are
            unbounded vertical cylinders.
        free_heading: extended mode (route oracle, docs/route-oracle.md): the azimuth bounds become
            ``[phi0 - pi, phi0 + pi]`` instead of the faithful ``phi0 +- pi/4`` cone, so any planar
            route is expressible; the turning penalty (F4) still smooths. Only the bounds change
            (:class:`~uavcore.model.Problem`); the kernels decode any phi with sin/cos.
    """

    weights: tuple[float, float, float, float] = (5.0, 1.0, 10.0, 1.0)
    turning_max: float = 45.0
    climb_max: float = 45.0
    j_pen: float | None = None
    terrain_clearance: bool = False
    clearance_margin: float = 0.0
    clearance_samples: int = 12
    finite_height_threats: bool = False
    free_heading: bool = False  # route oracle (docs/route-oracle.md): only Problem's phi bounds read it

    def __post_init__(self) -> None:
        try:
            weights = tuple(float(w) for w in self.weights)
        except (TypeError, ValueError):
            weights = ()
        if len(weights) != 4 or not all(math.isfinite(w) and w >= 0 for w in weights):
            msg = f"weights must be four finite non-negative numbers, got {self.weights!r}"
            raise InvalidOptionError(msg)
        object.__setattr__(self, "weights", weights)
        for name in ("turning_max", "climb_max", "clearance_margin", "clearance_samples"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                msg = f"{name} must be a number, got {v!r}"
                raise InvalidOptionError(msg)
        if self.j_pen is not None and (isinstance(self.j_pen, bool)
                                       or not isinstance(self.j_pen, (int, float, np.integer, np.floating))):
            msg = f"j_pen must be a positive number, inf or None, got {self.j_pen!r}"
            raise InvalidOptionError(msg)
        for name in ("turning_max", "climb_max"):
            v = getattr(self, name)
            if not (0.0 <= v <= 180.0):
                msg = f"{name} must be in [0, 180] degrees, got {v}"
                raise InvalidOptionError(msg)
        if self.j_pen is not None and not (self.j_pen > 0):
            msg = f"j_pen must be positive (or inf), got {self.j_pen}"
            raise InvalidOptionError(msg)
        if not (math.isfinite(self.clearance_margin) and self.clearance_margin >= 0):
            msg = f"clearance_margin must be a finite non-negative number, got {self.clearance_margin}"
            raise InvalidOptionError(msg)
        if not math.isfinite(self.clearance_samples) or int(self.clearance_samples) != self.clearance_samples \
                or self.clearance_samples < 1:
            msg = f"clearance_samples must be a positive integer, got {self.clearance_samples}"
            raise InvalidOptionError(msg)
        object.__setattr__(self, "clearance_samples", int(self.clearance_samples))
        for name in ("terrain_clearance", "finite_height_threats", "free_heading"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                msg = f"{name} must be True or False, got {getattr(self, name)!r}"
                raise InvalidOptionError(msg)
            object.__setattr__(self, name, bool(getattr(self, name)))

    @property
    def extended(self) -> bool:
        """True when any extended-mode switch is on."""
        return self.terrain_clearance or self.finite_height_threats or self.free_heading

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly representation (for records)."""
        d = asdict(self)
        d["weights"] = list(self.weights)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, object]) -> ModelOptions:
        """Inverse of :meth:`to_dict`.

        Raises:
            InvalidOptionError: an unknown key or an invalid value.
        """
        kw = dict(d)
        unknown = sorted(set(kw) - {f.name for f in fields(cls)})
        if unknown:
            msg = f"unknown model option(s) {unknown}; valid: {sorted(f.name for f in fields(cls))}"
            raise InvalidOptionError(msg)
        if "weights" in kw:
            kw["weights"] = tuple(kw["weights"])  # type: ignore[arg-type]
        return cls(**kw)  # type: ignore[arg-type]

    def pack(
        self,
        *,
        xmin: float,
        xmax: float,
        ymin: float,
        ymax: float,
        zmin: float,
        zmax: float,
        drone_size: float,
        danger_dist: float,
        j_pen: float,
    ) -> np.ndarray:
        """Pack instance constants and these options into the kernel's parameter array."""
        p = np.zeros(P_LEN, dtype=np.float64)
        p[P_XMIN], p[P_XMAX], p[P_YMIN], p[P_YMAX] = xmin, xmax, ymin, ymax
        p[P_ZMIN], p[P_ZMAX] = zmin, zmax
        p[P_DRONE], p[P_DANGER] = drone_size, danger_dist
        p[P_JPEN] = self.j_pen if self.j_pen is not None else j_pen
        p[P_W1], p[P_W2], p[P_W3], p[P_W4] = self.weights
        p[P_TURN_MAX], p[P_CLIMB_MAX] = self.turning_max, self.climb_max
        p[P_CLEARANCE] = 1.0 if self.terrain_clearance else 0.0
        p[P_CLEAR_MARGIN] = self.clearance_margin
        p[P_CLEAR_SAMPLES] = float(self.clearance_samples)
        p[P_FINITE_THREATS] = 1.0 if self.finite_height_threats else 0.0
        return p


FAITHFUL = ModelOptions()
"""The benchmark's MATLAB cost (docs/cost-model.md)."""


PLANNER_J_PEN: float = 1e6
"""The collision penalty of the planner node's default model (with ``free_heading=True`` and
route seeding; docs/route-oracle.md): large enough that no path with a collision costs less than a
threat-free one. The faithful 1e4 is less than the length term of a long route over rough terrain,
so there a cost-optimal path may cross a threat. The benchmark keeps the faithful value."""
