"""The route oracle with finite-height threats (the extended model's ``finite_height_threats``): the
planar proof of absence holds only for threats no path can pass above, so a ring of short cylinders
is "unknown" (a path over it has 0 collisions by the model's own count), a goal above a short
cylinder is not inside it, and threats taller than any reachable altitude still prove "none"."""

from __future__ import annotations

import math

import numpy as np

from uavcore.model import _reference
from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.model.problem import Problem
from uavcore.route import decision_route, planar_route
from uavcore.route.seed import no_path_message, oracle_report

FINITE = ModelOptions(finite_height_threats=True, free_heading=True)


def ring_scene(height: float, centre=(150.0, 100.0), radius: float = 30.0, goal_z: float = 150.0) -> Instance:
    """Flat map 200 x 200; 16 cylinders of radius 10 and ``height`` m on a ring around the goal
    (overlapping discs: no planar gap), altitude band 100-200 m, start outside at 150 m."""
    ring = [[centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), 0.0, 10.0]
            for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)]
    return Instance(H=np.zeros((200, 200)), threats=np.array(ring), threat_heights=np.full(16, height),
                    start=np.array([20.0, 100.0, 150.0]), goal=np.array([*centre, goal_z]), zmin=100.0,
                    zmax=200.0, id="ring")


def witness(prob: Problem) -> np.ndarray:
    """Two steps: climb at 45 deg to 200 m (x 20 -> 70), fly east at 200 m over the ring to the goal's
    xy (x 70 -> 150), then the last segment descends to the goal inside the ring."""
    return np.array([50.0 * math.sqrt(2.0), math.pi / 4, math.pi / 2, 80.0, 0.0, math.pi / 2])


def test_ring_of_195m_cylinders_is_not_proved_impassable() -> None:
    inst = ring_scene(195.0)
    # unbounded cylinders: the ring is a proof
    assert planar_route(inst).status == "none"
    assert no_path_message(Problem(inst, 2, ModelOptions(free_heading=True)), cache=False).startswith(
        "no threat-free route exists")
    # finite heights: the tops (195 m) are below the band's top (200 m), so no proof
    pl = planar_route(inst, finite_height_threats=True)
    assert pl.status == "unknown" and "finite-height" in pl.reason
    prob = Problem(inst, 2, FINITE)
    rep = oracle_report(prob, cache=False, memo=False)
    assert all(rep[p]["status"] != "none" for p in ("planar_RD", "planar_S"))
    assert decision_route(prob).status != "exists" or int(prob.collisions(decision_route(prob).x)[0]) == 0
    msg = no_path_message(prob, cache=False)
    assert not msg.startswith("no threat-free route exists") and msg.startswith("none found")
    # the witness flies over the ring: 0 collisions by the model's count (kernel and reference)
    x = witness(prob)
    assert np.all(x >= prob.lower) and np.all(x <= prob.upper)
    path = prob.decode(x)
    assert np.allclose(path[1], [70.0, 100.0, 200.0]) and np.allclose(path[2], [150.0, 100.0, 200.0])
    assert int(prob.collisions(x)[0]) == 0
    assert _reference.collisions(x, inst, FINITE) == 0
    # with unbounded cylinders the same path collides
    assert int(Problem(inst, 2, ModelOptions(free_heading=True)).collisions(x)[0]) > 0


def test_cylinders_taller_than_any_reachable_altitude_still_prove_none() -> None:
    tall = ring_scene(500.0)  # tops above 200 m + terrain: nothing passes above
    assert planar_route(tall, finite_height_threats=True).status == "none"
    prob = Problem(tall, 2, FINITE)
    assert no_path_message(prob, cache=False).startswith("no threat-free route exists")
    # mixed: the tall half of a ring separates only if it closes the ring; here it does not
    mixed = tall.with_changes(threat_heights=np.where(np.arange(16) % 2 == 0, 500.0, 150.0))
    assert planar_route(mixed, finite_height_threats=True).status == "unknown"
    # a wall of tall threats across the whole map is still a proof, with short threats beside it
    wall = [[100.0, float(y), 0.0, 10.0] for y in [*np.arange(1.0, 201.0, 15.0), 200.0]]
    extra = [[50.0, 150.0, 0.0, 10.0]]
    inst = Instance(H=np.zeros((200, 200)), threats=np.array(wall + extra),
                    threat_heights=np.array([1000.0] * len(wall) + [20.0]),
                    start=np.array([20.0, 100.0, 150.0]), goal=np.array([180.0, 100.0, 150.0]))
    r = planar_route(inst, finite_height_threats=True)
    assert r.status == "none" and "tops are above the highest reachable altitude" in r.reason


def test_goal_above_a_short_cylinder_is_not_occupied() -> None:
    """An instance refuses a goal inside ``R + D`` whatever the heights, so the case is the danger
    zone: the goal 15 cells from a cylinder of radius 10 lies inside ``R + D + S`` (S = 10)."""
    one = [[150.0, 100.0, 0.0, 10.0]]
    base = dict(H=np.zeros((200, 200)), threats=np.array(one), start=np.array([20.0, 100.0, 150.0]))
    above = Instance(**base, threat_heights=np.array([20.0]), goal=np.array([150.0, 115.0, 130.0]))
    S = float(above.danger_dist)
    assert planar_route(above, clearance=S).status == "none"  # unbounded: the goal is in the zone
    r = planar_route(above, clearance=S, finite_height_threats=True)
    assert r.status != "none" and "inside" not in r.reason
    rep = oracle_report(Problem(above, 4, FINITE), cache=False, memo=False)
    assert rep["planar_S"]["status"] != "none" and rep["planar_RD"]["status"] == "exists"
    # a top above the goal's altitude: the goal is inside the cylinder's zone (any last segment enters it)
    inside = above.with_changes(threat_heights=np.array([140.0]))
    r = planar_route(inside, clearance=S, finite_height_threats=True)
    assert r.status == "none" and "goal" in r.reason and "inside threat 0" in r.reason and "top at 140" in r.reason


def test_unbounded_heights_in_finite_mode_answer_as_before() -> None:
    inst = ring_scene(math.inf)
    assert planar_route(inst, finite_height_threats=True).to_dict() | {"seconds": {}} == \
        planar_route(inst).to_dict() | {"seconds": {}}
    prob_f = Problem(inst, 2, FINITE)
    prob = Problem(inst, 2, ModelOptions(free_heading=True))
    a, b = oracle_report(prob_f, cache=False, memo=False), oracle_report(prob, cache=False, memo=False)
    for p in ("planar_RD", "decision_RD", "planar_S", "decision_S"):
        assert a[p]["status"] == b[p]["status"] and a[p]["reason"] == b[p]["reason"]
