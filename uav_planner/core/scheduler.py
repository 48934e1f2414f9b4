"""The node's request scheduler, ROS-free: order, the newest goal wins, the ``get_plan`` queue,
the worker thread, cancel and shutdown, and *the one* decision whether a request was
superseded.

The ROS shell (:mod:`uav_planner.ros.shell`) turns messages into :class:`Job` s and
:meth:`Scheduler.submit` s them; the scheduler calls two functions it was given:

* ``plan(job) -> PlanOutcome`` on its worker thread, for the waiting job with the lowest
  number; it must poll :meth:`Job.should_stop` (``uavcore.minimize``'s ``should_stop``);
* ``finish(job)`` exactly once per job, when the job's final outcome is settled (by
  :meth:`Scheduler._settle`): it answers the job (records it, publishes it).

**Order.** Every request gets a sequence number at arrival (:meth:`Scheduler.arrive`, from a
:class:`RequestCounter` that may outlive the scheduler). Every later decision compares these
numbers, never the order in which concurrent callers happen to reach a lock.

**The newest goal wins.** A goal (``source`` in :data:`GOAL_SOURCES`: a ``goal_pose`` message or a
``compute_path_to_pose`` action goal, one kind for this rule) with a higher number than every
earlier goal supersedes them: the waiting one is answered at once, the running one is stopped
through :meth:`Job.should_stop`, and one that arrives after a newer goal (a concurrent caller
overtook it) is answered on arrival. Whether a goal *was* superseded is decided in one place,
:meth:`Scheduler._settle`, under the same lock as every ``finish`` call: a goal is
superseded when a goal with a higher number was submitted before its outcome was settled.
Since a goal's number becomes the newest when it is submitted and answers are settled one at a
time, the goals whose answers go out (:attr:`Job.publishes`) do so in increasing order: an
older plan never replaces a newer one.

**get_plan calls are queued, not superseded.** They wait in a FIFO bounded by ``queue_max``
(:data:`GET_PLAN_QUEUE_MAX`) and are served in number order with the goals; a goal never
cancels them. A call that finds the queue full is answered at once with ``QUEUE_FULL``.

**Cancel and shutdown.** :meth:`Scheduler.cancel` stops one request (waiting or running);
:meth:`Scheduler.shutdown` stops the running one, ends the worker and answers every waiting
request ``CANCELLED``.

**Supervision: the worker never dies silently.** Every stage of a request on the worker is
guarded: the parameter snapshot or the planning step raising fails that request with
``UNKNOWN`` (the error in the message); ``finish`` raising is logged and ``finish`` is called
once more with an ``UNKNOWN`` outcome (a superseded or cancelled job keeps its quiet status),
so the caller still gets an error answer; then the worker serves the next request. Should the
worker itself end anyway (a ``BaseException`` such as ``SystemExit`` from a library), the
scheduler says so: ``on_stop`` gets the reason (the node publishes an ERROR status), the
running and every waiting job are answered ``UNKNOWN`` with that reason, and every later
request is answered the same at once (:attr:`Scheduler.stopped`), so no caller waits for a
worker that is gone.
"""

from __future__ import annotations

import collections
import dataclasses
import itertools
import sys
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from uav_planner.core.errors import PlanStatus
from uav_planner.core.planner import PlanOutcome, PlanRequest

__all__ = ["ACTION", "CALL", "GET_PLAN_QUEUE_MAX", "GOAL", "GOAL_SOURCES", "SHUTDOWN_WAIT_S", "Job", "RequestCounter",
           "Scheduler", "cancelled", "superseded"]

SHUTDOWN_WAIT_S = 3.0
"""How long :meth:`Scheduler.shutdown` waits for the running plan to stop (every stage looks at
the stop flag every few milliseconds) before it answers the plan ``CANCELLED`` itself: within
``ros2 launch``'s 5 s from SIGTERM to SIGKILL, so the answer and its record are never lost."""

GOAL = "goal_pose"
"""``PlanRequest.source`` of a goal message: the newest goal wins."""

ACTION = "compute_path_to_pose"
"""``PlanRequest.source`` of an action goal (Nav2's ``ComputePathToPose``): a goal like ``goal_pose``."""

GOAL_SOURCES = (GOAL, ACTION)
"""The sources whose requests are goals: a newer one of either supersedes every older one of both."""

CALL = "get_plan"
"""``PlanRequest.source`` of a service call: queued, never superseded."""

GET_PLAN_QUEUE_MAX = 16
"""Most ``get_plan`` calls waiting at once (the running one not counted); more get ``QUEUE_FULL``."""

_QUIET = (PlanStatus.PREEMPTED, PlanStatus.CANCELLED)

SHUTDOWN = "the node's shutdown"
"""The reason :meth:`Scheduler.shutdown` gives the requests it cancels."""


def _stage(outcome: PlanOutcome | None) -> str:
    """Where a request was when it was superseded or cancelled (``outcome``: what it had then)."""
    if outcome is None:
        return "before it started"
    if outcome.status == PlanStatus.PREEMPTED:  # planning stopped through should_stop
        return f"while it was planning ({outcome.message})"
    return f"after it finished, before its answer was published ({outcome.message})"


def superseded(job: Job, by: int, outcome: PlanOutcome | None) -> PlanOutcome:
    """``PREEMPTED``, in the one wording of a superseded goal; the rest of ``outcome`` is kept."""
    return _restate(outcome, PlanStatus.PREEMPTED,
                    f"request {job.rid} superseded by request {by}, a newer goal, {_stage(outcome)}")


def cancelled(job: Job, why: str, outcome: PlanOutcome | None) -> PlanOutcome:
    """``CANCELLED``, in the one wording of a cancelled request; the rest of ``outcome`` is kept."""
    return _restate(outcome, PlanStatus.CANCELLED, f"request {job.rid} cancelled by {why}, {_stage(outcome)}")


def _restate(outcome: PlanOutcome | None, status: PlanStatus, message: str) -> PlanOutcome:
    if outcome is None:
        return PlanOutcome(status, message)
    outcome.status, outcome.message = status, message
    return outcome


class RequestCounter:
    """Hands out increasing request numbers (thread-safe); 1 first."""

    def __init__(self) -> None:
        self._next = itertools.count(1)
        self._lock = threading.Lock()

    def __call__(self) -> int:
        with self._lock:
            return next(self._next)


@dataclass(eq=False)
class Job:
    """One request on its way through the scheduler.

    Attributes:
        request: what to plan (its ``request_id`` is the job's number, ``source`` its kind).
        params: the parameter snapshot at arrival; with a ``snapshot`` function the worker
            replaces it by the one taken when the job starts (the one it runs with).
        outcome: the final outcome once settled; set before :meth:`Scheduler.submit` for a
            request rejected on arrival (a bad pose): it is answered without planning.
        path: free for the shell (the answer's path message); the scheduler never reads it.
        scene: free for the shell (what the job was planned on).
        ran: the worker took it (it is recorded even when a stage then fails).
        cancelled_by: why it was cancelled (``None``: it was not).
        overrides: parameter values for this request only (a ``planner_id``'s optimizer), put over
            the snapshot the job runs with (``dataclasses.replace``), so that its answer and its
            record name what ran.
    """

    request: PlanRequest
    params: Any = None
    outcome: PlanOutcome | None = None
    path: Any = None
    scene: Any = None
    ran: bool = False
    cancelled_by: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    _stop: threading.Event = field(default_factory=threading.Event, repr=False)
    _done: threading.Event = field(default_factory=threading.Event, repr=False)
    _answered: bool = field(default=False, repr=False)  # finish was called (under the answer lock)

    @property
    def rid(self) -> int:
        """The job's sequence number."""
        return self.request.request_id

    @property
    def is_goal(self) -> bool:
        """A goal (newest wins), not a queued call."""
        return self.request.source in GOAL_SOURCES

    @property
    def publishes(self) -> bool:
        """Its answer goes on the goal's topic: a goal that was neither superseded nor cancelled
        (a failed one too: its empty path replaces the old plan). Read it in ``finish``."""
        return self.is_goal and self.outcome is not None and self.outcome.status not in _QUIET

    @property
    def done(self) -> bool:
        """Answered (``finish`` returned)."""
        return self._done.is_set()

    def should_stop(self) -> bool:
        """True once the job is superseded or cancelled: planning should stop."""
        return self._stop.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the job is answered; False on timeout."""
        return self._done.wait(timeout)


class Scheduler:
    """Request order, newest-goal-wins, the bounded call queue and the worker (module docstring).

    Args:
        plan: plans one job on the worker thread and returns its outcome.
        finish: answers one job once its outcome is settled (called once per job, on the worker
            thread or on the submitting thread for jobs answered at once; one call at a time).
        snapshot: the current parameters, taken when a job starts (``None``: keep ``job.params``).
        prologue: run by the worker before it serves (a warm-up); :attr:`ready` is set after it.
        counter: where request numbers come from (a node keeps one for its whole life).
        queue_max: most ``get_plan`` calls waiting at once.
        log_error: receives a line for every error the worker survives (default: stderr).
        on_stop: called once with the reason if the worker ends other than by :meth:`shutdown`.
    """

    def __init__(self, plan: Callable[[Job], PlanOutcome], finish: Callable[[Job], None], *,
                 snapshot: Callable[[], Any] | None = None, prologue: Callable[[], None] | None = None,
                 counter: RequestCounter | None = None, queue_max: int = GET_PLAN_QUEUE_MAX,
                 log_error: Callable[[str], None] | None = None,
                 on_stop: Callable[[str], None] | None = None) -> None:
        self._plan = plan
        self._finish_hook = finish
        self._snapshot = snapshot
        self._prologue = prologue
        self.arrive: Callable[[], int] = counter if counter is not None else RequestCounter()
        """The next request number: the first thing a request's callback takes."""
        self.queue_max = queue_max
        self._log_error = log_error or (lambda line: print(f"uav_planner scheduler: {line}", file=sys.stderr))
        self._on_stop = on_stop
        # scheduling state, guarded by _cv
        self._cv = threading.Condition()
        self._latest_goal = 0
        self._goal_pending: Job | None = None
        self._queue: collections.deque[Job] = collections.deque()
        self._current: Job | None = None
        self._stopping = False
        self._stopped: str | None = None  # why the worker ended other than by shutdown()
        # answers are settled and given one at a time (lock order: _answer_lock, then _cv)
        self._answer_lock = threading.RLock()
        self.ready = threading.Event()
        """Set once the prologue is done and the worker serves."""
        self._worker = threading.Thread(target=self._work, name="uav_planner.worker", daemon=True)

    # ------------------------------------------------------------------ life
    def start(self) -> Scheduler:
        """Start the worker (it runs the prologue first); returns ``self``."""
        self._worker.start()
        return self

    @property
    def alive(self) -> bool:
        """The worker thread runs."""
        return self._worker.is_alive()

    @property
    def stopped(self) -> str | None:
        """Why the worker ended other than by :meth:`shutdown` (``None``: it did not)."""
        return self._stopped

    @property
    def stopping(self) -> bool:
        """:meth:`shutdown` was called."""
        return self._stopping

    def shutdown(self, timeout: float = SHUTDOWN_WAIT_S) -> None:
        """Cancel the running job, end the worker (waiting up to ``timeout`` s) and answer every
        waiting job ``CANCELLED``. Safe to call twice and from ``finish``."""
        with self._cv:
            self._stopping = True
            cur = self._current
            if cur is not None and cur.cancelled_by is None:
                cur.cancelled_by = SHUTDOWN
                cur._stop.set()
            self._cv.notify_all()
        if self._worker.is_alive() and threading.current_thread() is not self._worker:
            self._worker.join(timeout)
            if self._worker.is_alive():
                self._abandon(timeout)
        self._drain()

    def _abandon(self, timeout: float) -> None:
        """The worker did not stop within ``timeout`` s of :meth:`shutdown` (a stage that does not
        look at the stop flag, or a machine too busy to run it): say where it is, and answer its job
        ``CANCELLED`` from here, so that the caller and the record get the answer before the process
        ends. Should the worker still answer the job later, that answer is dropped (one ``finish``
        per job)."""
        frame = sys._current_frames().get(self._worker.ident or -1)
        where = "unknown"
        if frame is not None:
            summary = traceback.extract_stack(frame)[-3:]
            where = " <- ".join(f"{fr.name} ({fr.filename.rsplit('/', 1)[-1]}:{fr.lineno})"
                                for fr in reversed(summary))
        note = f"the planning worker did not stop within {timeout:.1f} s of the shutdown (it was at {where})"
        self._log_error(note)
        with self._cv:
            cur = self._current
        if cur is not None and not cur.done:
            self._answer(cur, PlanOutcome(PlanStatus.PREEMPTED, f"request {cur.rid}: {note}"))

    # ------------------------------------------------------------------ requests
    def submit(self, job: Job) -> Job:
        """Schedule ``job``, or answer it at once (shutting down, superseded on arrival, queue
        full, or an outcome already set). A goal supersedes every older goal even when it is
        answered at once (a bad pose: its empty answer replaces the old plan). Returns ``job``."""
        now: list[Job] = []
        with self._cv:
            if self._stopping:
                job.cancelled_by = SHUTDOWN
                now.append(job)
            elif self._stopped is not None:
                if job.is_goal:
                    self._latest_goal = max(self._latest_goal, job.rid)
                if job.outcome is None:
                    job.outcome = self._stopped_outcome(job)
                now.append(job)
            elif job.is_goal:
                if job.rid > self._latest_goal:
                    self._latest_goal = job.rid
                    old, self._goal_pending = self._goal_pending, None
                    if old is not None:
                        old._stop.set()
                        now.append(old)
                    cur = self._current
                    if cur is not None and cur.is_goal:
                        cur._stop.set()
                if job.outcome is not None or job.rid < self._latest_goal:
                    now.append(job)
                else:
                    self._goal_pending = job
                    self._cv.notify_all()
            elif job.outcome is not None:
                now.append(job)
            elif len(self._queue) >= self.queue_max:
                job.outcome = PlanOutcome(PlanStatus.QUEUE_FULL,
                                          f"get_plan request {job.rid} refused: {self.queue_max} calls are already "
                                          "waiting (GET_PLAN_QUEUE_MAX); retry later")
                now.append(job)
            else:
                self._queue.append(job)
                self._cv.notify_all()
        for j in sorted(now, key=lambda j: j.rid):
            self._answer(j, j.outcome)
        return job

    def cancel(self, rid: int, why: str = "a cancel request") -> bool:
        """Cancel request ``rid``: a waiting one is answered ``CANCELLED`` at once, the running one
        stops planning and is answered ``CANCELLED`` (unless it had finished already). False when
        no waiting or running request has that number."""
        with self._cv:
            cur = self._current
            if cur is not None and cur.rid == rid:
                if cur.cancelled_by is None:
                    cur.cancelled_by = why
                cur._stop.set()
                return True
            if self._goal_pending is not None and self._goal_pending.rid == rid:
                job, self._goal_pending = self._goal_pending, None
            else:
                job = next((j for j in self._queue if j.rid == rid), None)
                if job is None:
                    return False
                self._queue.remove(job)
            job.cancelled_by = why
            job._stop.set()
        self._answer(job, None)
        return True

    def wait(self, job: Job, poll: float = 0.1) -> bool:
        """Block until ``job`` is answered; False if the worker ended without answering it."""
        while not job.wait(poll):
            if (self._stopping or self._stopped is not None) and not self._worker.is_alive():
                self._drain()
                return job.done
        return True

    # ------------------------------------------------------------------ the one decision
    def _settle(self, job: Job, outcome: PlanOutcome | None) -> PlanOutcome:
        """The final outcome of ``job`` (call with ``_cv`` held): superseded, cancelled, or ``outcome``.

        A goal is superseded when a newer goal was submitted before this moment; a cancelled job
        that did not finish on its own is cancelled. ``outcome`` is what the job has so far
        (``None``: it never ran).
        """
        if job.is_goal and job.rid < self._latest_goal:
            return superseded(job, self._latest_goal, outcome)
        if job.cancelled_by is not None and (outcome is None or outcome.status == PlanStatus.PREEMPTED):
            return cancelled(job, job.cancelled_by, outcome)
        if outcome is None:  # nothing stops a job that was not cancelled: a bug, said as such
            return PlanOutcome(PlanStatus.UNKNOWN, f"request {job.rid} was answered without an outcome")
        return outcome

    def _answer(self, job: Job, outcome: PlanOutcome | None) -> None:
        """Settle ``job``'s outcome and call ``finish``, one job at a time; then mark it done."""
        try:
            with self._answer_lock:
                if job._answered:  # answered already (a shutdown gave up waiting for the worker)
                    return
                job._answered = True
                with self._cv:
                    job.outcome = self._settle(job, outcome)
                try:
                    self._finish_hook(job)
                except Exception as exc:  # noqa: BLE001 - the answer failed: answer the error instead
                    self._log_error(f"request {job.rid}: answering it failed: {exc!r}")
                    self._answer_error(job, exc)
        finally:
            job._done.set()

    def _answer_error(self, job: Job, exc: Exception) -> None:
        """Call ``finish`` once more, with an error outcome (a quiet one stays quiet: a superseded
        goal never publishes)."""
        old = job.outcome
        why = f"request {job.rid} failed: answering it raised {exc!r}"
        if old is not None and old.status in _QUIET:
            job.outcome = PlanOutcome(old.status, f"{old.message}; {why}")
        else:
            job.outcome = PlanOutcome(PlanStatus.UNKNOWN, why)
        try:
            self._finish_hook(job)
        except Exception as exc2:  # noqa: BLE001 - nothing more can be said to this caller
            self._log_error(f"request {job.rid}: answering its error failed too: {exc2!r}")

    # ------------------------------------------------------------------ worker
    def _next(self) -> Job | None:
        """The waiting job with the lowest number, taken off its queue (``_cv`` held)."""
        head = self._queue[0] if self._queue else None
        cands = [j for j in (self._goal_pending, head) if j is not None]
        if not cands:
            return None
        job = min(cands, key=lambda j: j.rid)
        if job is self._goal_pending:
            self._goal_pending = None
        else:
            self._queue.popleft()
        return job

    def _work(self) -> None:
        """The worker thread: :meth:`_serve`, supervised (see the module docstring)."""
        try:
            self._serve()
        except BaseException as exc:  # noqa: BLE001 - SystemExit and the like end the thread: say so
            self._worker_ended(exc)

    def _worker_ended(self, exc: BaseException) -> None:
        """The worker is ending on ``exc``: answer the running and waiting jobs, refuse later ones."""
        reason = f"the planning worker stopped: {exc!r}"
        with self._cv:
            if self._stopping:  # shutting down anyway: answer as shutdown does
                self._stopped = None
            else:
                self._stopped = reason
            cur, self._current = self._current, None
        self.ready.set()
        try:
            self._log_error(reason + ("" if self._stopped is None else
                                      "; every request is answered with this error from now on"))
        except Exception:  # noqa: BLE001
            pass
        if cur is not None and not cur.done:
            self._answer(cur, cur.outcome if self._stopped is None else self._stopped_outcome(cur))
        self._drain()
        if self._stopped is not None and self._on_stop is not None:
            try:
                self._on_stop(reason)
            except Exception as exc2:  # noqa: BLE001
                self._log_error(f"reporting that the worker stopped failed: {exc2!r}")

    def _stopped_outcome(self, job: Job) -> PlanOutcome:
        return PlanOutcome(PlanStatus.UNKNOWN, f"request {job.rid} failed: {self._stopped}")

    def _serve(self) -> None:
        if self._prologue is not None:
            try:
                self._prologue()
            except Exception as exc:  # noqa: BLE001 - the first request reports what is wrong
                self._log_error(f"the start-up step failed: {exc!r}")
        self.ready.set()
        while True:
            with self._cv:
                while not self._stopping and self._goal_pending is None and not self._queue:
                    self._cv.wait()
                if self._stopping:
                    break
                job = self._next()
                assert job is not None
                self._current = job
            self._run(job)
            with self._cv:
                self._current = None
        self._drain()

    def _run(self, job: Job) -> None:
        """Plan one job and answer it; an exception fails the job, never the worker."""
        job.ran = True  # taken by the worker: recorded, whichever stage fails
        try:
            if self._snapshot is not None:
                job.params = self._snapshot()
            if job.overrides:
                job.params = dataclasses.replace(job.params, **job.overrides)
            outcome = self._plan(job)
        except Exception as exc:  # noqa: BLE001 - a failing snapshot or planning step fails its request only
            self._log_error(f"request {job.rid}: the planning step raised {exc!r}")
            outcome = PlanOutcome(PlanStatus.UNKNOWN, f"request {job.rid} failed: the planning step raised {exc!r}")
        self._answer(job, outcome)

    def _drain(self) -> None:
        """Answer every waiting job: ``CANCELLED`` (shutting down), or ``UNKNOWN`` with the reason
        when the worker stopped."""
        with self._cv:
            left = [j for j in (self._goal_pending, *self._queue) if j is not None]
            self._goal_pending = None
            self._queue.clear()
            dead = self._stopped is not None and not self._stopping
            if not dead:
                for j in left:
                    j.cancelled_by = j.cancelled_by or SHUTDOWN
        for j in sorted(left, key=lambda j: j.rid):
            self._answer(j, self._stopped_outcome(j) if dead else None)
