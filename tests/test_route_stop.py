"""Deadlines and stop requests inside the route oracle and the seed search: an honest "stopped"
answer (never "none"), the seconds per stage, nothing stopped cached, and a stop taking effect
within 0.2 s (thread CPU time, so a loaded machine does not blur it) on a 10 000-threat scene."""

from __future__ import annotations

import time

import numpy as np
import pytest

import uavcore
from uavcore.bench.oracle_scale import scale_scene
from uavcore.route.index import scene_index
from uavcore.route.oracle import (
    _lattice,
    decision_route,
    planar_route,
    terrain_route,
    threat_discs,
    warm_up,
)
from uavcore.route.seed import clear_memo, no_path_message, oracle_report, route_seed, seed_outcome, with_route_seed
from uavcore.route.stop import STOPPED

PARTS = ("planar_RD", "decision_RD", "planar_S", "decision_S")


@pytest.fixture(scope="module")
def big() -> uavcore.Problem:
    """10 000 small threats (radius 1-3 cells) on the default map, the node's encoding: the planar
    route exists, the layered search runs for seconds."""
    warm_up()
    return uavcore.Problem(scale_scene(10000, 1, (1.0, 3.0)), 10, uavcore.ModelOptions(free_heading=True))


class StopAfter:
    """``should_stop`` that says yes from its ``n``-th call on, noting the thread CPU time then."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.calls = 0
        self.t_yes: float | None = None

    def __call__(self) -> bool:
        self.calls += 1
        if self.calls >= self.n:
            if self.t_yes is None:
                self.t_yes = time.thread_time()
            return True
        return False


def test_past_deadline_stops_every_entry_point(big) -> None:
    past = time.monotonic() - 1.0
    inst = big.instance
    pl = planar_route(inst, deadline=past)
    assert pl.status == STOPPED and pl.stopped and pl.stopped_by == "deadline" and pl.route is None
    assert "stopped" in pl.reason and "none" not in pl.reason
    ds = decision_route(big, deadline=past)
    assert ds.status == STOPPED and ds.stopped_by == "deadline" and ds.x is None
    assert terrain_route(big, deadline=past).status == STOPPED
    rep = oracle_report(big, cache=False, deadline=past)
    assert rep["stopped"] and rep["stopped_by"] == "deadline" and not rep["cached"]
    assert all(rep[p]["status"] == STOPPED for p in PARTS)
    out = seed_outcome(big, cache=False, deadline=past)
    assert out.stopped and out.rows is None and out.stopped_by == "deadline"
    assert route_seed(big, cache=False, deadline=past) is None
    x0 = np.zeros((1, big.dim))
    assert np.array_equal(with_route_seed(big, x0, cache=False, deadline=past), x0)
    msg = no_path_message(big, cache=False, deadline=past)
    assert msg.startswith("none found (the route oracle was stopped")


def test_stop_latency_below_0_2_s_at_every_stage(big) -> None:
    """Stops requested at increasing points of the computation (planar search, the layered search
    on both lattices) end it within 0.2 s of thread CPU time, with a "stopped" verdict."""
    clear_memo()
    seen = set()
    for n in (1, 3, 10, 40, 150):
        flag = StopAfter(n)
        rep = oracle_report(big, cache=False, memo=False, should_stop=flag)
        if flag.t_yes is None:  # finished before the n-th check
            assert not rep["stopped"]
            continue
        latency = time.thread_time() - flag.t_yes
        assert latency < 0.2, (n, latency)
        assert rep["stopped"] and rep["stopped_by"] == "should_stop"
        assert any(rep[p]["status"] == STOPPED for p in PARTS)
        assert all(rep[p]["status"] != "none" or "stopped" not in rep[p]["reason"] for p in PARTS)
        seen.add(next(p for p in PARTS if rep[p]["status"] == STOPPED))
    assert {"planar_RD", "decision_RD"} <= seen


def test_deadline_bounds_the_wall_time(big) -> None:
    clear_memo()
    t = time.monotonic()
    rep = oracle_report(big, cache=False, memo=False, deadline=t + 0.3)
    assert rep["stopped"] and rep["stopped_by"] == "deadline"
    assert time.monotonic() - t < 1.5  # 0.3 s plus one chunk, with room for a loaded machine
    assert set(rep["seconds"]) >= {"planar_RD"}
    secs = rep["planar_RD"]["seconds"]
    assert {"index", "free", "search"} <= set(secs) and all(v >= 0 for v in secs.values())
    seed = seed_outcome(big, cache=False, deadline=time.monotonic() + 0.3)
    assert seed.stopped and "oracle" in seed.seconds


def test_stopped_results_are_never_cached(big, monkeypatch, tmp_path) -> None:
    from uavcore.route import index as index_mod
    from uavcore.route import seed as seed_mod
    from uavcore.route import stop as stop_mod

    clear_memo()
    inst = big.instance
    # a scene whose masks are not cached yet: stop inside the free-node rasterisation (small chunks,
    # every check asking should_stop: the second ask comes before the first chunk of discs)
    monkeypatch.setattr(index_mod, "WORK_CHUNK", 1000)
    monkeypatch.setattr(stop_mod, "_POLL_S", 0.0)
    moved = inst.with_changes(threats=inst.threats + np.array([0.5, 0.0, 0.0, 0.0]), threat_heights=None)
    pl = planar_route(moved, should_stop=StopAfter(2))
    assert pl.stopped and set(pl.seconds) == {"index", "free"}
    cx, cy, rr = threat_discs(moved, 1e-6)
    ix = scene_index(cx, cy, rr, moved.limits)
    xs, ys = _lattice(moved, 2.0)
    assert ix._memo(ix._free, index_mod._lattice_key(xs, ys)) is None
    assert planar_route(moved).exists
    assert ix._memo(ix._free, index_mod._lattice_key(xs, ys)) is not None
    monkeypatch.undo()
    # the disk cache (as for a suite instance) and the in-memory memo keep complete reports only
    small = uavcore.Problem(scale_scene(300, 2), 5)
    path = tmp_path / "oracle.json"
    monkeypatch.setattr(seed_mod, "_cache_file", lambda *a: path)
    rep = oracle_report(small, should_stop=StopAfter(1))
    assert rep["stopped"] and not path.exists()
    full = oracle_report(small)
    assert not full["stopped"] and not full["cached"] and path.exists()
    again = oracle_report(small)
    assert again["cached"] and all(again[p] == full[p] for p in PARTS)
    fresh = oracle_report(small, cache=False, memo=False)
    assert all(fresh[p]["status"] == full[p]["status"] and fresh[p].get("route") == full[p].get("route")
               for p in PARTS)


def test_stopped_then_complete_gives_the_unstopped_answer() -> None:
    prob = uavcore.Problem(scale_scene(2000, 3, (1.0, 3.0)), 5)
    clear_memo()
    stopped = oracle_report(prob, cache=False, memo=False, should_stop=StopAfter(3))
    assert stopped["stopped"]
    a = oracle_report(prob, cache=False, memo=False)
    from uavcore.route.index import clear_scene_cache

    clear_scene_cache()
    b = oracle_report(prob, cache=False, memo=False)
    for p in PARTS:
        for k in ("status", "route", "x", "length"):
            assert a[p].get(k) == b[p].get(k), (p, k)
