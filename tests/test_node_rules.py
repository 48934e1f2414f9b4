"""ROS-free tests of the node's trust rules: threats off the map, the goal altitude
band, the collision verdict, canonical names, whole-set validation, the empty frame and the
record folder policy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter

from uav_planner.core import geometry as geo
from uav_planner.core.errors import FrameError, PlanStatus
from uav_planner.core.planner import Environment, PlanRequest, plan
from uav_planner.ros import msgs
from uav_planner.ros.parameters import PlannerParams, apply_changes, validate_changes
from uav_planner.ros.recording import Recorder, RecordingUnavailableError, check_record_dir

CONST = {"drone_size": 1.0, "danger_dist": 10.0, "j_pen": 1e4}


def test_threats_off_the_map_are_kept_when_their_danger_zone_reaches_it() -> None:
    g = geo.MapGeometry(100, 100, 2.0)  # 200 m x 200 m; cells 1..100 lie at 1..199 m
    ts = {("t", 0): geo.Threat(-5.0, 100.0, 0.0, 20.0),   # centre off the map, reaches in
          ("t", 1): geo.Threat(-40.0, 100.0, 0.0, 20.0),  # 41 m = 20.5 cells off: R + D + S = 21 cells
          ("t", 2): geo.Threat(-60.0, 100.0, 0.0, 20.0),  # cannot matter
          ("t", 3): geo.Threat(100.0, 100.0, 0.0, 20.0)}  # on the map
    arr, heights, kept, dropped = geo.threats_to_cells(ts, g, margin_cells=11.0)
    assert kept == [("t", 0), ("t", 1), ("t", 3)] and dropped == [("t", 2)]
    assert arr.shape == (3, 4) and np.isinf(heights).all()


def _env() -> Environment:
    g = geo.MapGeometry(200, 200, 1.0)
    return Environment(H=np.zeros((200, 200)), geom=g, threats={("t", 0): geo.Threat(-5.0, 100.0, 0.0, 60.0)},
                       start=(40.0, 10.0, 0.0), source="t", constants=CONST)


def test_off_map_threat_is_planned_with_and_makes_the_goal_occupied() -> None:
    params = PlannerParams(optimizer="DE", waypoints=5, budget_evaluations=3000)
    out = plan(_env(), params, PlanRequest(goal=(40.0, 190.0, 0.0)))
    assert out.status == PlanStatus.OK and out.n_threats == 1 and out.dropped_threats == []
    assert out.result.extra["collisions"] == 0
    occ = plan(_env(), params, PlanRequest(goal=(20.0, 100.0, 0.0)))
    assert occ.status == PlanStatus.GOAL_OCCUPIED and "t/0" in occ.message


def test_goal_altitude_outside_the_band_is_refused() -> None:
    params = PlannerParams(optimizer="RS", waypoints=3, budget_evaluations=100)
    out = plan(_env(), params, PlanRequest(goal=(150.0, 150.0, 500.0)))  # 500 m above flat ground
    assert out.status == PlanStatus.GOAL_ALTITUDE_OUT_OF_BAND and out.result is None
    assert "outside the altitude band [100, 200]" in out.message
    # z = 0 means default_altitude, below the band (the start is given at 150 m: it is checked too)
    low = plan(_env().with_start((40.0, 10.0, 150.0)),
               PlannerParams(optimizer="RS", waypoints=3, budget_evaluations=100, default_altitude=50.0),
               PlanRequest(goal=(150.0, 150.0, 0.0)))
    assert low.status == PlanStatus.GOAL_ALTITUDE_OUT_OF_BAND


def test_no_valid_path_names_the_collisions() -> None:
    g = geo.MapGeometry(40, 40, 1.0)
    wall = {("w", k): geo.Threat(20.0, 2.0 + 4.0 * k, 0.0, 3.0) for k in range(10)}
    env = Environment(H=np.zeros((40, 40)), geom=g, threats=wall, start=(5.0, 20.0, 0.0), source="w", constants=CONST)
    params = PlannerParams(optimizer="RS", waypoints=3, budget_evaluations=300)
    out = plan(env, params, PlanRequest(goal=(35.0, 20.0, 0.0)))
    assert out.status == PlanStatus.NO_VALID_PATH and out.result.extra["collisions"] > 0
    assert f"{out.result.extra['collisions']} collision(s)" in out.message


def test_optimizer_names_are_canonical_and_sets_are_checked_whole() -> None:
    p = PlannerParams()
    assert apply_changes([Parameter("optimizer", value="lshade")], p).optimizer == "LSHADE"
    both = [Parameter("altitude_min", value=250.0), Parameter("altitude_max", value=300.0)]
    assert validate_changes(both, p) is None
    assert "altitude_min < altitude_max" in validate_changes(both[:1], p)
    assert "read-only" in validate_changes([Parameter("record_dir", value="/tmp/x")], p)


def test_empty_frame_id_means_map() -> None:
    from uav_planner.ros.client import make_pose

    assert msgs.pose_position(make_pose(1.0, 2.0, 3.0, frame_id=""), "goal") == (1.0, 2.0, 3.0)
    with pytest.raises(FrameError):
        msgs.pose_position(make_pose(1.0, 2.0, 3.0, frame_id="odom"), "goal")


def test_record_dir_policy(tmp_path: Path) -> None:
    assert check_record_dir(tmp_path / "a" / ".." / "bag") == tmp_path / "bag"
    with pytest.raises(RecordingUnavailableError, match="names an .mcap file"):
        check_record_dir(tmp_path / "x.mcap")
    (tmp_path / "file").write_text("x")
    with pytest.raises(RecordingUnavailableError, match="not a folder"):
        check_record_dir(tmp_path / "file")
    user = tmp_path / "user"
    user.mkdir()
    (user / "metadata.yaml").write_text("mine: true\n")
    with pytest.raises(RecordingUnavailableError, match="never overwrites"):
        Recorder(user)
    assert (user / "metadata.yaml").read_text() == "mine: true\n"
    # a folder the node recorded before is fine: its metadata.yaml is a rosbag2 index of .mcap files
    r = Recorder(tmp_path / "bag")
    r.close()
    r.close()  # idempotent
    again = Recorder(tmp_path / "bag")
    assert again.path.name == "bag_1.mcap"
    again.close()
