"""The route oracle in the node, over real DDS: "no route exists" only when it is proved.

A start enclosed by a closed ring of threats gets ``NO_VALID_PATH`` whose message says that no
threat-free route exists (the oracle proves it); once the ring is removed the same goal gets a
feasible plan from the node's default planner (free-heading encoding, route seeding).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from _checker import check_path
from _rosnode import RunningNode, close_node, publish_threats, start_node

import uavcore
from uav_planner.ros.msgs import path_msg_to_array

pytestmark = pytest.mark.ros

SIZE = 400
START = (200.0, 200.0)  # map metres (cell centre - 0.5 at 1 m/cell)
GOAL = (350.0, 350.0)
RING = [(START[0] + 30.0 * math.cos(a), START[1] + 30.0 * math.sin(a))
        for a in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)]
RADIUS = 10.0  # discs of R + D = 11 m, 11.8 m apart on the ring: closed; the start is 30 m > R + D + S away


def _flat(tmp: Path) -> Path:
    inst = uavcore.Instance(H=np.zeros((SIZE, SIZE)), threats=None,
                            start=[START[0] + 0.5, START[1] + 0.5, 150.0], goal=[GOAL[0] + 0.5, GOAL[1] + 0.5, 150.0],
                            id="flat-ring")
    return inst.save(tmp / "flat_ring.npz")


@pytest.fixture(scope="module")
def ring_node(tmp_path_factory: pytest.TempPathFactory) -> RunningNode:
    tmp = tmp_path_factory.mktemp("ring")
    node = start_node(tmp, "-p", "waypoints:=5", "-p", "budget_evaluations:=3000", "-p", "progress_rate:=0.0",
                      "-p", f"instance:={_flat(tmp)}")
    yield node
    close_node(node)


def test_enclosed_start_is_no_route_and_an_open_scene_is_planned(ring_node: RunningNode) -> None:
    publish_threats(ring_node, *((i, x, y, RADIUS) for i, (x, y) in enumerate(RING)))
    _, v = ring_node.client.send_goal(*GOAL)
    assert v is not None and v["status"] == "NO_VALID_PATH", v
    assert "no threat-free route exists" in v["error_msg"] and v["feasible"] == "false", v
    assert int(v["collisions"]) > 0

    publish_threats(ring_node)
    plan, v = ring_node.client.send_goal(*GOAL)
    assert v is not None and v["status"] == "OK", v
    assert v["feasible"] == "true" and v["collisions"] == "0" and v["optimizer"] == "EA4eig", v
    assert check_path(path_msg_to_array(plan)).collision_free  # the scene has no threat left
