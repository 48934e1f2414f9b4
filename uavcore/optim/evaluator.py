"""The evaluator: the one place where evaluations are counted.

It evaluates only the rows of a batch that fit in the remaining budget (the others get
``+inf``), so ``nfev`` never exceeds the budget; it tracks the best point, the convergence
history, the time spent inside the cost function (without Numba compilation:
:mod:`uavcore.optim.jit`), and the stop criteria (budget, wall time,
target, cooperative cancellation).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from uavcore.errors import BudgetError, InvalidOptionError
from uavcore.optim.jit import JIT
from uavcore.optim.problems import BoxProblem
from uavcore.optim.result import StopReason

__all__ = ["BudgetExhausted", "Evaluator", "ProgressCallback", "check_start_points"]

ProgressCallback = Callable[[np.ndarray, float, int], None]
"""``callback(best_x, best_f, nfev)``, called at a bounded rate during a run."""


class BudgetExhausted(Exception):
    """Raised by :meth:`Evaluator.scalar` when no budget is left (caught by ``minimize``)."""


def _check_budget(budget: Any) -> int:
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer, float)):
        msg = f"budget must be a positive integer number of evaluations, got {budget!r}"
        raise BudgetError(msg)
    if isinstance(budget, float) and (not math.isfinite(budget) or budget != int(budget)):
        msg = f"budget must be a positive integer number of evaluations, got {budget!r}"
        raise BudgetError(msg)
    if budget < 1:
        msg = f"budget must be >= 1 evaluation, got {budget}"
        raise BudgetError(msg)
    return int(budget)


def check_start_points(x0: Any, problem: BoxProblem) -> np.ndarray:
    """``x0`` as a ``(k, dim)`` float array of start points inside the problem's box.

    Accepts one point (``dim`` values) or ``k`` points (``k x dim``).

    Raises:
        InvalidOptionError: wrong shape, an empty set, non-finite values, or a point outside
            the box (the message names the first offending row, coordinate and bound).
    """
    try:
        X = np.array(x0, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        msg = f"x0 must be an array of numbers, got {type(x0).__name__}: {exc}"
        raise InvalidOptionError(msg) from None
    if X.ndim == 1:
        X = X[None, :]
    d = int(problem.dim)
    if X.ndim != 2 or X.shape[1] != d or X.shape[0] < 1:
        msg = f"x0 must have {d} values per point (shape ({d},) or (k, {d})), got shape {np.shape(x0)}"
        raise InvalidOptionError(msg)
    bad = ~np.isfinite(X)
    if bad.any():
        r, c = map(int, np.argwhere(bad)[0])
        msg = f"x0 row {r}, coordinate {c} is not finite ({float(X[r, c])})"
        raise InvalidOptionError(msg)
    lo = np.asarray(problem.lower, dtype=np.float64)
    hi = np.asarray(problem.upper, dtype=np.float64)
    for side, mask, bound in (("below the lower", X < lo, lo), ("above the upper", X > hi, hi)):
        if mask.any():
            r, c = map(int, np.argwhere(mask)[0])
            msg = f"x0 row {r}, coordinate {c} = {float(X[r, c])!r} is {side} bound {float(bound[c])!r}"
            raise InvalidOptionError(msg)
    return X


class Evaluator:
    """Counts, truncates and records every evaluation of one run.

    Args:
        problem: the problem (``evaluate(X) -> f``).
        budget: maximum number of evaluations (rows).
        time_limit: optional wall-time limit in seconds.
        target: optional target cost; reaching ``f <= target`` stops the run.
        should_stop: optional callable polled between batches (cooperative cancellation).
        callback: optional progress callback ``(best_x, best_f, nfev)``.
        callback_interval: minimum seconds between two callback calls.
        x0: optional start points (see :func:`check_start_points`); optimizers read them as
            ``x0`` (``None`` when not given).
    """

    def __init__(self, problem: BoxProblem, budget: int, *, time_limit: float | None = None,
                 target: float | None = None, should_stop: Callable[[], bool] | None = None,
                 callback: ProgressCallback | None = None, callback_interval: float = 0.2,
                 x0: Any = None) -> None:
        self.problem = problem
        self.budget = _check_budget(budget)
        self.x0: np.ndarray | None = None if x0 is None else check_start_points(x0, problem)
        if time_limit is not None and not (time_limit > 0):
            msg = f"time_limit must be positive seconds, got {time_limit!r}"
            raise BudgetError(msg)
        self.time_limit = time_limit
        self.target = target
        self.should_stop = should_stop
        self.callback = callback
        self.callback_interval = callback_interval
        self.nfev = 0
        self.best_f = math.inf
        self.best_x: np.ndarray | None = None
        self.evals_at_best = 0
        self.kernel_time = 0.0
        self._history: list[tuple[int, float]] = []
        self.reported_x: np.ndarray | None = None
        self.reported_f = math.inf
        self._reported_history: list[tuple[int, float]] = []
        self._t0 = time.perf_counter()
        self._jit0 = JIT.seconds
        self._last_cb = -math.inf
        self._stop: StopReason | None = None
        # the problem's optional fast path (SupportsEvaluateMin): a fresh array with NaN mapped
        # to +inf, and its minimum -- saves a copy and two reductions per batch
        fast = getattr(problem, "evaluate_min", None)
        self._evaluate_min: Callable[[np.ndarray], tuple[np.ndarray, float]] | None = (
            fast if callable(fast) else None)

    # ------------------------------------------------------------------ state
    @property
    def remaining(self) -> int:
        """Evaluations left."""
        return self.budget - self.nfev

    @property
    def elapsed(self) -> float:
        """Seconds since the evaluator was created."""
        return time.perf_counter() - self._t0

    @property
    def compile_time(self) -> float:
        """Seconds of :attr:`elapsed` that Numba spent compiling (or loading cached code) since the
        evaluator was created (:data:`uavcore.optim.jit.JIT`)."""
        return JIT.since(self._jit0)

    def add_kernel_time(self, t0: float, jit0: float) -> None:
        """Count the time since ``t0`` (``time.perf_counter()``) as time inside the cost, less the
        compilation since ``jit0`` (``JIT.seconds`` then): for loops that call the cost themselves
        (compiled drivers)."""
        self.kernel_time += time.perf_counter() - t0 - JIT.since(jit0)

    @property
    def history(self) -> np.ndarray:
        """``(k, 2)`` array of (nfev, best f) at every improvement."""
        return np.array(self._history, dtype=np.float64).reshape(-1, 2)

    @property
    def reported_history(self) -> np.ndarray:
        """``(k, 2)`` array of (nfev, reported f) at every change of the reported value."""
        return np.array(self._reported_history, dtype=np.float64).reshape(-1, 2)

    def report(self, x: np.ndarray, f: float) -> None:
        """State the value the optimizer reports as its result (``x`` and the cost it holds for
        it), when an option asks it to report something other than the evaluator's best (a
        reference code's own ``bestold``, its population minimum, ...). The last call is the
        run's :class:`~uavcore.optim.result.Report`; every change of the value enters
        :attr:`reported_history` at the current ``nfev``. Counts no evaluation."""
        f = float(f)
        if self.reported_x is None or f != self.reported_f or not np.array_equal(x, self.reported_x):
            if self.reported_x is None or f != self.reported_f:
                self._reported_history.append((self.nfev, f))
            self.reported_x = np.array(x, dtype=np.float64, copy=True)
            self.reported_f = f

    def stop_reason(self) -> StopReason | None:
        """The first stop criterion that holds now, or ``None`` to go on."""
        if self._stop is not None:
            return self._stop
        if self.nfev >= self.budget:
            self._stop = StopReason.BUDGET
        elif self.target is not None and self.best_f <= self.target:
            self._stop = StopReason.TARGET
        elif self.time_limit is not None and self.elapsed >= self.time_limit:
            self._stop = StopReason.TIME_LIMIT
        elif self.should_stop is not None and self.should_stop():
            self._stop = StopReason.CANCELLED
        return self._stop

    @property
    def done(self) -> bool:
        """True when the run must stop (budget, time, target or cancellation)."""
        return self.stop_reason() is not None

    def converged(self) -> None:
        """Let an algorithm record that its own termination criterion fired."""
        if self._stop is None:
            self._stop = StopReason.CONVERGED

    # ------------------------------------------------------------------ evaluation
    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Evaluate the rows of ``X`` that fit in the budget; the rest are ``+inf``.

        Nothing is evaluated once the run is done (all rows ``+inf``).
        """
        return self.evaluate_min(X)[0]

    def evaluate_min(self, X: np.ndarray) -> tuple[np.ndarray, float]:
        """:meth:`__call__` and the smallest of its values (``+inf`` when none was evaluated):
        what a nested problem (a stage of ``VD``) hands to its own evaluator."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1:
            X = X[None, :]
        pop = X.shape[0]
        if self.stop_reason() is not None:
            return np.full(pop, np.inf), math.inf
        m = min(pop, self.budget - self.nfev)  # > 0: the budget is not spent
        Xm = X[:m] if m < pop else X
        t = time.perf_counter()
        j = JIT.seconds  # a first call compiles: that is not time inside the cost
        if self._evaluate_min is not None:
            fm, fmin = self._evaluate_min(Xm)  # a fresh array, NaN already +inf, and its minimum
            self.kernel_time += time.perf_counter() - t - (JIT.seconds - j)
        else:
            fm = np.array(self.problem.evaluate(Xm), dtype=np.float64)  # own copy: callers update it in place
            self.kernel_time += time.perf_counter() - t - (JIT.seconds - j)
            fmin = float(fm.min()) if fm.size else math.inf
            if math.isnan(fmin):  # NaN (only) is mapped to +inf; one reduction checks both
                fm = np.where(np.isnan(fm), np.inf, fm)
                fmin = float(fm.min())
        if fm.shape != (m,):
            msg = f"problem.evaluate returned shape {fm.shape}, expected ({m},)"
            raise RuntimeError(msg)
        self._account(Xm, fm, fmin)
        if m == pop:
            return fm, fmin
        f = np.full(pop, np.inf)
        f[:m] = fm
        return f, fmin

    def tell_external(self, X: np.ndarray, f: np.ndarray) -> None:
        """Account for evaluations made outside :meth:`__call__` (e.g. inside a Numba loop
        calling the problem's kernel). Raises if they exceed the budget."""
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        f = np.atleast_1d(np.asarray(f, dtype=np.float64))
        if len(f) > self.remaining:
            msg = f"{len(f)} external evaluations exceed the remaining budget {self.remaining}"
            raise RuntimeError(msg)
        self._account(X, f, float(f.min()) if len(f) else math.inf)

    def scalar(self, x: np.ndarray) -> float:
        """One evaluation, for scalar local searches (scipy); raises :class:`BudgetExhausted`
        when the budget (or another stop criterion) forbids it."""
        if self.done:
            raise BudgetExhausted
        return float(self(np.asarray(x, dtype=np.float64)[None, :])[0])

    def _account(self, X: np.ndarray, f: np.ndarray, fmin: float) -> None:
        n0 = self.nfev
        self.nfev += len(f)
        if fmin < self.best_f:
            # every new record inside the batch goes into the history, at its own row
            prev = np.concatenate(([self.best_f], np.minimum.accumulate(f)[:-1]))
            rec = np.flatnonzero(f < np.minimum(prev, self.best_f))
            for i in rec:
                self._history.append((n0 + int(i) + 1, float(f[i])))
            i = int(rec[-1])
            self.best_f = float(f[i])
            self.best_x = X[i].copy()
            self.evals_at_best = n0 + i + 1
        elif self.best_x is None and len(f):
            # every cost so far is +inf: they all tie, and the best point is the first one
            # evaluated (a real point of the box, never NaN); no record enters the history
            self.best_x = X[0].copy()
            self.evals_at_best = n0 + 1
        if self.callback is not None:
            now = time.perf_counter()
            if now - self._last_cb >= self.callback_interval and self.best_x is not None:
                self._last_cb = now
                self.callback(self.best_x, self.best_f, self.nfev)
