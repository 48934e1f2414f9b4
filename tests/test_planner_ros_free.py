"""The planning side of the node is ROS-free: it imports in an interpreter where every ROS
package is blocked, and the blocker itself is shown to work on a module that does need ROS."""

from __future__ import annotations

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


def _run(body: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", _PRELUDE + textwrap.dedent(body)], cwd=REPO,
                          capture_output=True, text=True, timeout=300, check=False)


def test_planner_geometry_and_settings_import_without_ros() -> None:
    r = _run("""
        import uav_planner.core.planner, uav_planner.core.geometry, uav_planner.core.settings, uav_planner.core.errors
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
