"""ROS-free tests of the node's adapters: message conversions, parameters, the planning
step, status codes and recording (no rclpy context, no DDS)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from visualization_msgs.msg import Marker, MarkerArray

import uavcore
from uav_planner.core import geometry as geo
from uav_planner.core.errors import (
    FrameError,
    GoalOutsideMapError,
    InvalidMapError,
    InvalidThreatsError,
    PlanStatus,
    StartOutsideMapError,
    status_of,
)
from uav_planner.core.planner import Environment, PlanRequest, plan
from uav_planner.ros import diagnostics as diag
from uav_planner.ros import markers, msgs
from uav_planner.ros.parameters import PlannerParams, apply_changes, validate_changes
from uavcore import records

REPO = Path(__file__).resolve().parent.parent


# ------------------------------------------------------------------ geometry and poses
def test_geometry_round_trip_and_extent() -> None:
    g = geo.MapGeometry(rows=30, cols=40, resolution=2.5, origin_x=-10.0, origin_y=5.0)
    x, y = g.to_map(1.0, 1.0)
    assert (x, y) == (-10.0 + 1.25, 5.0 + 1.25)  # centre of cell (row 0, col 0)
    assert g.to_cell(*g.to_map(17.3, 4.2)) == pytest.approx((17.3, 4.2))
    assert g.extent == pytest.approx((-8.75, -10 + 39.5 * 2.5, 6.25, 5 + 29.5 * 2.5))
    assert g.contains_cell(1.0, 30.0) and not g.contains_cell(0.99, 3.0) and not g.contains_cell(3.0, 30.01)
    with pytest.raises(InvalidMapError, match="resolution"):
        geo.MapGeometry(10, 10, 0.0)
    with pytest.raises(InvalidMapError, match="at least 2x2"):
        geo.MapGeometry(1, 10)


def test_pose_position_checks_frame_and_finiteness() -> None:
    p = PoseStamped()
    p.header.frame_id = "map"
    p.pose.position.x, p.pose.position.y, p.pose.position.z = 1.0, 2.0, 3.0
    assert msgs.pose_position(p, "goal") == (1.0, 2.0, 3.0)
    w = PoseWithCovarianceStamped()
    w.header.frame_id = ""
    w.pose.pose.position.x = 4.0
    assert msgs.pose_position(w, "start") == (4.0, 0.0, 0.0)
    p.header.frame_id = "odom"
    with pytest.raises(FrameError, match="'odom'"):
        msgs.pose_position(p, "goal")
    p.header.frame_id = "map"
    p.pose.position.x = math.nan
    with pytest.raises(GoalOutsideMapError, match="not finite"):
        msgs.pose_position(p, "goal")


def test_endpoint_altitudes_and_bounds() -> None:
    H = np.arange(12.0).reshape(3, 4) * 10.0
    g = geo.MapGeometry(3, 4, 1.0)
    # z == 0 -> default altitude above ground
    assert geo.endpoint_to_cell((2.5, 1.5, 0.0), g, H, 150.0) == pytest.approx([3.0, 2.0, 150.0])
    # otherwise absolute: ground at cell (x=3, y=2) is H[1, 2] = 60
    assert geo.endpoint_to_cell((2.5, 1.5, 100.0), g, H, 150.0) == pytest.approx([3.0, 2.0, 40.0])
    with pytest.raises(GoalOutsideMapError, match="below the terrain"):
        geo.endpoint_to_cell((2.5, 1.5, 50.0), g, H, 150.0, "goal")
    with pytest.raises(StartOutsideMapError, match="outside the map"):
        geo.endpoint_to_cell((-0.1, 1.5, 0.0), g, H, 150.0, "start")


# ------------------------------------------------------------------ heightmaps
def test_heightmap_image_round_trip_little_and_big_endian_with_padding() -> None:
    H = np.random.default_rng(3).uniform(-50, 400, (7, 9)).astype(np.float32).astype(np.float64)
    img = msgs.heightmap_to_image(H)
    assert (img.encoding, img.height, img.width, img.step) == ("32FC1", 7, 9, 36)
    assert np.array_equal(msgs.image_to_heightmap(img, 1000), H)
    big = Image(height=7, width=9, encoding="32FC1", is_bigendian=1, step=40)
    rows = np.zeros((7, 40), dtype=np.uint8)
    rows[:, :36] = np.frombuffer(H.astype(">f4").tobytes(), dtype=np.uint8).reshape(7, 36)
    big.data = rows.tobytes()
    assert np.array_equal(msgs.image_to_heightmap(big, 1000), H)


@pytest.mark.parametrize(("change", "words"), [
    ({"encoding": "mono16"}, "encoding 'mono16' is not supported"),
    ({"height": 8}, "expected step x height"),
    ({"step": 8}, "smaller than width"),
    ({"height": 1, "step": 36, "data": b"\0" * 36}, "at least 2x2"),
], ids=["encoding", "data-size", "step", "too-small"])
def test_bad_heightmap_images(change: dict, words: str) -> None:
    img = msgs.heightmap_to_image(np.zeros((7, 9)))
    for k, v in change.items():
        setattr(img, k, v)
    with pytest.raises(InvalidMapError, match=words):
        msgs.image_to_heightmap(img, 1000)


def test_non_finite_and_oversized_heightmaps() -> None:
    H = np.zeros((5, 5))
    H[3, 1] = np.nan
    with pytest.raises(InvalidMapError, match="non-finite value.*row 3, col 1"):
        msgs.image_to_heightmap(msgs.heightmap_to_image(H), 100)
    H[3, 1] = -np.inf
    with pytest.raises(InvalidMapError, match="non-finite"):
        msgs.image_to_heightmap(msgs.heightmap_to_image(H), 100)
    with pytest.raises(InvalidMapError, match="exceeds the limit max_map_cells = 24"):
        msgs.image_to_heightmap(msgs.heightmap_to_image(np.zeros((5, 5))), 24)


# ------------------------------------------------------------------ threats
def _cyl(mid: int, x: float, y: float, d: float, h: float = 100.0, action: int = Marker.ADD,
         type_: int = Marker.CYLINDER, ns: str = "threats") -> Marker:
    m = Marker(ns=ns, id=mid, type=type_, action=action)
    m.header.frame_id = "map"
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, 20.0 + h / 2
    m.scale.x = m.scale.y = d
    m.scale.z = h
    return m


def test_threat_markers_add_modify_delete_deleteall() -> None:
    ts = msgs.apply_threat_markers({}, MarkerArray(markers=[_cyl(0, 10, 20, 8), _cyl(1, 30, 40, 6)]))
    assert ts[("threats", 0)] == geo.Threat(10.0, 20.0, 20.0, 4.0, 100.0)
    assert set(ts) == {("threats", 0), ("threats", 1)}
    edits = MarkerArray(markers=[_cyl(0, 11, 21, 10), _cyl(1, 0, 0, 1, action=Marker.DELETE)])
    ts2 = msgs.apply_threat_markers(ts, edits)
    assert set(ts2) == {("threats", 0)} and ts2[("threats", 0)].radius == 5.0
    assert set(ts) == {("threats", 0), ("threats", 1)}  # the input is not modified
    ts3 = msgs.apply_threat_markers(ts2, MarkerArray(markers=[Marker(action=Marker.DELETEALL), _cyl(7, 1, 2, 3)]))
    assert set(ts3) == {("threats", 7)}


@pytest.mark.parametrize(("marker", "words"), [
    (_cyl(0, 1, 2, 0.0), "degenerate: diameter"),
    (_cyl(0, 1, 2, -3.0), "degenerate: diameter"),
    (_cyl(0, 1, 2, 3.0, h=0.0), "degenerate: height"),
    (_cyl(0, 1, 2, 3.0, type_=Marker.SPHERE), "only CYLINDER"),
    (_cyl(0, math.inf, 2, 3.0), "non-finite"),
    (_cyl(0, 1, 2, 3.0, action=5), "unsupported action"),
])
def test_bad_threat_markers_leave_the_set_unchanged(marker: Marker, words: str) -> None:
    before = {("threats", 3): geo.Threat(1, 1, 0, 1)}
    with pytest.raises(InvalidThreatsError, match=words):
        msgs.apply_threat_markers(before, MarkerArray(markers=[_cyl(9, 5, 5, 2), marker]))
    assert set(before) == {("threats", 3)}


def test_threats_cells_markers_round_trip() -> None:
    g = geo.MapGeometry(100, 100, 2.0, 10.0, 10.0)
    ts = {("a", 0): geo.Threat(50.0, 60.0, 5.0, 8.0, 40.0), ("a", 1): geo.Threat(500.0, 60.0, 5.0, 8.0),
          ("b", 2): geo.Threat(30.0, 30.0, 0.0, 4.0)}
    cells, heights, kept, dropped = geo.threats_to_cells(ts, g)
    assert dropped == [("a", 1)] and kept == [("a", 0), ("b", 2)]
    assert cells[0] == pytest.approx([20.5, 25.5, 5.0, 4.0]) and heights[0] == 40.0
    back = geo.threats_from_cells(cells, heights, g)
    assert math.isclose(back[("threats", 0)].x, 50.0) and math.isclose(back[("threats", 0)].radius, 8.0)
    arr = markers.threats_to_markers(ts, display_top=300.0)
    assert arr.markers[0].action == Marker.DELETEALL and all(m.header.frame_id == "map" for m in arr.markers)
    again = msgs.apply_threat_markers({}, arr)
    assert set(again) == set(ts)
    assert again[("a", 0)] == ts[("a", 0)]
    assert again[("a", 1)].height == pytest.approx(295.0)  # unbounded drawn up to display_top


def test_terrain_markers_downsample_and_frame() -> None:
    H = np.add.outer(np.arange(50.0), np.arange(60.0))
    arr = markers.terrain_to_markers(H, geo.MapGeometry(50, 60, 1.0), max_side=10)
    m = arr.markers[0]
    assert m.type == Marker.TRIANGLE_LIST and m.header.frame_id == "map"
    assert len(m.points) % 3 == 0 and len(m.points) == len(m.colors) and len(m.points) <= 11 * 11 * 6
    zs = [p.z for p in m.points]
    assert min(zs) == 0.0 and max(zs) == 49.0 + 59.0


# ------------------------------------------------------------------ paths and diagnostics
def test_path_msg_positions_and_orientation() -> None:
    g = geo.MapGeometry(10, 10, 2.0, 100.0, 200.0)
    pts = np.array([[1.0, 1.0, 10.0], [2.0, 1.0, 10.0], [2.0, 3.0, 14.0]])
    msg = msgs.path_to_msg(pts, g)
    assert msg.header.frame_id == "map" and len(msg.poses) == 3
    assert np.allclose(msgs.path_msg_to_array(msg), [[101, 201, 10], [103, 201, 10], [103, 205, 14]])
    q0 = msg.poses[0].pose.orientation  # heading east, level: identity
    assert (q0.w, q0.x, q0.y, q0.z) == pytest.approx((1, 0, 0, 0))
    q1 = msg.poses[1].pose.orientation  # heading north (yaw 90 deg), climbing
    assert math.isclose(math.hypot(q1.w, q1.x, q1.y, q1.z), 1.0) and q1.z > 0.5
    assert msgs.path_msg_to_array(PathMsg()).shape == (0, 3)


def test_diagnostics_key_values() -> None:
    arr = diag.diagnostics(2, "bad", {"feasible": True, "total": math.inf, "nfev": 3, "x": None, "f": 0.1})
    st = arr.status[0]
    assert st.level == b"\x02" and st.message == "bad"
    assert [(kv.key, kv.value) for kv in st.values] == [("feasible", "true"), ("total", "inf"), ("nfev", "3"),
                                                       ("x", ""), ("f", "0.1")]
    assert diag.diagnostics(b"\x01", "w", {}).status[0].level == b"\x01"
    with pytest.raises(ValueError, match="level"):
        diag.diagnostics(7, "x", {})


def test_message_examples_parse() -> None:
    ex = REPO / "msg_examples"
    goal = msgs.fill_message(PoseStamped(), yaml.safe_load((ex / "goal.yaml").read_text()))
    assert goal.header.frame_id == "map" and goal.pose.position.x == 800.0
    start = msgs.fill_message(PoseWithCovarianceStamped(), yaml.safe_load((ex / "start.yaml").read_text()))
    assert start.pose.pose.position.y == 140.0
    threats = msgs.fill_message(MarkerArray(), yaml.safe_load((ex / "threats.yaml").read_text()))
    ts = msgs.apply_threat_markers({("threats", 5): geo.Threat(0, 0, 0, 1)}, threats)
    assert set(ts) == {("threats", 0), ("threats", 1)} and ts[("threats", 0)].radius == 80.0
    hm = yaml.safe_load((ex / "heightmap.yaml").read_text())
    H = msgs.image_to_heightmap(msgs.heightmap_to_image(np.array(hm["heights"])), 10_000)
    assert H.shape == (16, 16)
    with pytest.raises(ValueError, match="no field 'nope'"):
        msgs.fill_message(PoseStamped(), {"nope": 1})


# ------------------------------------------------------------------ parameters
def test_parameter_validation_reasons() -> None:
    cur = PlannerParams(optimizer="RS")
    assert validate_changes([Parameter("waypoints", value=12)], cur) is None
    assert "out of range [1, 100]" in validate_changes([Parameter("waypoints", value=0)], cur)
    assert "budget_base = 0 is out of range" in validate_changes([Parameter("budget_base", value=0)], cur)
    reason = validate_changes([Parameter("optimizer", value="FOO")], cur)
    assert "unknown optimizer 'FOO'" in reason and "RS" in reason
    assert "read-only" in validate_changes([Parameter("instance", value="3")], cur)
    assert "altitude_min < altitude_max" in validate_changes([Parameter("altitude_max", value=50.0)], cur)
    band = [Parameter("altitude_max", value=300.0), Parameter("altitude_min", value=250.0)]
    assert validate_changes(band, cur) is None
    assert "must be of type int" in validate_changes([Parameter("seed", value="x")], cur)
    new = apply_changes([Parameter("time_limit", value=2), Parameter("waypoints", value=4)], cur)
    assert new.time_limit == 2.0 and isinstance(new.time_limit, float) and new.budget == 3 * 4 * 1000
    assert PlannerParams(budget_evaluations=77).budget == 77


def test_packaging_exposes_ros2_run_files() -> None:
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())
    df = cfg["tool"]["setuptools"]["data-files"]
    assert df["share/ament_index/resource_index/packages"] == ["uav_planner/resource/uav_planner"]
    for files in df.values():
        for f in files:
            assert (REPO / f).is_file(), f
    assert (REPO / "uav_planner/scripts/uav_planner_node").stat().st_mode & 0o111
    assert cfg["project"]["scripts"]["uav-planner"] == "uav_planner.__main__:main"


# ------------------------------------------------------------------ planning step and status codes
@pytest.fixture(scope="module")
def small_env() -> Environment:
    H = 10.0 + np.add.outer(np.arange(60.0), np.arange(60.0)) * 0.5
    g = geo.MapGeometry(60, 60, 5.0)
    return Environment(H=H, geom=g, threats={("threats", 0): geo.Threat(150.0, 150.0, 0.0, 40.0)},
                       start=(10.0, 10.0, 0.0), source="test", constants={"drone_size": 1.0, "danger_dist": 10.0,
                                                                          "j_pen": 1e4})


def test_plan_ok_deterministic_and_in_map_frame(small_env: Environment) -> None:
    params = PlannerParams(optimizer="RS", waypoints=4, budget_evaluations=600)
    seen: list[np.ndarray] = []
    out = plan(small_env, params, PlanRequest(goal=(290.0, 280.0, 0.0)), progress=lambda pts, f, n: seen.append(pts))
    assert out.status == PlanStatus.OK and out.result.nfev == 600 and out.points.shape == (6, 3)
    assert out.points[0, :2] == pytest.approx(small_env.geom.to_cell(10.0, 10.0))
    assert seen and np.allclose(seen[-1], out.points)
    again = plan(small_env, params, PlanRequest(goal=(290.0, 280.0, 0.0)))
    assert np.array_equal(again.points, out.points)
    assert out.config["seed_used"] == 1 and out.config["params"]["optimizer"] == "RS"


@pytest.mark.parametrize(("req", "status"), [
    (PlanRequest(goal=(150.0, 160.0, 0.0)), PlanStatus.GOAL_OCCUPIED),
    (PlanRequest(goal=(250.0, 250.0, 0.0), start=(140.0, 150.0, 0.0)), PlanStatus.START_OCCUPIED),
    (PlanRequest(goal=(900.0, 250.0, 0.0)), PlanStatus.GOAL_OUTSIDE_MAP),
    (PlanRequest(goal=(250.0, 250.0, 0.0), start=(-30.0, 5.0, 0.0)), PlanStatus.START_OUTSIDE_MAP),
    (PlanRequest(goal=(10.0, 10.0, 0.0)), PlanStatus.GOAL_OCCUPIED),  # coincides with the start
])
def test_plan_endpoint_errors(small_env: Environment, req: PlanRequest, status: PlanStatus) -> None:
    out = plan(small_env, PlannerParams(optimizer="RS", waypoints=3, budget_evaluations=100), req)
    assert out.status == status and out.result is None and out.points is None and out.message


def test_plan_config_errors_and_cancellation(small_env: Environment) -> None:
    req = PlanRequest(goal=(290.0, 280.0, 0.0))
    out = plan(small_env, PlannerParams(optimizer="NOPE"), req)
    assert out.status == PlanStatus.INVALID_PLANNER and "valid names" in out.message
    out = plan(small_env, PlannerParams(optimizer="RS", waypoints=3, budget_evaluations=10**9),
               req, should_stop=lambda: True)
    assert out.status == PlanStatus.PREEMPTED
    out = plan(None, PlannerParams(optimizer="RS"), req)
    assert out.status == PlanStatus.NOT_READY


def test_no_valid_path_when_the_goal_is_walled_off() -> None:
    H = np.zeros((40, 40))
    g = geo.MapGeometry(40, 40, 1.0)
    wall = {("w", k): geo.Threat(20.0, 2.0 + 4.0 * k, 0.0, 3.0) for k in range(10)}
    env = Environment(H=H, geom=g, threats=wall, start=(5.0, 20.0, 0.0), source="wall",
                      constants={"drone_size": 1.0, "danger_dist": 10.0, "j_pen": 1e4})
    params = PlannerParams(optimizer="RS", waypoints=3, budget_evaluations=300)
    out = plan(env, params, PlanRequest(goal=(35.0, 20.0, 0.0)))
    assert out.status == PlanStatus.NO_VALID_PATH and not out.result.feasible and out.points is not None


def test_status_of_maps_uavcore_errors() -> None:
    from uavcore import errors as E

    assert status_of(E.UnknownOptimizerError("x")) == PlanStatus.INVALID_PLANNER
    assert status_of(E.BudgetError("x")) == PlanStatus.INVALID_CONFIG
    assert status_of(E.InvalidInstanceError("x")) == PlanStatus.INVALID_MAP
    assert status_of(E.NoFeasiblePathError("x")) == PlanStatus.NO_VALID_PATH
    assert status_of(E.PlanningCancelled("x")) == PlanStatus.PREEMPTED
    assert status_of(RuntimeError("x")) == PlanStatus.UNKNOWN
    assert status_of(InvalidMapError("x")) == PlanStatus.INVALID_MAP


def test_environment_from_instance_and_new_heightmap() -> None:
    inst = uavcore.load_instance(uavcore.DEFAULT_INSTANCE)
    env = Environment.from_instance(inst)
    assert env.geom.rows == inst.rows and len(env.threats) == inst.n_threats
    assert env.start[:2] == pytest.approx((inst.start[0] - 0.5, inst.start[1] - 0.5))
    small, outside = env.with_heightmap(np.zeros((100, 100)), geo.MapGeometry(100, 100, 1.0))
    assert small.threats == env.threats  # kept as received; only the requests on this map leave some out
    _, _, kept, left_out = geo.threats_to_cells(small.threats, small.geom, small.reach_margin_cells)
    assert left_out == outside and len(kept) + len(outside) == inst.n_threats
    assert all(max(abs(t.x - 50), abs(t.y - 50)) > 50 for k, t in small.threats.items() if k in outside)


def test_load_environment_from_suite_id_and_instance_file(tmp_path: Path) -> None:
    from uav_planner.core.planner import load_environment
    from uavcore.errors import InvalidInstanceError

    inst = uavcore.Instance.from_heightmap(np.ones((20, 30)), [[10, 10, 5]], [2, 2, 150], [28, 18, 150], id="mine")
    env = load_environment(str(inst.save(tmp_path / "mine.npz")))
    assert env.source == "mine" and (env.geom.rows, env.geom.cols) == (20, 30) and len(env.threats) == 1
    assert load_environment("uav56-v1/00").source == "uav56-v1/00"
    with pytest.raises(InvalidInstanceError, match="does not exist"):
        load_environment(str(tmp_path / "nope.npz"))
    with pytest.raises(InvalidInstanceError):
        load_environment("uav56-v9/00")


def test_recorder_writes_runs_and_failures(tmp_path: Path, small_env: Environment) -> None:
    from uav_planner.ros.recording import Recorder

    rec = Recorder(tmp_path / "bag", metadata={"instance": "test"})
    params = PlannerParams(optimizer="RS", waypoints=3, budget_evaluations=300)
    ok_req = PlanRequest(goal=(290.0, 280.0, 0.0), request_id=1)
    ok = plan(small_env, params, ok_req)
    path = msgs.path_to_msg(ok.points, small_env.geom)
    rec.record(ok_req, {**ok.config, "map_origin": [-2.5, -2.5]}, ok, path)
    bad_req = PlanRequest(goal=(150.0, 150.0, 0.0), request_id=2)
    bad = plan(small_env, params, bad_req)
    rec.record(bad_req, bad.config, bad, None)
    rec.close()
    runs = records.read_runs(tmp_path / "bag")
    assert [r.status for r in runs] == ["ok", "failed"]
    assert runs[0].nfev == 300 and runs[0].source == "node" and runs[0].config["status"] == "OK"
    assert np.allclose(runs[0].map_path()[:, :2], msgs.path_msg_to_array(path)[:, :2])
    assert "GOAL_OCCUPIED" in runs[1].error


def test_plan_warm_start_from_the_previous_request(small_env: Environment) -> None:
    req = PlanRequest(goal=(290.0, 280.0, 0.0))
    cold = PlannerParams(optimizer="DE", waypoints=4, budget_evaluations=600, seed=3)
    warm = dataclasses.replace(cold, warm_start=True, seed=4)
    first = plan(small_env, cold, req)
    assert first.config["warm_start"] is False
    # off (the default): the previous outcome is ignored, equal inputs give equal paths
    off = plan(small_env, cold, req, previous=first)
    assert off.config["warm_start"] is False and np.array_equal(off.points, first.points)
    # on, same start / goal / DV: the previous best is a row of the first population
    on = plan(small_env, warm, req, previous=first)
    assert on.config["warm_start"] is True and on.result.f <= first.result.f
    # on the changed scene the previous path is re-evaluated, the result is never worse than it
    moved = dataclasses.replace(small_env, threats={("threats", 0): geo.Threat(160.0, 140.0, 0.0, 45.0)})
    again = plan(moved, warm, req, previous=on)
    assert again.config["warm_start"] is True
    assert again.result.f <= float(again.problem.evaluate(on.result.x[None, :])[0])
    # another goal, another DV or no usable previous result: planned from scratch
    assert plan(small_env, warm, PlanRequest(goal=(280.0, 290.0, 0.0)), previous=on).config["warm_start"] is False
    assert plan(small_env, dataclasses.replace(warm, waypoints=5), req, previous=on).config["warm_start"] is False
    failed = plan(small_env, warm, PlanRequest(goal=(900.0, 250.0, 0.0)))
    assert plan(small_env, warm, req, previous=failed).config["warm_start"] is False


def test_markers_read_from_the_wire_keep_their_frames_as_sent_and_edit_as_rclpys() -> None:
    """The threats topic is read from the wire: an ordinary MarkerArray gives the same edits as
    rclpy's conversion; a frame with a NUL stays as sent (rclpy's would read ``map``)."""
    from rclpy.serialization import deserialize_message, serialize_message

    ms = []
    for i, (action, mtype) in enumerate([(Marker.ADD, Marker.CYLINDER), (Marker.DELETE, Marker.CYLINDER),
                                         (Marker.ADD, Marker.CUBE), (Marker.DELETEALL, Marker.CYLINDER)]):
        m = Marker()
        m.header.frame_id = "map"
        m.ns, m.id, m.type, m.action = f"ns{i}", 7 + i, mtype, action
        m.pose.position.x, m.pose.position.y, m.pose.position.z = 1.5 * i, -2.0, 3.25
        m.scale.x, m.scale.y, m.scale.z = 4.0, 4.0, 100.0 + i
        ms.append(m)
    raw = serialize_message(MarkerArray(markers=ms))
    assert msgs.marker_edits(msgs.markers_from_wire(raw)) == msgs.marker_edits(deserialize_message(raw, MarkerArray))
    ms[0].header.frame_id = "mapQx"
    raw = serialize_message(MarkerArray(markers=ms)).replace(b"mapQx", b"map\x00x")
    assert deserialize_message(raw, MarkerArray).markers[0].header.frame_id == "map"  # what rclpy makes of it
    assert msgs.marker_edits(msgs.markers_from_wire(raw))[0].frame_id == "map\x00x"
    with pytest.raises(Exception, match="sequence length"):
        msgs.markers_from_wire(b"\x00\x01\x00\x00\xff\xff\xff\x7f")
