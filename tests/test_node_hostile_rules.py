"""ROS-free tests of the node's second trust pass: a start is checked like a goal before
anything is sized by it, heights beyond a sane range are refused and a non-finite cost is never
OK nor feasible, threats outside a smaller map are kept, the route-oracle cache of node requests
is bounded."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from uav_planner.core import geometry as geo
from uav_planner.core.errors import InvalidMapError, PlanStatus
from uav_planner.core.planner import Environment, PlanRequest, plan
from uav_planner.core.settings import PlannerParams

CONST = {"drone_size": 1.0, "danger_dist": 10.0, "j_pen": 1e4}
QUICK = PlannerParams(waypoints=3, budget_evaluations=300, seed_route=False)


def _flat(n: int = 200, **kw: object) -> Environment:
    return Environment(H=np.zeros((n, n)), geom=geo.MapGeometry(n, n, 1.0), start=(20.0, 20.0, 0.0), source="t",
                       constants=CONST, **kw)


@pytest.mark.parametrize("z", [1e9, 1e7, 250.0, 50.0])
def test_a_start_outside_the_altitude_band_is_refused_before_planning(z: float) -> None:
    env = _flat().with_start((20.0, 20.0, z))
    t0 = time.perf_counter()
    out = plan(env, QUICK, PlanRequest(goal=(150.0, 150.0, 0.0)))
    assert time.perf_counter() - t0 < 1.0
    assert out.status == PlanStatus.START_ALTITUDE_OUT_OF_BAND and out.result is None, out.message
    assert "start altitude" in out.message and "[100, 200]" in out.message
    # a get_plan start is checked the same way
    out = plan(_flat(), QUICK, PlanRequest(goal=(150.0, 150.0, 0.0), start=(20.0, 20.0, z), source="get_plan"))
    assert out.status == PlanStatus.START_ALTITUDE_OUT_OF_BAND


def test_a_start_below_the_terrain_or_off_the_map_is_refused() -> None:
    assert plan(_flat().with_start((20.0, 20.0, -5.0)), QUICK,
                PlanRequest(goal=(150.0, 150.0, 0.0))).status == PlanStatus.START_OUTSIDE_MAP
    assert plan(_flat().with_start((1e9, 20.0, 0.0)), QUICK,
                PlanRequest(goal=(150.0, 150.0, 0.0))).status == PlanStatus.START_OUTSIDE_MAP


@pytest.mark.parametrize("value", [1.7e308, -1.7e308, 1.000001e5, -2e5])
def test_heights_beyond_the_limit_are_refused(value: float) -> None:
    H = np.zeros((4, 4))
    H[2, 1] = value
    with pytest.raises(InvalidMapError, match="beyond"):
        geo.heightmap_from_buffer(H.astype("<f8").tobytes(), 4, 4, 32, "64FC1", False, 100)
    H[2, 1] = math.copysign(geo.HEIGHT_LIMIT, value)  # the limit itself is a height
    assert geo.heightmap_from_buffer(H.astype("<f8").tobytes(), 4, 4, 32, "64FC1", False, 100)[2, 1] == H[2, 1]


def test_a_non_finite_total_is_never_ok_nor_feasible() -> None:
    # a scene built without the heightmap check (no other way in may produce an OK either)
    H = np.zeros((100, 100))
    H[:, 50:] = 1.7e308
    env = Environment(H=H, geom=geo.MapGeometry(100, 100, 1.0), start=(10.0, 50.0, 0.0), source="t",
                      constants=CONST)
    out = plan(env, QUICK, PlanRequest(goal=(90.0, 50.0, 0.0)))
    assert out.status == PlanStatus.NO_VALID_PATH, (out.status, out.message)
    assert out.result is not None and not math.isfinite(out.result.f) and not out.result.feasible
    assert "not a finite number" in out.message


def test_threats_outside_a_smaller_map_are_kept_and_count_again_on_a_map_they_reach() -> None:
    big = _flat(400, threats={("t", 0): geo.Threat(300.0, 300.0, 0.0, 30.0)})
    small, outside = big.with_heightmap(np.zeros((100, 100)), geo.MapGeometry(100, 100, 1.0))
    assert outside == [("t", 0)] and small.threats == big.threats
    back, outside = small.with_heightmap(np.zeros((400, 400)), geo.MapGeometry(400, 400, 1.0))
    assert outside == [] and back.threats == big.threats
    out = plan(back, QUICK, PlanRequest(goal=(300.0, 300.0, 0.0)))
    assert out.status == PlanStatus.GOAL_OCCUPIED and "t/0" in out.message


def test_a_goal_above_a_finite_cylinder_is_not_occupied() -> None:
    env = _flat(threats={("t", 0): geo.Threat(150.0, 150.0, 0.0, 10.0, 20.0)})  # 20 m tall
    goal = PlanRequest(goal=(150.0, 150.0, 130.0))  # 130 m above the ground, 110 m above the top
    finite = plan(env, PlannerParams(waypoints=3, budget_evaluations=600, finite_height_threats=True), goal)
    assert finite.status != PlanStatus.GOAL_OCCUPIED and finite.status == PlanStatus.OK, finite.message
    unbounded = plan(env, QUICK, goal)  # the faithful model: an unbounded cylinder
    assert unbounded.status == PlanStatus.GOAL_OCCUPIED and "t/0" in unbounded.message
    low = plan(env, PlannerParams(waypoints=3, budget_evaluations=300, finite_height_threats=True,
                                  altitude_min=10.0), PlanRequest(goal=(150.0, 150.0, 15.0)))
    assert low.status == PlanStatus.GOAL_OCCUPIED and "below its top" in low.message


def test_route_oracle_answers_of_node_requests_are_kept_in_memory_only_and_bounded(monkeypatch) -> None:  # noqa: ANN001
    import uavcore
    from uavcore.route import seed as S
    from uavcore.route.seed import _cache_file

    monkeypatch.setattr(S, "MEMO_SIZE", 3)
    S.clear_memo()
    env = Environment.from_instance(uavcore.load_instance(uavcore.DEFAULT_INSTANCE))
    params = PlannerParams(waypoints=3, budget_evaluations=300)
    for k in range(5):
        out = plan(env, params, PlanRequest(goal=(790.0 + 5 * k, 800.0, 0.0)))
        assert out.status in (PlanStatus.OK, PlanStatus.NO_VALID_PATH), out.message
        disk = _cache_file(out.problem.instance, out.problem.n_waypoints, out.problem.options)
        assert disk is not None and not disk.exists()  # a suite instance: the disk cache would have written it
        assert len(S._MEMO) <= 3  # the oldest answers went out
    S.clear_memo()


def test_warm_up_reports_what_ran_and_never_raises() -> None:
    from uav_planner.core.planner import warm_up

    env = _flat(100)
    ok = warm_up(env, PlannerParams(waypoints=3, budget_evaluations=600))
    assert "route seeding around one and two threats" in str(ok) and "600 evaluations: OK" in str(ok), str(ok)
    assert "kernel cache:" in str(ok) and ok.seconds > 0
    bad = warm_up(env, PlannerParams(waypoints=3, optimizer="NOPE"))  # the first request reports it
    assert "INVALID_PLANNER" in str(bad)
    none = warm_up(None, PlannerParams()).steps  # no scene yet: only the route oracle's own kernels
    assert len(none) == 1 and none[0].startswith("route oracle kernels in "), none
