"""The route oracle on hand-built scenes: walls with and without a gap, an enclosed start, a route
that needs a heading outside the faithful cone; fitted routes decode to collision-free paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.model.problem import Problem
from uavcore.route import collision_count, decision_route, fit_polyline, planar_route, route_is_clear
from uavcore.route.decision import terrain_route
from uavcore.route.fit import RouteFitError
from uavcore.route.seed import no_path_message, route_seed, seeded_start, with_route_seed


def scene(threats: list[tuple[float, float, float]], start=(20.0, 100.0), goal=(180.0, 100.0),
          size: int = 200) -> Instance:
    H = np.zeros((size, size))
    t = np.array([[x, y, 0.0, r] for x, y, r in threats]) if threats else np.empty((0, 4))
    return Instance(H=H, threats=t, start=np.array([*start, 150.0]), goal=np.array([*goal, 150.0]), id="test")


def wall(gap: float | None) -> Instance:
    """A vertical wall of threats at x = 100 across the whole map; with a gap of ``gap`` cells at y = 100."""
    R = 10.0
    ys = np.arange(1.0, 201.0, 15.0)  # overlapping discs (spacing 15 < 2 (R + D)), map edge to edge
    if gap is not None:
        half = gap / 2 + R + 1.0  # disc edge (R + D) just at the gap's edge
        ys = np.concatenate([np.arange(100 - half, 1.0, -15.0), np.arange(100 + half, 200.0, 15.0)])
    ys = np.concatenate([ys, [1.0, 200.0]])
    return scene([(100.0, float(y), R) for y in ys])


def test_open_scene_straight_route() -> None:
    r = planar_route(scene([]))
    assert r.exists and len(r.route) == 2 and r.length == pytest.approx(160.0)


def test_wall_without_gap_is_proved_impassable() -> None:
    inst = wall(None)
    r = planar_route(inst)
    assert r.status == "none" and "separate" in r.reason
    d = decision_route(Problem(inst, 5))
    assert d.status == "none"
    assert no_path_message(Problem(inst, 5), cache=False).startswith("no threat-free route exists")


def test_wall_with_gap_route_through_the_gap() -> None:
    inst = wall(8.0)
    r = planar_route(inst)
    assert r.exists and route_is_clear(inst, r.route) and collision_count(inst, r.route) == 0
    assert np.any(np.abs(r.route[:, 1] - 100) < 4.5) or len(r.route) == 2  # passes at the gap
    prob = Problem(inst, 5)
    d = decision_route(prob)
    assert d.exists
    assert int(prob.collisions(d.x)[0]) == 0
    assert prob.cost(d.x) < prob.j_pen  # flat terrain: the threat-free path is feasible by cost too


def test_gap_narrower_than_the_drone_is_no_route() -> None:
    # gap 0: the discs of radius R + D touch/overlap at y = 100
    ys = [*np.arange(100 - 10.5, 1, -15), *np.arange(100 + 10.5, 200, 15), 1.0, 200.0]
    inst = scene([(100.0, float(y), 10.0) for y in ys])
    assert planar_route(inst).status == "none"


def test_enclosed_start() -> None:
    ring = [(50 + 30 * math.cos(a), 100 + 30 * math.sin(a), 10.0)
            for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)]
    inst = scene(ring, start=(50.0, 100.0))
    r = planar_route(inst)
    assert r.status == "none"
    for fh in (False, True):
        assert decision_route(Problem(inst, 10, ModelOptions(free_heading=fh))).status == "none"
    assert route_seed(Problem(inst, 10), cache=False) is None
    assert with_route_seed(Problem(inst, 10), None, cache=False) is None


def test_route_needing_a_heading_outside_the_cone() -> None:
    # goal straight east: phi0 = atan2(0, 160) = 0, so the faithful cone is compass [-45, 45] deg,
    # i.e. true headings 45..135 deg from +x (the phi/phi0 quirk): north-ish, never east.
    # A wall with one gap in the south forces a detour; the goal is east of the start.
    inst = scene([(100.0, float(y), 10.0) for y in [*np.arange(60.0, 200.0, 15.0), 200.0]], start=(20.0, 20.0),
                 goal=(180.0, 20.0))
    r = planar_route(inst)
    assert r.exists  # below the wall (y < 49)
    cone = Problem(inst, 10)
    with pytest.raises(RouteFitError, match="heading"):
        fit_polyline(cone, np.array([inst.start[:2], inst.goal[:2]]))  # due east needs compass 90 deg
    d = decision_route(cone)
    if d.exists:  # only by sliding along the map edge (clipping changes the effective heading)
        assert int(cone.collisions(d.x)[0]) == 0
    free = Problem(inst, 10, ModelOptions(free_heading=True))
    dfree = decision_route(free)
    assert dfree.exists and int(free.collisions(dfree.x)[0]) == 0


def test_cone_blocks_a_detour_the_free_encoding_allows() -> None:
    # goal due east (phi0 = 0: compass cone [-45, 45] deg = true headings 45..135 deg, north-ish);
    # the wall's only gap is in the south, so the detour heads south-east, outside the cone
    threats = [(100.0, float(y), 10.0) for y in [1.0, *np.arange(1.0, 201.0, 15.0), 200.0] if not (15 < y < 45)]
    inst = scene(threats, start=(20.0, 180.0), goal=(180.0, 180.0))
    r = planar_route(inst)
    assert r.exists
    cone = Problem(inst, 10)
    assert decision_route(cone).status == "none"
    free = Problem(inst, 10, ModelOptions(free_heading=True))
    d = decision_route(free)
    assert d.exists and int(free.collisions(d.x)[0]) == 0


def test_map_edge_clipping_is_used_by_the_cone_search() -> None:
    # compass cone for phi0 = atan2(100, 0) = 90 deg: compass [45, 135] deg, true headings -45..45 deg
    # from +x (east-ish). A route north from (100, 20) to (100, 180) needs headings near 90 deg:
    # outside the cone, but a step aimed east-north-east out of the map clips at the east edge.
    inst = scene([], start=(190.0, 20.0), goal=(190.0, 180.0))
    prob = Problem(inst, 10)
    with pytest.raises(RouteFitError):
        fit_polyline(prob, np.array([inst.start[:2], [190.0, 100.0], inst.goal[:2]]))
    # the straight route exists (the last segment to the goal is free whatever its heading)
    d = decision_route(prob)
    assert d.exists and int(prob.collisions(d.x)[0]) == 0


def test_fitted_route_uses_the_bounds_and_is_seeded() -> None:
    inst = wall(8.0)
    prob = Problem(inst, 8)
    X = route_seed(prob, cache=False)
    assert X is not None and X.shape[1] == prob.dim
    assert np.all(X >= prob.lower) and np.all(X <= prob.upper)
    for x in X:
        assert int(prob.collisions(x)[0]) == 0
    import uavcore

    res = uavcore.minimize(prob, "DE", budget=600, seed=1, x0=with_route_seed(prob))
    assert res.nfev <= 600 and int(prob.collisions(res.x)[0]) == 0
    unseeded = uavcore.minimize(prob, "DE", budget=600, seed=1)
    assert unseeded.nfev <= 600


def test_seed_route_needs_a_problem() -> None:
    from uavcore.optim.problems import FunctionProblem

    fp = FunctionProblem(lambda X: np.sum(X**2, axis=1), np.zeros(2), np.ones(2))
    with pytest.raises(TypeError, match="seed_route"):
        with_route_seed(fp)
    with pytest.raises(TypeError, match="seed_route"):
        seeded_start(fp, True)
    assert seeded_start(fp, False, "x0") == "x0"  # unseeded: x0 as given


def test_cli_solve_seed_route_and_instances_show(tmp_path, capsys) -> None:
    from uavcore.cli import main

    inst = wall(8.0)
    path = inst.save(tmp_path / "wall.npz")
    assert main(["solve", str(path), "-n", "4", "-B", "20", "--seed-route", "-a", "DE",
                 "-o", str(tmp_path / "p.png"), "--json", str(tmp_path / "r.json")]) == 0
    import json

    res = json.loads((tmp_path / "r.json").read_text())
    assert res["nfev"] <= 240
    prob = Problem(Instance.load(path), 4)
    assert int(prob.collisions(np.asarray(res["x"]))[0]) == 0
    assert main(["instances", "show", str(path), "-n", "4"]) == 0
    out = capsys.readouterr().out
    assert "route oracle" in out and "plane:            exists" in out


def test_sweep_task_with_seed_route_is_marked_and_within_budget() -> None:
    from uavcore.bench.task import SweepTask, run_task

    task = SweepTask("DE", 0, 3, 10, 0)
    plain = run_task(task, 7)
    seeded = run_task(task, 7, options={"seed_route": True})
    assert "seed_route" not in plain.config and seeded.config["seed_route"] is True
    assert seeded.status == "ok" and seeded.nfev <= task.budget, seeded.error


def ridge_scene() -> Instance:
    """Flat map with a 400 m ridge across the straight line (x in [75, 125], y in [70, 200]); the
    valley below y = 70 is flat. No threats: the shortest planar route crosses the ridge."""
    inst = scene([])
    H = np.zeros((200, 200))
    H[69:, 74:125] = 400.0  # rows are y - 1, columns x - 1
    return Instance(H=H, threats=inst.threats, start=inst.start, goal=inst.goal, id="ridge")


def test_terrain_route_follows_the_valley() -> None:
    inst = ridge_scene()
    prob = Problem(inst, 6, ModelOptions(free_heading=True))
    shortest = decision_route(prob)
    terrain = terrain_route(prob)
    assert shortest.exists and terrain.exists and terrain.method == "terrain"
    assert int(prob.collisions(terrain.x)[0]) == 0
    # the shortest route climbs over the ridge, the terrain-aware one goes round it through the valley
    assert np.any(np.abs(prob.decode(shortest.x)[:, 2] - 550.0) < 1.0)
    assert np.all(prob.decode(terrain.x)[:, 2] < 500.0)
    f1 = lambda x: float(prob.breakdown(x)[0, 0])  # noqa: E731 - the length term
    assert f1(terrain.x) < f1(shortest.x)
    assert prob.cost(terrain.x) < prob.cost(shortest.x)


def test_terrain_route_on_flat_terrain_is_a_shortest_lattice_route() -> None:
    """With zero heights the weighted search is the oracle's planar lattice search."""
    prob = Problem(wall(8.0), 5)
    lat = decision_route(prob, resolution=prob.upper[0] / 8)
    ter = terrain_route(prob, resolution=prob.upper[0] / 8)
    assert ter.exists and lat.exists and ter.length == pytest.approx(lat.length)
    assert int(prob.collisions(ter.x)[0]) == 0


def test_route_seed_puts_the_terrain_route_first() -> None:
    prob = Problem(ridge_scene(), 6, ModelOptions(free_heading=True))
    X = route_seed(prob, cache=False)
    assert X is not None and 1 <= len(X) <= 4
    assert np.array_equal(X[0], np.clip(terrain_route(prob, clearance=float(prob.instance.danger_dist)).x,
                                        prob.lower, prob.upper))
    assert len({x.tobytes() for x in X}) == len(X)  # no duplicate rows
    assert np.all((X >= prob.lower) & (X <= prob.upper))
