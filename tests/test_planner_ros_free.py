"""The planning side of the node (``uav_planner/core/``) is ROS-free: no module there imports a
ROS package (read from the source), it imports in an interpreter where every ROS package is
blocked, and the blocker itself is shown to work on a module that does need ROS. The folders'
import rules (``docs/architecture.md``) are checked from the source too."""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

_BLOCKED = ("rclpy", "rcl_interfaces", "builtin_interfaces", "geometry_msgs", "nav_msgs", "sensor_msgs",
            "visualization_msgs", "diagnostic_msgs", "std_msgs")

_PRELUDE = textwrap.dedent(f"""
    import importlib.abc, sys
    BLOCKED = {_BLOCKED!r}

    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in BLOCKED:
                raise ImportError("blocked ROS package: " + name)
            return None

    sys.meta_path.insert(0, Block())
""")


PACKAGE = REPO / "uav_planner"


def _imports(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in ``path`` (relative imports resolved in the package)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = ".".join(path.relative_to(REPO).with_suffix("").parts[:-1])
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = here.split(".")[: len(here.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            out += [(node.lineno, base)] + [(node.lineno, f"{base}.{a.name}") for a in node.names]
    return out


def _is_ros(module: str) -> bool:
    top = module.split(".")[0]
    return top in _BLOCKED or top.endswith(("_msgs", "_srvs", "_interfaces")) or top.startswith(("rcl", "rosidl"))


def _offenders(folder: str, bad: object) -> list[str]:
    return [f"{p.relative_to(REPO)}:{line}: {mod}" for p in sorted((PACKAGE / folder).rglob("*.py"))
            for line, mod in _imports(p) if bad(mod)]  # type: ignore[operator]


def test_core_imports_no_ros_package_in_its_source() -> None:
    assert (PACKAGE / "core" / "scheduler.py").exists()
    assert _offenders("core", _is_ros) == []


def test_the_folders_import_downwards_only() -> None:
    # core: uavcore and itself; ros: core and itself (and ROS); tools drive the node through ros
    assert _offenders("core", lambda m: m.startswith(("uav_planner.ros", "uav_planner.tools"))) == []
    assert _offenders("ros", lambda m: m.startswith("uav_planner.tools")) == []


def test_the_ast_check_sees_a_ros_import() -> None:
    hits = [mod for _, mod in _imports(PACKAGE / "ros" / "node.py") if _is_ros(mod)]
    assert "rclpy.node" in hits


def _run(body: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", _PRELUDE + textwrap.dedent(body)], cwd=REPO,
                          capture_output=True, text=True, timeout=300, check=False)


def test_planner_geometry_and_settings_import_without_ros() -> None:
    r = _run("""
        import uav_planner.core.planner, uav_planner.core.geometry, uav_planner.core.settings, uav_planner.core.errors
        import uav_planner.core.scheduler
        from uav_planner.core.planner import Environment, PlanRequest, plan
        from uav_planner.core.settings import SPECS, PlannerParams
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
        assert not loaded, loaded
        assert len(SPECS) == len(PlannerParams.__dataclass_fields__)
        from uav_planner.core.geometry import MapGeometry, ThreatEdit, apply_threat_edits, threats_to_cells
        ts = apply_threat_edits({}, [ThreatEdit(0, "t", 1, "add", x=10.0, y=20.0, z=50.0, diameter=8.0, height=100.0)])
        assert ts[("t", 1)].radius == 4.0 and ts[("t", 1)].z_base == 0.0
        cells, heights, kept, dropped = threats_to_cells(ts, MapGeometry(40, 40, 2.0))
        assert kept == [("t", 1)] and cells.tolist() == [[5.5, 10.5, 0.0, 2.0]] and heights.tolist() == [100.0]
        print("ROS-FREE OK")
    """)
    assert r.returncode == 0 and "ROS-FREE OK" in r.stdout, r.stderr


def test_the_blocker_stops_a_module_that_needs_ros() -> None:
    r = _run("""
        try:
            import uav_planner.ros.msgs
        except ImportError as exc:
            print("BLOCKED:", exc)
    """)
    assert r.returncode == 0 and "BLOCKED: blocked ROS package" in r.stdout, r.stdout + r.stderr
