"""One deadline per request and stops at every stage, in the ROS-free planning step (no DDS).

``time_limit`` covers the scene build, the route oracle and the seed search (at most
``SEED_SHARE`` of it), the optimizer (what remains) and the verdict; a plan out of time returns
the best start point when the optimizer never ran, or ``TIMEOUT`` when there is none;
``should_stop`` ends the oracle, the seed search and the optimizer within 0.2 s; the seconds per
stage are in the outcome and in the record's config; the warm-up compiles the oracle's kernels.

The scenes are the default instance with many small threats (``uavcore.bench.oracle_scale``):
with the node's default encoding (free heading, DV 10) the oracle's layered search takes about
1 s (3 000 threats) and 3-4 s (10 000 threats) of wall time on the loaded 2-core machine.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from _load import stretched

from uav_planner.core import planner as planner_mod
from uav_planner.core.errors import PlanStatus
from uav_planner.core.planner import SEED_SHARE, Environment, PlanRequest, plan
from uav_planner.core.settings import PlannerParams
from uavcore.bench.oracle_scale import scale_scene
from uavcore.route.seed import SeedOutcome, clear_memo

STOP_S = 0.2
"""How soon a stop must end planning (docs/node.md: Timing)."""

SLACK_S = 0.3
"""What a request may run past ``time_limit`` here: one optimizer batch, the decoding, and the
loaded shared machine (measured: 0.003-0.01 s past the limit)."""


def _env(n: int) -> tuple[Environment, tuple[float, float, float]]:
    inst = scale_scene(n, radius=(1.0, 3.0))
    env = Environment.from_instance(inst)
    # as the node does before it serves: a kernel loaded or compiled during a request cannot be stopped
    planner_mod.warm_up(env, PlannerParams())
    # suite instances lie at origin (0, 0), 1 m/cell: map metres = cell - 0.5
    return env, (float(inst.goal[0]) - 0.5, float(inst.goal[1]) - 0.5, 0.0)


@pytest.fixture(scope="module")
def scene3k() -> tuple[Environment, tuple[float, float, float]]:
    return _env(3000)


@pytest.fixture(scope="module")
def scene10k() -> tuple[Environment, tuple[float, float, float]]:
    return _env(10000)


def _params(**kw: object) -> PlannerParams:
    return PlannerParams(**{**PlannerParams().to_dict(), **kw})


def test_time_limit_covers_the_oracle_and_the_optimizer_gets_the_rest(scene3k) -> None:  # noqa: ANN001
    env, goal = scene3k
    clear_memo()
    t = time.monotonic()
    out = plan(env, _params(time_limit=1.0), PlanRequest(goal=goal, request_id=1))
    wall = time.monotonic() - t
    assert out.status in (PlanStatus.OK, PlanStatus.NO_VALID_PATH), out.message
    assert out.stop_reason == "time_limit" and out.result.stop_reason.value == "time_limit"
    assert wall < 1.0 + stretched(SLACK_S), (wall, out.stages)
    assert set(out.stages) >= {"scene", "oracle", "seed", "optimizer", "conversion"}
    assert out.stages["scene"] + out.stages["oracle"] + out.stages["seed"] < SEED_SHARE * 1.0 + 0.1, out.stages
    assert out.stages["optimizer"] > 0.2, (out.stages, out.planning_time, out.result)  # kept its part
    assert sum(out.stages.values()) <= out.planning_time + 1e-3
    assert out.config["stages"] == out.stages and out.config["stop_reason"] == "time_limit"
    assert out.seeding.startswith(("complete", "stopped (deadline)"))


def _seed_after_deadline(rows: bool):  # noqa: ANN202
    """A seed search that uses up its whole deadline, then returns the default route (or nothing)."""
    def fake(problem, cache: bool = True, *, deadline: float | None = None, should_stop=None):  # noqa: ANN001, ANN202, ARG001
        while time.monotonic() < deadline:
            time.sleep(0.01)
        x = np.clip(np.zeros(problem.dim), problem.lower, problem.upper)[None, :] if rows else None
        return SeedOutcome(x, "stopped", "deadline", {"oracle": 0.2})
    return fake


def test_out_of_time_before_the_optimizer_returns_the_seed_or_timeout(scene3k, monkeypatch) -> None:  # noqa: ANN001
    env, goal = scene3k
    monkeypatch.setattr(planner_mod, "SEED_SHARE", 1.0)  # the seed search may use the whole limit
    monkeypatch.setattr(planner_mod, "seed_outcome", _seed_after_deadline(rows=True))
    out = plan(env, _params(time_limit=0.3), PlanRequest(goal=goal, request_id=2))
    assert out.result is not None and out.points is not None, out.message
    assert out.result.nfev == 1 and out.result.stop_reason.value == "time_limit", out.result
    assert out.stop_reason == "time_limit" and "optimizer" not in out.stages, out.stages
    assert out.status in (PlanStatus.OK, PlanStatus.NO_VALID_PATH)
    assert "before the optimizer started" in out.result.message
    assert out.planning_time < 0.3 + stretched(SLACK_S)

    monkeypatch.setattr(planner_mod, "seed_outcome", _seed_after_deadline(rows=False))
    out = plan(env, _params(time_limit=0.3), PlanRequest(goal=goal, request_id=3))
    assert out.status == PlanStatus.TIMEOUT and out.result is None and out.stop_reason == "time_limit", out
    assert "time_limit (0.3 s) reached before any path was found" in out.message
    assert out.config["stages"] == out.stages and "oracle" in out.stages


def _stop_after(delay: float) -> tuple[threading.Event, list[float]]:
    ev, when = threading.Event(), []

    def fire() -> None:
        when.append(time.monotonic())
        ev.set()

    threading.Timer(delay, fire).start()
    return ev, when


def test_should_stop_during_the_oracle_ends_the_plan_within_0_2_s(scene10k) -> None:  # noqa: ANN001
    env, goal = scene10k
    clear_memo()
    ev, when = _stop_after(stretched(0.6))  # in the oracle (3-4 s of it quiet)
    out = plan(env, _params(), PlanRequest(goal=goal, request_id=4), should_stop=ev.is_set)
    latency = time.monotonic() - when[0]
    assert out.status == PlanStatus.PREEMPTED and "in the route oracle" in out.message, out.message
    assert "optimizer" not in out.stages and out.stop_reason == "cancelled", out.stages
    assert latency < stretched(STOP_S), latency


def test_should_stop_during_the_optimizer_ends_the_plan_within_0_2_s(scene3k) -> None:  # noqa: ANN001
    env, goal = scene3k
    ev, when = _stop_after(0.5)
    out = plan(env, _params(seed_route=False, budget_evaluations=10**8), PlanRequest(goal=goal, request_id=5),
               should_stop=ev.is_set)
    latency = time.monotonic() - when[0]
    assert out.status == PlanStatus.PREEMPTED and "in the optimizer" in out.message, out.message
    assert out.seeding == "off" and "optimizer" in out.stages
    assert latency < stretched(STOP_S), latency


def test_warm_up_compiles_the_oracle_kernels(monkeypatch) -> None:  # noqa: ANN001
    calls = []
    monkeypatch.setattr(planner_mod, "oracle_warm_up", lambda: calls.append(1) or 0.0)
    planner_mod.warm_up(None, PlannerParams())
    assert calls == [1]


@pytest.mark.parametrize("how", ["cancel", "shutdown"])
def test_the_schedulers_cancel_and_shutdown_during_the_oracle_answer_within_0_2_s(scene10k, how: str) -> None:  # noqa: ANN001
    from uav_planner.core.scheduler import CALL, Job, Scheduler

    env, goal = scene10k
    clear_memo()
    answered: list[tuple[float, Job]] = []
    sched = Scheduler(lambda job: plan(env, job.params, job.request, should_stop=job.should_stop),
                      lambda job: answered.append((time.monotonic(), job))).start()
    try:
        assert sched.ready.wait(10.0)
        job = sched.submit(Job(PlanRequest(goal=goal, source=CALL, request_id=sched.arrive()), _params()))
        time.sleep(stretched(0.6))  # in the oracle (3-4 s of it)
        assert not job.done
        t = time.monotonic()
        if how == "cancel":
            assert sched.cancel(job.rid, "a test")
            assert job.wait(5.0)
        else:
            sched.shutdown()
    finally:
        sched.shutdown()
    (when, done), = answered
    assert done is job and job.outcome.status == PlanStatus.CANCELLED, job.outcome
    assert "in the route oracle" in job.outcome.message and "optimizer" not in job.outcome.stages
    assert when - t < stretched(STOP_S), when - t
