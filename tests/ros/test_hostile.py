"""Hostile inputs over real DDS: a node in a subprocess, the messages from this process.

Every subscribed topic (``goal_pose``, ``initialpose``, ``heightmap``, ``threats``) and the
``get_plan`` service is fed NaN, infinities, huge and empty values, odd frames (a NUL inside
``map`` included, sent as raw CDR: rclpy itself would cut it) and oversized messages. Each
case asserts the node's answer (the status code on ``~/cost``) and then that the node still
plans the next ordinary goal correctly: ``OK``, ``feasible``, a finite total, from the start to
the goal, and collision-free by the independent dense check of ``_checker.py``.

Also here: the cases of the second trust pass (a start 1e9 m up answered at once with bounded
memory, heights of +-1.7e308, threats outside a smaller map, a terrain wall with clearance on,
a goal above a finite cylinder, 30 concurrent ``get_plan`` callers) and a node whose address
space is capped (``RLIMIT_AS``) fed the worst cases.
"""

from __future__ import annotations

import math
import os
import resource
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from _checker import check_path
from _rosnode import RunningNode, close_node, start_node, whole_path
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.srv import GetPlan
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image
from visualization_msgs.msg import Marker, MarkerArray

import uavcore
from uav_planner.ros.client import cost_values, make_pose
from uav_planner.ros.msgs import heightmap_to_image, path_msg_to_array

pytestmark = pytest.mark.ros

SIZE = 400
START = (50.0, 50.0)
GOAL = (350.0, 330.0)
QUICK = ("-p", "waypoints:=5", "-p", "budget_evaluations:=3000", "-p", "progress_rate:=0.0")
INF, NAN = math.inf, math.nan


def _flat_instance(tmp: Path, size: int = SIZE) -> Path:
    # map metres = cell - 0.5 at 1 m/cell: the start lies at START in map
    inst = uavcore.Instance(H=np.zeros((size, size)), threats=None, start=[START[0] + 0.5, START[1] + 0.5, 150.0],
                            goal=[size - 1.0, size - 1.0, 150.0], id=f"flat{size}")
    return inst.save(tmp / f"flat{size}.npz")


@pytest.fixture(scope="module")
def node(tmp_path_factory: pytest.TempPathFactory) -> RunningNode:
    tmp = tmp_path_factory.mktemp("hostile")
    n = start_node(tmp, *QUICK, "-p", f"instance:={_flat_instance(tmp)}")
    yield n
    close_node(n)


# ------------------------------------------------------------------ helpers
def _wait_cost(node: RunningNode, n: int, pred, timeout: float = 10.0) -> dict[str, str] | None:  # noqa: ANN001
    return node.client.wait_for(lambda: next((v for v in map(cost_values, node.client.costs[n:]) if pred(v)), None),
                                timeout)


def _rejected(node: RunningNode, n: int, what: str, status: str, words: str = "", timeout: float = 10.0) -> None:
    v = _wait_cost(node, n, lambda v: v.get("input") == what, timeout)
    assert v is not None, f"no answer to the {what}; log:\n{node.log.read_text()[-3000:]}"
    assert v["status"] == status and words in v["error_msg"], v


def _ordinary(node: RunningNode, threats: tuple = ()) -> None:  # noqa: ANN001
    """The next ordinary goal is planned correctly (independent check of the path)."""
    plan, v = node.client.send_goal(*GOAL, timeout=90.0)
    assert v is not None and v["status"] == "OK" and v["feasible"] == "true", v
    assert math.isfinite(float(v["total"])), v
    pts = path_msg_to_array(plan)
    assert np.allclose(pts[0, :2], START) and np.allclose(pts[-1, :2], GOAL)
    chk = check_path(pts, threats)
    assert chk.collision_free, chk
    assert node.proc.poll() is None


def _rss_mb(node: RunningNode) -> float:
    for line in Path(f"/proc/{node.proc.pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return math.nan


def _start_msg(x: float, y: float, z: float = 0.0, frame: str = "map") -> PoseWithCovarianceStamped:
    s = PoseWithCovarianceStamped()
    s.header.frame_id = frame
    s.pose.pose.position.x, s.pose.pose.position.y, s.pose.pose.position.z = x, y, z
    s.pose.pose.orientation.w = 1.0
    return s


def _goal_msg(x: float, y: float, z: float = 0.0, frame: str = "map") -> PoseStamped:
    g = PoseStamped()
    g.header.frame_id = frame
    g.pose.position.x, g.pose.position.y, g.pose.position.z = x, y, z
    g.pose.orientation.w = 1.0
    return g


def _with_nul_frame(msg: PoseStamped | PoseWithCovarianceStamped | Image) -> bytes:
    """``msg`` serialized with the frame ``"map\\x00x"`` (rclpy would cut a Python string at the NUL)."""
    msg.header.frame_id = "mapQx"
    raw = serialize_message(msg)
    assert raw.count(b"mapQx") == 1
    return raw.replace(b"mapQx", b"map\x00x")


def _reset_start(node: RunningNode) -> None:
    node.client.start_pub.publish(_start_msg(*START))
    node.client.wait_for(lambda: False, 0.4)


def _image(H: np.ndarray, encoding: str = "64FC1", frame: str = "map") -> Image:
    img = Image()
    img.header.frame_id = frame
    img.height, img.width = int(H.shape[0]), int(H.shape[1])
    img.encoding = encoding
    dt = "<f8" if encoding == "64FC1" else "<f4"
    img.step = img.width * np.dtype(dt).itemsize
    img.data = np.ascontiguousarray(H, dtype=dt).tobytes()
    return img


def _flat_map(node: RunningNode, H: np.ndarray | None = None) -> None:
    """Give the node a heightmap (default: the flat SIZE x SIZE one it started with) and wait for it."""
    seen = node.log.read_text().count("m/cell received")
    node.client.heightmap_pub.publish(heightmap_to_image(np.zeros((SIZE, SIZE)) if H is None else H))
    assert node.client.wait_for(lambda: node.log.read_text().count("m/cell received") > seen, 15.0)
    node.client.wait_for(lambda: False, 0.3)


def _cyl(mid: int, x: float, y: float, r: float, height: float = 1000.0, z_base: float = 0.0, ns: str = "h",
         frame: str = "map") -> Marker:
    m = Marker()
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = ns, mid, Marker.CYLINDER, Marker.ADD
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z_base + height / 2
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = 2 * r
    m.scale.z = height
    return m


def _threats(node: RunningNode, *markers: Marker, clear: bool = True) -> None:
    """Publish valid threat markers (a DELETEALL first) and wait until the node took them in."""
    ms = []
    if clear:
        c = Marker(action=Marker.DELETEALL)
        c.header.frame_id = "map"
        ms.append(c)
    seen = node.log.read_text().count("threats updated:")
    node.client.threats_pub.publish(MarkerArray(markers=[*ms, *markers]))
    assert node.client.wait_for(lambda: node.log.read_text().count("threats updated:") > seen, 60.0), \
        node.log.read_text()[-2000:]


# ------------------------------------------------------------------ the independent checker itself
def test_the_checker_finds_what_it_must() -> None:
    line = np.array([[0.0, 0.0, 150.0], [100.0, 0.0, 150.0]])
    assert not check_path(line, [(50.0, 3.0, 0.0, 2.5, INF)]).collision_free  # 3 m < R + D = 3.5 m
    assert check_path(line, [(50.0, 4.0, 0.0, 2.5, INF)]).collision_free
    assert check_path(line, [(50.0, 0.0, 0.0, 10.0, 100.0)]).collision_free  # flies over a finite cylinder
    H = np.zeros((10, 120))
    H[:, 60] = 1000.0  # one cell wide: map x in [60, 61)
    chk = check_path(line + [0.0, 5.0, 0.0], terrain=H)
    assert chk.terrain_hits > 0 and chk.min_clearance == -850.0


# ------------------------------------------------------------------ 1. a start far above: refused at once
def test_a_start_far_above_is_refused_at_once_and_memory_stays_bounded(node: RunningNode) -> None:
    try:
        for z in (1e9, 1e7):
            n = len(node.client.costs)
            node.client.start_pub.publish(_start_msg(*START, z))
            _rejected(node, n, "initialpose", "START_ALTITUDE_OUT_OF_BAND", "start altitude")
            t0 = time.monotonic()
            plan, v = node.client.send_goal(*GOAL, timeout=10.0)
            dt = time.monotonic() - t0
            assert v is not None and v["status"] == "START_ALTITUDE_OUT_OF_BAND" and v["error_code"] == "224", v
            assert dt < 1.0, f"the refusal took {dt:.2f} s"
            assert plan is not None and len(plan.poses) == 0
            assert _rss_mb(node) < 1024, f"node RSS {_rss_mb(node):.0f} MB"
    finally:
        _reset_start(node)
    _ordinary(node)


# ------------------------------------------------------------------ every input, hostile values
@pytest.mark.parametrize(("start", "status", "words"), [
    ((NAN, 50.0, 0.0, "map"), "START_OUTSIDE_MAP", "not finite"),
    ((50.0, INF, 0.0, "map"), "START_OUTSIDE_MAP", "not finite"),
    ((50.0, 50.0, -INF, "map"), "START_OUTSIDE_MAP", "not finite"),
    ((1e300, 50.0, 0.0, "map"), "START_OUTSIDE_MAP", "outside the map"),
    ((50.0, 50.0, -1e9, "map"), "START_OUTSIDE_MAP", "below the terrain"),
    ((50.0, 50.0, 0.0, "odom"), "TF_ERROR", "'odom'"),
    ((50.0, 50.0, 0.0, "map "), "TF_ERROR", "'map '"),
])
def test_hostile_initialpose(node: RunningNode, start: tuple, status: str, words: str) -> None:
    n = len(node.client.costs)
    try:
        node.client.start_pub.publish(_start_msg(*start))
        _rejected(node, n, "initialpose", status, words)
        if status != "TF_ERROR" and "finite" not in words:  # a well-formed start is kept: requests from it are refused
            _, v = node.client.send_goal(*GOAL, timeout=10.0)
            assert v["status"] == status, v
    finally:
        _reset_start(node)
    _ordinary(node)


def test_a_frame_with_a_nul_is_not_map(node: RunningNode) -> None:
    with pytest.raises(ValueError, match="NUL"):  # the client refuses to send what rclpy would cut
        make_pose(1.0, 1.0, frame_id="map\x00x")
    n = len(node.client.costs)
    node.client.start_pub.publish(_with_nul_frame(_start_msg(*START)))
    _rejected(node, n, "initialpose", "TF_ERROR", r"'map\x00x'")
    n = len(node.client.costs)
    node.client.goal_pub.publish(_with_nul_frame(_goal_msg(*GOAL)))
    v = _wait_cost(node, n, lambda v: v.get("source") == "goal_pose")
    assert v is not None and v["status"] == "TF_ERROR" and r"'map\x00x'" in v["error_msg"], v
    n = len(node.client.costs)
    node.client.heightmap_pub.publish(_with_nul_frame(_image(np.zeros((SIZE, SIZE)))))
    _rejected(node, n, "heightmap", "INVALID_MAP", r"'map\x00x'")
    # a threat marker's frame with a NUL: the whole MarkerArray is refused, no threat added
    n = len(node.client.costs)
    raw = serialize_message(MarkerArray(markers=[_cyl(1, 300.0, 100.0, 20.0), _cyl(2, *GOAL, 30.0, frame="mapQx")]))
    assert raw.count(b"mapQx") == 1
    node.client.threats_pub.publish(raw.replace(b"mapQx", b"map\x00x"))
    _rejected(node, n, "threats", "INVALID_THREATS", r"'map\x00x'")
    n = len(node.client.costs)
    node.client.threats_pub.publish(b"\x00\x01\x00\x00\xff\xff\xff\x7f")  # CDR that is no MarkerArray
    _rejected(node, n, "threats", "INVALID_THREATS", "could not be decoded")
    _ordinary(node)


@pytest.mark.parametrize(("goal", "status"), [
    ((NAN, 100.0, 0.0, "map"), "GOAL_OUTSIDE_MAP"),
    ((100.0, -INF, 0.0, "map"), "GOAL_OUTSIDE_MAP"),
    ((1e300, 1e300, 0.0, "map"), "GOAL_OUTSIDE_MAP"),
    ((100.0, 100.0, 1e9, "map"), "GOAL_ALTITUDE_OUT_OF_BAND"),
    ((100.0, 100.0, -1e300, "map"), "GOAL_OUTSIDE_MAP"),
    ((100.0, 100.0, 0.0, "base_link"), "TF_ERROR"),
])
def test_hostile_goal(node: RunningNode, goal: tuple, status: str) -> None:
    n = len(node.client.costs)
    node.client.goal_pub.publish(_goal_msg(*goal))
    v = _wait_cost(node, n, lambda v: v.get("source") == "goal_pose")
    assert v is not None and v["status"] == status, v
    _ordinary(node)


def _odd_step(img: Image) -> Image:
    img.step += 3
    return img


def _huge_dims(img: Image) -> Image:
    img.height = img.width = 100_000
    return img


def _nan_map() -> np.ndarray:
    H = np.zeros((50, 50))
    H[7, 9] = NAN
    return H


def _huge_heights() -> np.ndarray:
    H = np.zeros((SIZE, SIZE))
    H[:, : SIZE // 2] = 1.7e308
    H[:, SIZE // 2:] = -1.7e308
    return H


@pytest.mark.parametrize(("make", "words"), [
    (lambda: _image(_huge_heights()), "beyond"),
    (lambda: _image(np.full((50, 50), 1e6)), "beyond"),
    (lambda: _image(_nan_map()), "non-finite"),
    (lambda: _image(np.full((50, 50), INF), "32FC1"), "non-finite"),
    (lambda: _image(np.zeros((0, 0))), "at least 2x2"),
    (lambda: _huge_dims(_image(np.zeros((4, 4)))), "exceeds the limit"),
    (lambda: _odd_step(_image(np.zeros((10, 10)))), "expected step"),
    (lambda: _image(np.zeros((10, 10)), "rgb8"), "not supported"),
    (lambda: _image(np.zeros((10, 10)), frame="odom"), "'odom'"),
])
def test_hostile_heightmap(node: RunningNode, make, words: str) -> None:  # noqa: ANN001
    n = len(node.client.costs)
    node.client.heightmap_pub.publish(make())
    _rejected(node, n, "heightmap", "INVALID_MAP", words)
    _ordinary(node)  # the scene is as it was


def _marker(change) -> Marker:  # noqa: ANN001
    m = _cyl(0, 200.0, 200.0, 10.0)
    change(m)
    return m


@pytest.mark.parametrize(("marker", "words"), [
    (_marker(lambda m: setattr(m.pose.position, "x", NAN)), "non-finite"),
    (_marker(lambda m: setattr(m.pose.position, "y", INF)), "non-finite"),
    (_marker(lambda m: setattr(m.scale, "x", INF)), "non-finite"),
    (_marker(lambda m: setattr(m.scale, "z", -INF)), "non-finite"),
    (_marker(lambda m: setattr(m.scale, "x", 0.0)), "degenerate"),
    (_marker(lambda m: setattr(m.scale, "z", -5.0)), "degenerate"),
    (_marker(lambda m: setattr(m, "type", Marker.ARROW)), "only CYLINDER"),
    (_marker(lambda m: setattr(m, "action", 7)), "unsupported action"),
    (_marker(lambda m: setattr(m.header, "frame_id", "odom")), "'odom'"),
])
def test_hostile_threats(node: RunningNode, marker: Marker, words: str) -> None:
    n = len(node.client.costs)
    node.client.threats_pub.publish(MarkerArray(markers=[_cyl(1, 300.0, 100.0, 20.0), marker]))
    _rejected(node, n, "threats", "INVALID_THREATS", words)
    _ordinary(node)  # the whole message was refused: no threat was added


def test_empty_huge_and_oversized_threat_messages(node: RunningNode) -> None:
    try:
        _threats(node, clear=False)  # an empty MarkerArray changes nothing
        _ordinary(node)
        _threats(node, _cyl(0, 200.0, 200.0, 1e300))  # a finite, huge cylinder covers the start and every goal
        _, v = node.client.send_goal(*GOAL, timeout=30.0)
        assert v["status"] == "START_OCCUPIED", v
        far = [_cyl(k, 1e7 + k, -1e7, 5.0) for k in range(20_000)]  # 20 000 markers, none can reach the map
        _threats(node, *far)
        _, v = node.client.send_goal(*GOAL, timeout=90.0)
        assert v["status"] == "OK" and v["threats"] == "0" and v["dropped_threat_count"] == "20000", \
            {k: v[k] for k in v if k != "dropped_threats"}
    finally:
        _threats(node)
    _ordinary(node)


@pytest.mark.parametrize(("goal", "start", "status"), [
    ((NAN, 100.0, 0.0, "map"), None, "GOAL_OUTSIDE_MAP"),
    ((100.0, 100.0, 0.0, "odom"), None, "TF_ERROR"),
    ((100.0, 100.0, 1e9, "map"), None, "GOAL_ALTITUDE_OUT_OF_BAND"),
    ((100.0, 100.0, 0.0, "map"), (*START, 1e9, "map"), "START_ALTITUDE_OUT_OF_BAND"),
    ((100.0, 100.0, 0.0, "map"), (INF, 50.0, 0.0, "map"), "START_OUTSIDE_MAP"),
    ((100.0, 100.0, 0.0, "map"), (*START, 0.0, "odom"), "TF_ERROR"),
])
def test_hostile_get_plan(node: RunningNode, goal: tuple, start: tuple | None, status: str) -> None:
    n = len(node.client.costs)
    got = node.client.call_get_plan(_goal_msg(*goal), None if start is None else _goal_msg(*start), timeout=30.0)
    assert got is not None and len(got.poses) == 0
    v = _wait_cost(node, n, lambda v: v.get("source") == "get_plan")
    assert v is not None and v["status"] == status, v
    got = node.client.call_get_plan(make_pose(*GOAL), timeout=60.0)
    assert whole_path(got, 5)
    assert check_path(path_msg_to_array(got)).collision_free
    _ordinary(node)


# ------------------------------------------------------------------ 4. threats outside a smaller map come back
def test_threats_outside_a_smaller_map_count_again_when_a_full_map_returns(node: RunningNode) -> None:
    centre, R = (200.0, 190.0), 40.0  # on the straight line START -> GOAL
    try:
        _threats(node, _cyl(0, *centre, R, ns="keep"))
        _flat_map(node, np.zeros((100, 100)))  # the threat lies wholly off this map
        _flat_map(node)  # the full map returns
        plan, v = node.client.send_goal(*GOAL, timeout=90.0)
        assert v["status"] == "OK" and v["feasible"] == "true" and v["threats"] == "1", v
        chk = check_path(path_msg_to_array(plan), [(*centre, 0.0, R, INF)])
        assert chk.collision_free, chk
    finally:
        _threats(node)
        _flat_map(node)
    _ordinary(node)


# ------------------------------------------------------------------ 6. a terrain wall with clearance on
@pytest.mark.parametrize("width", [3, 10])
def test_a_terrain_wall_is_never_flown_through_with_clearance_on(node: RunningNode, width: int) -> None:
    H = np.zeros((SIZE, SIZE))
    H[:, 200:200 + width] = 1000.0  # columns 200.. : map x in [200, 200 + width)
    try:
        assert all(r.successful for r in node.set_params(terrain_clearance=True, waypoints=1))
        _flat_map(node, H)
        node.client.start_pub.publish(_start_msg(50.0, 150.0))
        node.client.wait_for(lambda: False, 0.4)
        plan, v = node.client.send_goal(350.0, 150.0, timeout=90.0)  # the straight path crosses the wall at 150 m
        assert v["status"] in ("OK", "NO_VALID_PATH"), v
        if v["status"] == "OK":
            assert v["feasible"] == "true"
            chk = check_path(path_msg_to_array(plan), terrain=H)
            assert chk.collision_free, f"an OK path passes {-chk.min_clearance:.0f} m below the terrain"
        else:
            assert v["feasible"] == "false" and int(v["collisions"]) >= 1, v
    finally:
        node.set_params(terrain_clearance=False, waypoints=5)
        _flat_map(node)
        _reset_start(node)
    _ordinary(node)


# ------------------------------------------------------------------ 7. a goal above a finite cylinder
def test_a_goal_above_a_finite_cylinder_is_not_occupied(node: RunningNode) -> None:
    cyl = (GOAL[0], GOAL[1], 0.0, 10.0, 20.0)  # 20 m tall under the goal
    try:
        assert node.set_params(finite_height_threats=True)[0].successful
        _threats(node, _cyl(0, GOAL[0], GOAL[1], 10.0, height=20.0))
        plan, v = node.client.send_goal(*GOAL, 130.0, timeout=90.0)
        assert v["status"] == "OK" and v["feasible"] == "true", v
        assert check_path(path_msg_to_array(plan), [cyl]).collision_free
    finally:
        node.set_params(finite_height_threats=False)
        _threats(node)
    _ordinary(node)


# ------------------------------------------------------------------ 8. 30 concurrent get_plan callers
def _burst(node: RunningNode, clients: list, n_calls: int = 30) -> tuple[list[float | None], list[int]]:
    """``n_calls`` get_plan calls at once, spread over ``clients``; seconds to each answer and its poses."""
    t0 = time.monotonic()
    when: list[float | None] = [None] * n_calls
    poses = [-1] * n_calls
    futs = []
    for k in range(n_calls):
        cli = clients[k % len(clients)]
        fut = cli.call_async(GetPlan.Request(goal=make_pose(300.0 + k, 300.0 - k)))

        def done(f, k=k) -> None:  # noqa: ANN001
            when[k] = time.monotonic() - t0
            poses[k] = len(f.result().plan.poses)

        fut.add_done_callback(done)
        futs.append(fut)
    node.client.wait_for(lambda: all(f.done() for f in futs), 180.0)
    node.client.wait_for(lambda: all(w is not None for w in when), 2.0)
    return when, poses


def _check_burst(node: RunningNode, n0: int, when: list[float | None], poses: list[int]) -> None:
    assert all(w is not None for w in when), f"{sum(w is None for w in when)} of 30 calls never answered"
    vals = [v for v in map(cost_values, node.client.costs[n0:]) if v.get("source") == "get_plan"]
    assert {v["status"] for v in vals} <= {"OK", "QUEUE_FULL"}, [v["status"] for v in vals]
    paths = [w for w, p in zip(when, poses) if p > 0]
    empty = [w for w, p in zip(when, poses) if p == 0]
    assert len(paths) + len(empty) == 30 and len(paths) >= 17, poses  # the running call and the 16 waiting
    if empty:  # QUEUE_FULL is answered at once, long before the queued plans are done
        assert max(empty) < min(5.0, max(paths)), (sorted(empty), sorted(paths))


def test_thirty_concurrent_get_plan_calls_are_all_answered(node: RunningNode) -> None:
    assert node.set_params(budget_evaluations=600)[0].successful
    ctx = node.client.context
    many = [Node(f"burst_{os.getpid()}_{k}", context=ctx) for k in range(30)]
    ex = SingleThreadedExecutor(context=ctx)
    for m in many:
        ex.add_node(m)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    try:
        one = [node.client.get_plan]  # thirty calls from one client node
        assert one[0].wait_for_service(timeout_sec=10.0)
        n0 = len(node.client.costs)
        _check_burst(node, n0, *_burst(node, one))
        deep = QoSProfile(depth=1000)  # the callers never drop an answer: what is tested is the node's side
        clis = [m.create_client(GetPlan, f"{node.namespace}/get_plan", qos_profile=deep) for m in many]
        assert all(c.wait_for_service(timeout_sec=30.0) for c in clis)
        n0 = len(node.client.costs)
        _check_burst(node, n0, *_burst(node, clis))  # one call from each of thirty client nodes
    finally:
        ex.shutdown(timeout_sec=5.0)
        for m in many:
            m.destroy_node()
        node.set_params(budget_evaluations=3000)
    _ordinary(node)


# ------------------------------------------------------------------ memory bounded under the worst cases
AS_LIMIT = int(os.environ.get("UAV_TEST_AS_LIMIT_MB", "2048")) * 1024 * 1024


def _cap_address_space() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))


def test_a_node_with_capped_address_space_survives_the_worst_cases(tmp_path: Path) -> None:
    node = start_node(tmp_path, *QUICK, "-p", f"instance:={_flat_instance(tmp_path)}", preexec_fn=_cap_address_space,
                      timeout=180.0)
    try:
        limit = Path(f"/proc/{node.proc.pid}/limits").read_text()
        assert str(AS_LIMIT) in limit, limit
        for z in (1e9, 1e7):
            node.client.start_pub.publish(_start_msg(*START, z))
            node.client.wait_for(lambda: False, 0.3)
            _, v = node.client.send_goal(*GOAL, timeout=10.0)
            assert v["status"] == "START_ALTITUDE_OUT_OF_BAND", v
            _, v = node.client.send_goal(*GOAL, 1e9, timeout=10.0)
            assert v["status"] in ("START_ALTITUDE_OUT_OF_BAND", "GOAL_ALTITUDE_OUT_OF_BAND"), v
        _reset_start(node)
        got = node.client.call_get_plan(make_pose(*GOAL), _goal_msg(*START, 1e9), timeout=30.0)
        assert got is not None and len(got.poses) == 0
        # the largest accepted heightmap, every height +-1.7e308 (32 MB), and one that claims 1e10 cells
        big = np.full((2000, 2000), 1.7e308)
        big[::2] = -1.7e308
        for img in (_image(big), _huge_dims(_image(np.zeros((4, 4))))):
            n = len(node.client.costs)
            node.client.heightmap_pub.publish(img)
            _rejected(node, n, "heightmap", "INVALID_MAP", timeout=30.0)
        _threats(node, *[_cyl(k, 1e7 + k, -1e7, 5.0) for k in range(20_000)])
        _ordinary(node)
        _threats(node)
        _ordinary(node)
        assert node.proc.poll() is None and _rss_mb(node) < 1024
    finally:
        code = close_node(node)
    log = node.log.read_text()
    assert "MemoryError" not in log and "Traceback" not in log, log[-3000:]
    assert code == 0, log[-3000:]
