"""Route oracle: does a threat-free path exist (in the plane / in the decision space), which one,
and the decision vector that flies it (a warm start for any optimizer)."""

from uavcore.route.decision import DecisionResult, decision_route
from uavcore.route.fit import RouteFitError, encode_steps, fit_polyline
from uavcore.route.oracle import PlanarResult, collision_count, planar_route, route_is_clear

__all__ = ["DecisionResult", "PlanarResult", "RouteFitError", "collision_count", "decision_route",
           "encode_steps", "fit_polyline", "planar_route", "route_is_clear"]
