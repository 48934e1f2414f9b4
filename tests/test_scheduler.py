"""The node's request scheduler without ROS or DDS (:mod:`uav_planner.core.scheduler`): a fake
planner callable stands in for the optimizer, so every test is fast and deterministic."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator

import pytest

from uav_planner.core.errors import PlanStatus
from uav_planner.core.planner import PlanOutcome, PlanRequest
from uav_planner.core.scheduler import CALL, GET_PLAN_QUEUE_MAX, GOAL, Job, RequestCounter, Scheduler

WAIT = 10.0  # seconds any wait in these tests may take before it counts as a hang


class FakePlanner:
    """Plans a job by waiting: until released (``gate``), or until the job should stop (then
    ``PREEMPTED``, as ``uav_planner.core.planner.plan`` answers a fired ``should_stop``)."""

    def __init__(self, *, hold: bool = False, fail: Callable[[Job], bool] | None = None) -> None:
        self.gate = threading.Event()
        if not hold:
            self.gate.set()
        self.started: list[int] = []
        self.running = threading.Event()
        self.fail = fail
        self._lock = threading.Lock()

    def __call__(self, job: Job) -> PlanOutcome:
        with self._lock:
            self.started.append(job.rid)
        self.running.set()
        if self.fail is not None and self.fail(job):
            msg = f"stage of request {job.rid} broke"
            raise RuntimeError(msg)
        while not self.gate.wait(0.005):
            if job.should_stop():
                return PlanOutcome(PlanStatus.PREEMPTED, f"request {job.rid} preempted after 7 evaluations")
        return PlanOutcome(PlanStatus.OK, f"planned {job.rid}")


class Answers:
    """The scheduler's ``finish`` hook: every answer, in the order given."""

    def __init__(self) -> None:
        self.jobs: list[Job] = []
        self._lock = threading.Lock()

    def __call__(self, job: Job) -> None:
        assert job.outcome is not None
        with self._lock:
            self.jobs.append(job)

    def by_rid(self) -> dict[int, list[Job]]:
        out: dict[int, list[Job]] = {}
        for j in self.jobs:
            out.setdefault(j.rid, []).append(j)
        return out


def _job(s: Scheduler, source: str = GOAL) -> Job:
    return Job(PlanRequest(goal=(1.0, 2.0, 0.0), source=source, request_id=s.arrive()))


@pytest.fixture
def errors() -> list[str]:
    return []


def _make(planner: FakePlanner, answers: Answers, errors: list[str], **kw: object) -> Scheduler:
    return Scheduler(planner, answers, log_error=errors.append, **kw).start()  # type: ignore[arg-type]


@pytest.fixture
def held(errors: list[str]) -> Iterator[tuple[Scheduler, FakePlanner, Answers]]:
    """A scheduler whose planner holds every job until ``planner.gate`` is set."""
    planner, answers = FakePlanner(hold=True), Answers()
    s = _make(planner, answers, errors)
    yield s, planner, answers
    planner.gate.set()
    s.shutdown(WAIT)
    assert not s.alive


def test_numbers_increase_and_a_counter_can_outlive_a_scheduler(errors: list[str]) -> None:
    counter = RequestCounter()
    a = Scheduler(FakePlanner(), Answers(), counter=counter, log_error=errors.append)
    b = Scheduler(FakePlanner(), Answers(), counter=counter, log_error=errors.append)
    assert [a.arrive(), a.arrive(), b.arrive()] == [1, 2, 3]


def test_a_goal_is_planned_and_answered_once(errors: list[str]) -> None:
    planner, answers = FakePlanner(), Answers()
    s = _make(planner, answers, errors, snapshot=lambda: "params at start")
    job = s.submit(_job(s))
    assert s.wait(job) and job.outcome.status == PlanStatus.OK and job.publishes
    assert job.ran and job.params == "params at start"
    assert [j.rid for j in answers.jobs] == [job.rid]
    s.shutdown(WAIT)
    assert not s.alive and errors == []


def test_burst_from_several_threads_only_the_newest_goal_is_planned_to_the_end(
        held: tuple[Scheduler, FakePlanner, Answers]) -> None:
    s, planner, answers = held
    first = s.submit(_job(s))
    assert planner.running.wait(WAIT)  # the first goal runs; the burst supersedes it mid-plan
    jobs: list[Job] = [first]
    lock = threading.Lock()
    go = threading.Barrier(8)

    def burst() -> None:
        go.wait()
        for _ in range(25):
            j = _job(s)  # number first, submission later: threads overtake one another in between
            s.submit(j)
            with lock:
                jobs.append(j)

    threads = [threading.Thread(target=burst) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(WAIT)
    planner.gate.set()
    for j in jobs:
        assert s.wait(j)
    newest = max(j.rid for j in jobs)
    got = answers.by_rid()
    assert sorted(got) == sorted(j.rid for j in jobs)
    assert all(len(v) == 1 for v in got.values()), "a job was answered twice"
    final = {rid: v[0].outcome for rid, v in got.items()}
    assert final[newest].status == PlanStatus.OK
    older = [o for rid, o in final.items() if rid != newest]
    assert len(older) == 200 and all(o.status == PlanStatus.PREEMPTED for o in older)
    assert all(o.message.startswith(f"request {rid} superseded by request ") and ", a newer goal, " in o.message
               for rid, o in final.items() if rid != newest)
    assert "while it was planning (request 1 preempted after 7 evaluations)" in final[first.rid].message
    # what goes on the plan topic: the newest goal only, and never an older answer after a newer one
    published = [j.rid for j in answers.jobs if j.publishes]
    assert published == [newest]
    # the worker planned the first goal, then at most the goals that were newest when it looked
    assert planner.started[0] == first.rid and planner.started[-1] == newest


def test_a_goal_that_arrives_after_a_newer_one_is_superseded_on_arrival(
        held: tuple[Scheduler, FakePlanner, Answers]) -> None:
    s, planner, answers = held
    late, early = _job(s), _job(s)  # numbered 1, 2; submitted 2, 1
    s.submit(early)
    s.submit(late)
    assert late.done and late.outcome.status == PlanStatus.PREEMPTED
    assert late.outcome.message == "request 1 superseded by request 2, a newer goal, before it started"
    planner.gate.set()
    assert s.wait(early) and early.outcome.ok
    assert [j.rid for j in answers.jobs if j.publishes] == [2]


def test_a_goal_rejected_on_arrival_still_supersedes_and_its_answer_publishes(
        held: tuple[Scheduler, FakePlanner, Answers]) -> None:
    s, planner, _answers = held
    running = s.submit(_job(s))
    assert planner.running.wait(WAIT)
    bad = _job(s)
    bad.outcome = PlanOutcome(PlanStatus.TF_ERROR, "frame 'odom' is not map")
    s.submit(bad)
    assert bad.done and bad.outcome.status == PlanStatus.TF_ERROR and bad.publishes and not bad.ran
    assert s.wait(running) and running.outcome.status == PlanStatus.PREEMPTED and not running.publishes


def test_a_goal_that_finished_after_a_newer_one_arrived_is_never_published(errors: list[str]) -> None:
    # a planner that ignores should_stop: the newer goal arrives while it finishes
    box: dict[str, Scheduler] = {}
    newer: list[Job] = []

    def stubborn(job: Job) -> PlanOutcome:
        if job.rid == 1:
            newer.append(box["s"].submit(_job(box["s"])))
        return PlanOutcome(PlanStatus.OK, f"planned {job.rid}")

    answers2 = Answers()
    s2 = box["s"] = Scheduler(stubborn, answers2, log_error=errors.append).start()
    old = s2.submit(_job(s2))
    assert s2.wait(old) and s2.wait(newer[0])
    assert old.outcome.status == PlanStatus.PREEMPTED and not old.publishes
    assert old.outcome.message == ("request 1 superseded by request 2, a newer goal, after it finished, before its "
                                   "answer was published (planned 1)")
    assert [j.rid for j in answers2.jobs if j.publishes] == [2]
    s2.shutdown(WAIT)


def test_get_plan_calls_are_queued_in_order_and_never_superseded(
        held: tuple[Scheduler, FakePlanner, Answers]) -> None:
    s, planner, _answers = held
    calls = [s.submit(_job(s, CALL)) for _ in range(3)]
    goal = s.submit(_job(s, GOAL))
    later = s.submit(_job(s, CALL))
    planner.gate.set()
    for j in [*calls, goal, later]:
        assert s.wait(j) and j.outcome.ok, j.outcome
    assert planner.started == [1, 2, 3, 4, 5]  # by number: the goal between the calls
    assert [j.publishes for j in (*calls, goal, later)] == [False, False, False, True, False]


def test_a_full_queue_answers_queue_full_at_once(held: tuple[Scheduler, FakePlanner, Answers]) -> None:
    s, planner, _answers = held
    running = s.submit(_job(s, CALL))
    assert planner.running.wait(WAIT)  # the running call is not counted
    waiting = [s.submit(_job(s, CALL)) for _ in range(GET_PLAN_QUEUE_MAX)]
    over = s.submit(_job(s, CALL))
    assert over.done and over.outcome.status == PlanStatus.QUEUE_FULL and "retry later" in over.outcome.message
    assert not any(j.done for j in waiting)
    planner.gate.set()
    for j in [running, *waiting]:
        assert s.wait(j) and j.outcome.ok


def test_cancel_a_waiting_and_the_running_request(held: tuple[Scheduler, FakePlanner, Answers]) -> None:
    s, planner, _answers = held
    running = s.submit(_job(s, CALL))
    assert planner.running.wait(WAIT)
    waiting = s.submit(_job(s, CALL))
    assert s.cancel(waiting.rid)
    assert waiting.done and waiting.outcome.status == PlanStatus.CANCELLED and not waiting.ran
    assert waiting.outcome.message == "request 2 cancelled by a cancel request, before it started"
    assert s.cancel(running.rid, "the operator")
    assert s.wait(running) and running.outcome.status == PlanStatus.CANCELLED
    assert running.outcome.message.startswith("request 1 cancelled by the operator, while it was planning")
    assert not s.cancel(99)
    nxt = s.submit(_job(s, GOAL))
    planner.gate.set()
    assert s.wait(nxt) and nxt.outcome.ok  # the worker serves on


def test_shutdown_while_a_plan_runs_ends_the_worker_and_answers_everyone(
        held: tuple[Scheduler, FakePlanner, Answers]) -> None:
    s, planner, answers = held
    running = s.submit(_job(s, GOAL))
    assert planner.running.wait(WAIT)
    waiting = [s.submit(_job(s, CALL)) for _ in range(3)]
    waiters = [threading.Thread(target=s.wait, args=(j,)) for j in waiting]
    for t in waiters:
        t.start()
    t0 = time.monotonic()
    s.shutdown(WAIT)  # the planner is still held: only should_stop can end it
    assert time.monotonic() - t0 < WAIT and not s.alive
    for t in waiters:
        t.join(WAIT)
        assert not t.is_alive()
    assert running.outcome.status == PlanStatus.CANCELLED and running.ran
    assert "cancelled by the node's shutdown, while it was planning" in running.outcome.message
    assert all(j.outcome.status == PlanStatus.CANCELLED and "before it started" in j.outcome.message
               for j in waiting)
    late = s.submit(_job(s, CALL))
    assert late.done and late.outcome.status == PlanStatus.CANCELLED
    assert sorted(j.rid for j in answers.jobs) == [1, 2, 3, 4, 5]
    s.shutdown(WAIT)  # twice is fine


def test_an_exception_in_the_planning_stage_fails_that_request_only(errors: list[str]) -> None:
    planner, answers = FakePlanner(fail=lambda job: job.rid == 1), Answers()
    s = _make(planner, answers, errors)
    bad = s.submit(_job(s, CALL))
    assert s.wait(bad) and bad.outcome.status == PlanStatus.UNKNOWN
    assert "the planning step raised RuntimeError('stage of request 1 broke')" in bad.outcome.message
    good = s.submit(_job(s, CALL))
    assert s.wait(good) and good.outcome.ok and s.alive
    assert any("stage of request 1 broke" in e for e in errors)  # said, never silent
    s.shutdown(WAIT)


def test_an_exception_while_answering_is_logged_and_the_worker_serves_on(errors: list[str]) -> None:
    answered: list[int] = []

    def finish(job: Job) -> None:
        if job.rid == 1:
            msg = "publisher gone"
            raise RuntimeError(msg)
        answered.append(job.rid)

    s = Scheduler(FakePlanner(), finish, log_error=errors.append).start()
    a = s.submit(_job(s, CALL))
    assert s.wait(a)  # its caller is released all the same
    b = s.submit(_job(s, CALL))
    assert s.wait(b) and answered == [2] and s.alive
    assert any("request 1: answering it failed" in e for e in errors)
    s.shutdown(WAIT)


def test_a_failing_prologue_is_said_and_the_worker_serves(errors: list[str]) -> None:
    def prologue() -> None:
        msg = "warm-up broke"
        raise RuntimeError(msg)

    s = _make(FakePlanner(), Answers(), errors, prologue=prologue)
    assert s.ready.wait(WAIT)
    j = s.submit(_job(s))
    assert s.wait(j) and j.outcome.ok
    assert any("warm-up broke" in e for e in errors)
    s.shutdown(WAIT)


def test_a_worker_that_does_not_stop_in_time_is_answered_by_the_shutdown_and_only_once(errors: list[str]) -> None:
    """A stage that never looks at the stop flag (here: a planner that ignores it until released)
    must not hold the shutdown: after ``timeout`` the shutdown answers the running job
    ``CANCELLED`` itself, says where the worker was, and the worker's late answer is dropped."""
    gate, running = threading.Event(), threading.Event()

    def deaf(job: Job) -> PlanOutcome:
        running.set()
        gate.wait(WAIT)  # never polls job.should_stop()
        return PlanOutcome(PlanStatus.OK, f"planned {job.rid} anyway")

    answers = Answers()
    s = Scheduler(deaf, answers, log_error=errors.append).start()
    job = s.submit(_job(s, GOAL))
    assert running.wait(WAIT)
    t0 = time.monotonic()
    s.shutdown(0.3)
    dt = time.monotonic() - t0
    assert dt < 0.3 + 2.0, dt  # the wait plus answering, on a loaded machine
    assert job.done and job.outcome.status == PlanStatus.CANCELLED, job.outcome
    assert "did not stop within 0.3 s of the shutdown" in job.outcome.message
    assert "deaf (test_scheduler.py:" in job.outcome.message  # where the worker was
    assert any("did not stop within 0.3 s" in e for e in errors), errors
    gate.set()  # the worker now finishes its plan: its answer must not go out a second time
    s._worker.join(WAIT)
    assert not s.alive
    assert [j.rid for j in answers.jobs] == [job.rid]
    assert job.outcome.status == PlanStatus.CANCELLED
