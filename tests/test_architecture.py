"""The architecture of uavcore, checked on its source (AST, nothing imported): see
docs/architecture.md (section uavcore)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
UAVCORE = ROOT / "uavcore"

# uav-bench replay talks to a running node (rclpy); it moves to uav_planner, the ROS side, and
# this exception goes with it.
MOVES_TO_UAV_PLANNER = {"uavcore/cli/cmd_replay.py"}


def _files() -> list[Path]:
    return sorted(UAVCORE.rglob("*.py"))


def _rel(f: Path) -> str:
    return f.relative_to(ROOT).as_posix()


def test_uavcore_imports_no_rclpy() -> None:
    """uavcore never imports rclpy (nor any ROS client library), at module level or inside a function."""
    bad = []
    for f in _files():
        if _rel(f) in MOVES_TO_UAV_PLANNER:
            continue
        for node in ast.walk(ast.parse(f.read_text(), _rel(f))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            bad += [f"{_rel(f)}:{node.lineno}: {n}" for n in names if n.split(".")[0] in ("rclpy", "rclcpp")]
    assert not bad, f"uavcore must not import rclpy: {bad}"
