"""The ROS-free rules behind the ``compute_path_to_pose`` action and the returned paths (no DDS):

* every node status maps onto one of Nav2's ``ComputePathToPose`` codes, the ones Nav2 has as they
  are, and the interface package's definition carries exactly those codes;
* action goals are goals for the scheduler (a newer action goal or ``goal_pose`` supersedes an
  older one of either, ``get_plan`` calls are not superseded), and a goal's ``overrides`` (its
  ``planner_id``) are the parameters it runs with, for that goal only;
* a returned path has no zero-length step: coincident consecutive points are one pose.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from test_scheduler import WAIT, Answers, FakePlanner, _job, _make

from uav_planner.core.errors import NAV2_CODES, PlanStatus, nav2_error
from uav_planner.core.geometry import MapGeometry, merge_coincident, path_poses
from uav_planner.core.scheduler import ACTION, CALL, GOAL
from uav_planner.core.settings import PlannerParams

ACTION_FILE = Path(__file__).resolve().parents[1] / "uav_planner/interfaces/nav2_msgs/action/ComputePathToPose.action"


def _constants() -> dict[str, int]:
    text = ACTION_FILE.read_text()
    return {m[1]: int(m[2]) for m in re.finditer(r"^uint16 ([A-Z_]+)=(\d+)$", text, re.M)}


def test_the_definition_is_nav2_jazzys() -> None:
    text = ACTION_FILE.read_text()
    goal, result, feedback = text.split("---\n")
    fields = [ln.split("#")[0].split() for part in (goal, result) for ln in part.splitlines()
              if ln.strip() and not ln.startswith("#") and "=" not in ln]
    assert fields == [["geometry_msgs/PoseStamped", "goal"], ["geometry_msgs/PoseStamped", "start"],
                      ["string", "planner_id"], ["bool", "use_start"], ["nav_msgs/Path", "path"],
                      ["builtin_interfaces/Duration", "planning_time"], ["uint16", "error_code"],
                      ["string", "error_msg"]]
    assert feedback == "#feedback definition\n"  # Nav2's feedback has no fields
    assert _constants() == {"NONE": 0, "UNKNOWN": 200, "INVALID_PLANNER": 201, "TF_ERROR": 202,
                            "START_OUTSIDE_MAP": 203, "GOAL_OUTSIDE_MAP": 204, "START_OCCUPIED": 205,
                            "GOAL_OCCUPIED": 206, "TIMEOUT": 207, "NO_VALID_PATH": 208}


def test_every_status_has_a_nav2_code_and_nav2s_own_keep_theirs() -> None:
    nav2 = set(_constants().values())
    assert set(NAV2_CODES) == set(PlanStatus)
    assert all(code in nav2 for code in NAV2_CODES.values())
    for status in PlanStatus:
        if int(status) in nav2:  # the codes Nav2 has: the same number (OK is NONE = 0)
            assert NAV2_CODES[status] == int(status), status
    assert NAV2_CODES[PlanStatus.GOAL_ALTITUDE_OUT_OF_BAND] == 204
    assert NAV2_CODES[PlanStatus.START_ALTITUDE_OUT_OF_BAND] == 203
    assert NAV2_CODES[PlanStatus.PREEMPTED] == NAV2_CODES[PlanStatus.QUEUE_FULL] == 200


def test_error_msg_keeps_the_nodes_status() -> None:
    assert nav2_error(PlanStatus.OK, "DE: f = 1") == (0, "")
    code, msg = nav2_error(PlanStatus.GOAL_ALTITUDE_OUT_OF_BAND, "goal altitude 5000 m ...")
    assert code == 204 and msg == "GOAL_ALTITUDE_OUT_OF_BAND (223): goal altitude 5000 m ..."


@pytest.mark.parametrize(("older", "newer"), [(ACTION, ACTION), (ACTION, GOAL), (GOAL, ACTION)])
def test_action_and_topic_goals_supersede_each_other(older: str, newer: str, errors: list[str]) -> None:
    planner, answers = FakePlanner(hold=True), Answers()
    s = _make(planner, answers, errors)
    try:
        first = s.submit(_job(s, older))
        assert planner.running.wait(WAIT)
        call = s.submit(_job(s, CALL))
        second = s.submit(_job(s, newer))
        assert s.wait(first) and first.outcome.status == PlanStatus.PREEMPTED
        assert f"superseded by request {second.rid}" in first.outcome.message and not first.publishes
        planner.gate.set()
        assert s.wait(call) and call.outcome.ok  # get_plan calls are never superseded
        assert s.wait(second) and second.outcome.ok and second.publishes
    finally:
        planner.gate.set()
        s.shutdown(WAIT)


def test_overrides_are_the_parameters_of_that_job_only(errors: list[str]) -> None:
    seen: list[str] = []

    def planner(job):  # noqa: ANN001, ANN202
        seen.append(job.params.optimizer)
        return FakePlanner()(job)

    s = _make(planner, Answers(), errors, snapshot=lambda: PlannerParams(optimizer="EA4eig"))
    try:
        a = _job(s, ACTION)
        a.overrides = {"optimizer": "DE"}
        for job in (a, _job(s, ACTION)):  # one after the other (a newer goal would supersede the older)
            assert s.wait(s.submit(job)) and job.outcome.ok
        assert seen == ["DE", "EA4eig"] and a.params.optimizer == "DE"
    finally:
        s.shutdown(WAIT)


@pytest.fixture
def errors() -> list[str]:
    return []


def test_merge_coincident_keeps_start_and_goal() -> None:
    S, A, B, G = [0.0, 0, 100], [10.0, 0, 100], [20.0, 5, 110], [30.0, 5, 100]
    cases = [
        ([S, A, A, B, G], [S, A, B, G]),
        ([S, S, A, G], [S, A, G]),
        ([S, A, G, G], [S, A, G]),
        ([S, A, B, B, B, B, G], [S, A, B, G]),  # 4 of 7 poses at one point, as seen on the node
        ([S, A, [30.0, 5, 100 + 1e-9], G], [S, A, G]),  # closer than COINCIDENT_M to the goal
        ([S, A, [10.0, 0, 101], G], [S, A, [10.0, 0, 101], G]),  # a vertical step is a step
        ([S, G], [S, G]),
    ]
    for pts, want in cases:
        got = merge_coincident(np.array(pts))
        assert np.array_equal(got, np.array(want)), (pts, got)
        assert np.min(np.linalg.norm(np.diff(got, axis=0), axis=1)) > 0


def test_path_poses_have_no_zero_length_step_and_real_headings() -> None:
    geom = MapGeometry(50, 50, 2.0)
    cells = np.array([[1.0, 1.0, 120.0], [10.0, 1.0, 120.0], [10.0, 1.0, 120.0], [10.0, 10.0, 130.0],
                      [20.0, 20.0, 130.0], [20.0, 20.0, 130.0]])
    xyz, quats = path_poses(cells, geom)
    assert len(xyz) == 4 and np.min(np.linalg.norm(np.diff(xyz, axis=0), axis=1)) > 0
    assert np.allclose(quats[1], quats[1] / np.linalg.norm(quats[1]))
    yaw1 = 2 * np.arctan2(quats[1][2], quats[1][3])  # the pose at (10, 1) heads north to (10, 10)
    assert yaw1 == pytest.approx(np.pi / 2, abs=0.1)
