"""The scheduler's worker is supervised (no ROS, no DDS): every stage of a request that raises
fails that request with a status and the worker serves the next one; a worker that ends anyway
says so, and every request is answered with the reason at once instead of waiting."""

from __future__ import annotations

import threading

import pytest

from uav_planner.core.errors import PlanStatus
from uav_planner.core.planner import PlanOutcome, PlanRequest
from uav_planner.core.scheduler import CALL, GOAL, Job, Scheduler

WAIT = 10.0


def _job(s: Scheduler, source: str = CALL) -> Job:
    return Job(PlanRequest(goal=(1.0, 2.0, 0.0), source=source, request_id=s.arrive()))


class Stages:
    """``plan`` and ``finish`` of a scheduler; ``broken[stage]`` names the request whose stage
    raises (``finish``: only its first, successful answer; ``exit``: ``plan`` raises SystemExit)."""

    def __init__(self, **broken: int) -> None:
        self.broken = broken
        self.answers: list[tuple[int, PlanStatus, str]] = []
        self._lock = threading.Lock()

    def plan(self, job: Job) -> PlanOutcome:
        if self.broken.get("plan") == job.rid:
            msg = f"plan of {job.rid} broke"
            raise RuntimeError(msg)
        if self.broken.get("exit") == job.rid:
            raise SystemExit(3)  # ends a thread silently unless someone catches it
        return PlanOutcome(PlanStatus.OK, f"planned {job.rid}")

    def finish(self, job: Job) -> None:
        if self.broken.get("finish") == job.rid and job.outcome.ok:
            msg = f"answer of {job.rid} broke"
            raise RuntimeError(msg)
        with self._lock:
            self.answers.append((job.rid, job.outcome.status, job.outcome.message))


def test_every_stage_that_raises_fails_its_request_and_the_next_one_succeeds() -> None:
    st = Stages(plan=2, finish=3)
    errors: list[str] = []
    calls = {"n": 0}

    def snapshot() -> object:
        calls["n"] += 1
        if calls["n"] == 1:  # request 1's snapshot
            msg = "snapshot broke"
            raise RuntimeError(msg)
        return "params"

    s = Scheduler(st.plan, st.finish, snapshot=snapshot, log_error=errors.append).start()
    jobs = [s.submit(_job(s)) for _ in range(4)]
    assert all(s.wait(j) for j in jobs)
    by = {rid: (status, msg) for rid, status, msg in st.answers}
    assert by[1][0] == PlanStatus.UNKNOWN and "snapshot broke" in by[1][1]
    assert by[2][0] == PlanStatus.UNKNOWN and "plan of 2 broke" in by[2][1]
    assert by[3][0] == PlanStatus.UNKNOWN and "answering it raised" in by[3][1]  # answered again, as an error
    assert by[4][0] == PlanStatus.OK and s.alive
    assert len(errors) == 3
    s.shutdown(WAIT)


def test_a_superseded_goal_whose_answer_raises_stays_quiet() -> None:
    gate = threading.Event()
    answers: list[Job] = []

    def plan(job: Job) -> PlanOutcome:
        while not gate.wait(0.005):
            if job.should_stop():
                return PlanOutcome(PlanStatus.PREEMPTED, "stopped")
        return PlanOutcome(PlanStatus.OK, "ok")

    tries: list[int] = []

    def finish(job: Job) -> None:
        tries.append(job.rid)
        if tries.count(1) == 1 and job.rid == 1:
            msg = "first answer broke"
            raise RuntimeError(msg)
        answers.append(job)

    s = Scheduler(plan, finish, log_error=lambda _: None).start()
    a = s.submit(_job(s, GOAL))
    b = s.submit(_job(s, GOAL))
    gate.set()
    assert s.wait(a) and s.wait(b)
    assert tries.count(1) == 2  # answered again after the first answer raised
    first = next(j for j in answers if j.rid == 1)
    assert first.outcome.status == PlanStatus.PREEMPTED and not first.publishes  # never published
    assert "answering it raised RuntimeError('first answer broke')" in first.outcome.message
    s.shutdown(WAIT)


@pytest.mark.parametrize("source", [GOAL, CALL])
def test_a_worker_that_ends_says_so_and_every_request_is_answered_at_once(source: str) -> None:
    st = Stages(exit=2)
    stopped: list[str] = []
    errors: list[str] = []
    s = Scheduler(st.plan, st.finish, log_error=errors.append, on_stop=stopped.append).start()
    first = s.submit(_job(s, source))
    assert s.wait(first, 0.01) and first.outcome.ok
    dying = s.submit(_job(s, source))
    assert dying.wait(WAIT) and dying.outcome.status == PlanStatus.UNKNOWN
    assert "the planning worker stopped: SystemExit(3)" in dying.outcome.message
    assert stopped == ["the planning worker stopped: SystemExit(3)"]
    assert not s.alive and s.stopped is not None
    later = s.submit(_job(s, source))
    assert later.done and later.outcome.status == PlanStatus.UNKNOWN  # answered at once, nobody waits
    assert "the planning worker stopped" in later.outcome.message
    assert [rid for rid, *_ in st.answers] == [1, 2, 3]
    s.shutdown(WAIT)


def test_jobs_waiting_when_the_worker_ends_are_answered_with_the_reason() -> None:
    release = threading.Event()

    def plan(job: Job) -> PlanOutcome:
        release.wait(WAIT)
        raise SystemExit(1)

    got: list[Job] = []
    s = Scheduler(plan, got.append, log_error=lambda _: None).start()
    jobs = [s.submit(_job(s)) for _ in range(3)]
    release.set()
    assert all(s.wait(j) for j in jobs)
    assert [j.outcome.status for j in jobs] == [PlanStatus.UNKNOWN] * 3
    assert all("worker stopped" in j.outcome.message for j in jobs)
    s.shutdown(WAIT)
