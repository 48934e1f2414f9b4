"""Shared by the record-folder fault tests: what "the node still serves" means, and a folder's bytes."""

from __future__ import annotations

from pathlib import Path

from _rosnode import RunningNode, whole_path

from uav_planner.ros.client import make_pose

QUICK = ("-p", "waypoints:=4", "-p", "budget_evaluations:=1200", "-p", "progress_rate:=0.0")
GOAL = (800.0, 800.0)


def folder_bytes(folder: Path) -> dict[str, bytes]:
    """Every plain file of ``folder`` by name, with its bytes."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def serves(node: RunningNode) -> dict[str, str]:
    """A goal is planned and published, and get_plan answers with a path; the goal's values."""
    plan, v = node.client.send_goal(*GOAL)
    assert v is not None and v["status"] == "OK", v
    assert whole_path(plan, 4)
    got = node.client.call_get_plan(make_pose(GOAL[0] - 50.0, GOAL[1]))
    assert whole_path(got, 4)
    return v
