"""Offline half of ``uav-bench replay``: which recorded node requests to re-issue, with which
node parameters, and how to compare the new answer with the recorded path.

The ROS half (``uav_planner.ros.replay``, ``uav-bench replay``) imports ``rclpy`` when it runs; this module is
ROS-free.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavcore.records.record import RunRecord

__all__ = ["LEGACY_PARAMETERS", "REPLAY_PARAMETERS", "PathComparison", "ReplayItem", "compare_paths", "replay_plan"]

REPLAY_PARAMETERS = ("optimizer", "waypoints", "budget_base", "budget_evaluations", "seed", "time_limit",
                     "altitude_min", "altitude_max", "default_altitude", "terrain_clearance",
                     "finite_height_threats", "free_heading", "seed_route", "collision_penalty")
"""Node parameters set before each replayed request (when recorded), so the same seed and
inputs must give the same path. ``seed`` is set to the seed the node actually used."""

LEGACY_PARAMETERS = {"free_heading": False, "seed_route": False, "collision_penalty": 1e4}
"""What a node that recorded none of these parameters ran with (the study's encoding, no route
seeding, the faithful collision penalty): set on replay when a record does not name them."""


@dataclass(frozen=True)
class ReplayItem:
    """One request to re-issue.

    Attributes:
        run: the recorded run.
        goal, start: ``(x, y, z)`` map metres (``start`` None: the node's current start).
        parameters: node parameter values to set first.
        expected: ``(N, 3)`` recorded path in the map frame; empty for a recorded failure or
            when the node published no path (``config["published_poses"] == 0``).
    """

    run: RunRecord
    goal: tuple[float, float, float]
    start: tuple[float, float, float] | None
    parameters: dict[str, Any] = field(default_factory=dict)
    expected: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))


def replay_plan(runs: list[RunRecord], *, include_failed: bool = False) -> tuple[list[ReplayItem], list[str]]:
    """The node requests among ``runs`` that can be replayed, and a reason for each one skipped."""
    items: list[ReplayItem] = []
    skipped: list[str] = []
    for r in runs:
        if r.source != "node":
            skipped.append(f"{r.run_id}: not a node request (source {r.source!r})")
            continue
        req = r.config.get("request")
        if not isinstance(req, dict) or req.get("goal") is None:
            skipped.append(f"{r.run_id}: the record has no request (config['request']['goal'])")
            continue
        if not r.ok and not include_failed:
            skipped.append(f"{r.run_id}: the recorded request failed ({r.error})")
            continue
        params_rec = r.config.get("params", {}) if isinstance(r.config.get("params"), dict) else {}
        params = {k: params_rec[k] for k in REPLAY_PARAMETERS if k in params_rec}
        if params_rec:
            params.update({k: v for k, v in LEGACY_PARAMETERS.items() if k not in params_rec})
        if r.config.get("seed_used") is not None:
            params["seed"] = int(r.config["seed_used"])
        elif isinstance(r.seed, int):
            params["seed"] = r.seed
        goal = tuple(float(v) for v in req["goal"])
        start = None if req.get("start") is None else tuple(float(v) for v in req["start"])
        # the node answers an empty plan when it publishes none (e.g. NO_VALID_PATH): expect that
        published = r.config.get("published_poses")
        empty = not r.ok or (published is not None and int(published) == 0)
        items.append(ReplayItem(run=r, goal=goal, start=start, parameters=params,  # type: ignore[arg-type]
                                expected=np.empty((0, 3)) if empty else r.map_path()))
    return items, skipped


@dataclass(frozen=True)
class PathComparison:
    """Result of :func:`compare_paths`: ``match``, the number of poses on both sides and the
    largest position deviation (metres; ``inf`` when the pose counts differ)."""

    match: bool
    expected_poses: int
    got_poses: int
    max_deviation: float

    def __str__(self) -> str:
        if self.match:
            return f"match ({self.got_poses} poses, max deviation {self.max_deviation:.3g} m)"
        if self.expected_poses != self.got_poses:
            return f"MISMATCH: {self.got_poses} poses, recorded {self.expected_poses}"
        return f"MISMATCH: max deviation {self.max_deviation:.6g} m over {self.got_poses} poses"


def compare_paths(expected: np.ndarray, got: np.ndarray, atol: float = 1e-6) -> PathComparison:
    """Compare a recorded and a replayed path (``(N, 3)`` map metres) pose by pose."""
    E = np.asarray(expected, dtype=np.float64).reshape(-1, 3)
    G = np.asarray(got, dtype=np.float64).reshape(-1, 3)
    if E.shape != G.shape:
        return PathComparison(False, len(E), len(G), float("inf"))
    dev = float(np.max(np.abs(E - G))) if len(E) else 0.0
    return PathComparison(bool(dev <= atol), len(E), len(G), dev)
