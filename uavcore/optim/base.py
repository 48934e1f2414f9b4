"""The optimizer framework shared by all twelve optimizers.

* :class:`OptimizeResult` - the one result type;
* :class:`Evaluator` - the one place where evaluations are counted: it evaluates only
  the rows of a batch that fit in the remaining budget (the others get ``+inf``), so
  ``nfev`` never exceeds the budget; it tracks the best point, the convergence history,
  the time spent inside the cost function, and the stop criteria (budget, wall time,
  target, cooperative cancellation);
* :class:`Optimizer` - the base class: a frozen, keyword-only dataclass of options whose
  :meth:`Optimizer.minimize` builds the evaluator and the RNG, runs the algorithm's
  ``_run`` and returns the result.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
import types
import typing
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from uavcore.errors import BudgetError, InvalidOptionError
from uavcore.rng import SeedLike, as_generator, seed_repr

__all__ = [
    "BoxProblem",
    "StopReason",
    "STOP_MESSAGES",
    "OptimizeResult",
    "Evaluator",
    "BudgetExhausted",
    "Optimizer",
    "ProgressCallback",
    "check_option",
]


@runtime_checkable
class BoxProblem(Protocol):
    """What an optimizer sees: box bounds and a batch objective ``f(X[pop, dim]) -> [pop]``."""

    lower: np.ndarray
    upper: np.ndarray
    dim: int

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Objective values of the rows of X."""
        ...


class StopReason(str, enum.Enum):
    """Why a run ended."""

    BUDGET = "budget"
    TIME_LIMIT = "time_limit"
    TARGET = "target"
    CANCELLED = "cancelled"
    CONVERGED = "converged"


STOP_MESSAGES: dict[StopReason, str] = {
    StopReason.BUDGET: "evaluation budget exhausted",
    StopReason.TIME_LIMIT: "wall-time limit reached",
    StopReason.TARGET: "target value reached",
    StopReason.CANCELLED: "cancelled by should_stop()",
    StopReason.CONVERGED: "the algorithm's own termination criterion fired",
}

ProgressCallback = Callable[[np.ndarray, float, int], None]
"""``callback(best_x, best_f, nfev)``, called at a bounded rate during a run."""


class BudgetExhausted(Exception):  # noqa: N818 - control flow, not an error
    """Raised by :meth:`Evaluator.scalar` when no budget is left (caught by ``minimize``)."""


@dataclass(frozen=True)
class OptimizeResult:
    """The result of one optimizer run.

    Attributes:
        x: best decision vector found.
        f: its cost.
        breakdown: the four unweighted cost terms of ``x`` (``None`` for non-UAV problems);
            computed after the run and not counted in ``nfev``.
        nfev: evaluations used (``<= budget``).
        evals_at_best: evaluation count at which ``x`` was found.
        history: ``(k, 2)`` array of ``(nfev, best f)`` at every improvement.
        stop_reason: why the run ended; ``message`` says it in words.
        wall_time: seconds for the whole run; ``kernel_time``: seconds inside the cost.
        optimizer, options, seed: what ran; ``nit``: iterations (generations).
        budget: the evaluation budget; ``problem``: the problem's name.
    """

    x: np.ndarray
    f: float
    nfev: int
    evals_at_best: int
    history: np.ndarray
    stop_reason: StopReason
    message: str
    wall_time: float
    kernel_time: float
    optimizer: str
    options: dict[str, Any]
    seed: int | str | None
    nit: int
    budget: int
    problem: str = ""
    breakdown: np.ndarray | None = None
    j_pen: float = math.inf
    collisions: int | None = None

    @property
    def feasible(self) -> bool:
        """True when the best path has no collision (``collisions == 0``, counted by the problem).

        Problems without a collision count (not UAV problems) fall back to ``f < j_pen``.
        """
        if self.collisions is not None:
            return self.collisions == 0
        return bool(self.f < self.j_pen)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        return {
            "x": self.x.tolist(), "f": self.f, "nfev": self.nfev, "evals_at_best": self.evals_at_best,
            "history": self.history.tolist(), "stop_reason": self.stop_reason.value, "message": self.message,
            "wall_time": self.wall_time, "kernel_time": self.kernel_time, "optimizer": self.optimizer,
            "options": self.options, "seed": self.seed, "nit": self.nit, "budget": self.budget,
            "problem": self.problem, "feasible": self.feasible, "collisions": self.collisions,
            "breakdown": None if self.breakdown is None else self.breakdown.tolist(),
        }

    def __str__(self) -> str:
        lines = [
            f"{self.optimizer} on {self.problem or 'problem'}: f = {self.f:.6g} "
            f"({'feasible' if self.feasible else 'INFEASIBLE'})",
            f"  nfev = {self.nfev}/{self.budget}, best at {self.evals_at_best}, nit = {self.nit}, "
            f"stop: {self.message}",
            f"  wall {self.wall_time:.3f} s (cost kernel {self.kernel_time:.3f} s), seed = {self.seed}",
        ]
        if self.breakdown is not None:
            b = self.breakdown
            lines.append(f"  F1 length = {b[0]:.4f}, F2 threat = {b[1]:.4f}, F3 altitude = {b[2]:.4f}, "
                         f"F4 smoothness = {b[3]:.4f}")
        return "\n".join(lines)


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
        self._t0 = time.perf_counter()
        self._last_cb = -math.inf
        self._stop: StopReason | None = None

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
    def history(self) -> np.ndarray:
        """``(k, 2)`` array of (nfev, best f) at every improvement."""
        return np.array(self._history, dtype=np.float64).reshape(-1, 2)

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
        X = np.asarray(X, dtype=np.float64)
        if X.ndim == 1:
            X = X[None, :]
        pop = X.shape[0]
        if self.done:
            return np.full(pop, np.inf)
        m = min(pop, self.remaining)
        if m <= 0:
            return np.full(pop, np.inf)
        Xm = X[:m] if m < pop else X
        t = time.perf_counter()
        fm = np.array(self.problem.evaluate(Xm), dtype=np.float64)  # own copy: callers update it in place
        self.kernel_time += time.perf_counter() - t
        if fm.shape != (m,):
            msg = f"problem.evaluate returned shape {fm.shape}, expected ({m},)"
            raise RuntimeError(msg)
        fmin = float(fm.min()) if m else math.inf
        if math.isnan(fmin):  # NaN (only) is mapped to +inf; one reduction checks both
            fm = np.where(np.isnan(fm), np.inf, fm)
            fmin = float(fm.min())
        self._account(Xm, fm, fmin)
        if m == pop:
            return fm
        f = np.full(pop, np.inf)
        f[:m] = fm
        return f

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
        if self.callback is not None:
            now = time.perf_counter()
            if now - self._last_cb >= self.callback_interval and self.best_x is not None:
                self._last_cb = now
                self.callback(self.best_x, self.best_f, self.nfev)


def _allowed_types(hint: Any) -> tuple[type, ...] | None:
    """The simple types an annotation allows, or ``None`` when it is not a simple one."""
    simple = (bool, int, float, str, type(None))
    if hint in simple:
        return (hint,)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if all(a in simple for a in args):
            return tuple(args)
    return None


def _is_instance(value: Any, t: type) -> bool:
    if t is bool:
        return isinstance(value, (bool, np.bool_))
    if t is int:
        return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if t is float:
        return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if t is type(None):
        return value is None
    return isinstance(value, t)


def _jsonable(v: Any) -> Any:
    if isinstance(v, enum.Enum):
        return v.value
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, (tuple, list)):
        return [_jsonable(u) for u in v]
    return v


@dataclass(frozen=True, kw_only=True)
class Optimizer(ABC):
    """Base class of all optimizers: a frozen dataclass of options plus ``_run``.

    Subclasses declare their options as dataclass fields (validated in ``_validate``) and
    implement ``_run(problem, ev, rng) -> nit``, looping ``while not ev.done`` and
    evaluating only through ``ev``. Registered with :func:`uavcore.optim.registry.register`.
    """

    name: ClassVar[str] = "?"
    warm_start: ClassVar[str] = "evaluated"
    """How start points ``x0`` are used: ``"population"`` (they replace the first rows of the
    initial population), ``"restart"`` (the first local runs start from them) or
    ``"evaluated"`` (evaluated first, so the result is never worse than they are, but the
    method itself does not start from them — e.g. a deterministic partition)."""

    def __post_init__(self) -> None:
        self._check_types()
        self._validate()

    def _check_types(self) -> None:
        """Reject option values whose type does not match the field's annotation
        (``int``, ``float``, ``bool``, ``str`` and their ``| None`` forms), naming the option."""
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            if not f.init or f.name not in hints:
                continue
            value = getattr(self, f.name)
            allowed = _allowed_types(hints[f.name])
            if allowed is None:
                continue
            ok = any(_is_instance(value, t) for t in allowed)
            if not ok:
                names = " or ".join("None" if t is type(None) else t.__name__ for t in allowed)
                msg = (f"{self.name}: option {f.name} must be {names}, got {value!r}; "
                       f"valid options: {', '.join(self.option_names())}")
                raise InvalidOptionError(msg)

    def _validate(self) -> None:  # noqa: B027 - optional hook
        """Raise :class:`InvalidOptionError` for bad option values (override)."""

    @classmethod
    def option_names(cls) -> list[str]:
        """The names of the options this optimizer accepts."""
        return [f.name for f in dataclasses.fields(cls) if f.init]

    def options(self) -> dict[str, Any]:
        """The option values (JSON-friendly)."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in dataclasses.fields(self) if f.init}

    @abstractmethod
    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        """Run until ``ev.done``; return the number of iterations."""

    def minimize(self, problem: BoxProblem, budget: int, seed: SeedLike = None, *,
                 time_limit: float | None = None, target: float | None = None,
                 should_stop: Callable[[], bool] | None = None,
                 callback: ProgressCallback | None = None, callback_interval: float = 0.2,
                 x0: Any = None) -> OptimizeResult:
        """Minimise ``problem`` within ``budget`` evaluations.

        Args:
            problem: a :class:`uavcore.Problem` or any :class:`BoxProblem`.
            budget: evaluations (exact upper bound on ``nfev``).
            seed: int or ``SeedSequence`` (same seed => same result).
            time_limit: optional wall-time limit (seconds).
            target: optional target cost.
            should_stop: optional cancellation check polled between batches.
            callback: optional progress callback ``(best_x, best_f, nfev)``.
            callback_interval: minimum seconds between callbacks.
            x0: optional warm start, one point or ``(k, dim)`` points inside the box (e.g. an
                earlier result's ``x``); how it is used depends on :attr:`warm_start`. Its
                evaluations count in the budget.
        """
        if not isinstance(problem, BoxProblem):
            msg = "problem must provide lower, upper, dim and evaluate(X)"
            raise TypeError(msg)
        rng = as_generator(seed)
        ev = Evaluator(problem, budget, time_limit=time_limit, target=target, should_stop=should_stop,
                       callback=callback, callback_interval=callback_interval, x0=x0)
        try:
            if ev.x0 is not None and self.warm_start == "evaluated":
                ev(ev.x0)
            nit = self._run(problem, ev, rng)
        except BudgetExhausted:
            nit = -1
        reason = ev.stop_reason() or StopReason.CONVERGED
        if ev.best_x is None:  # cancelled before the first evaluation
            x = np.full(problem.dim, np.nan)
            f = math.inf
        else:
            x, f = ev.best_x, ev.best_f
        bd = None
        if hasattr(problem, "breakdown") and ev.best_x is not None:
            bd = np.asarray(problem.breakdown(x[None, :]))[0]
        if ev.callback is not None and ev.best_x is not None:
            ev.callback(x, f, ev.nfev)
        return OptimizeResult(
            x=x, f=f, nfev=ev.nfev, evals_at_best=ev.evals_at_best, history=ev.history,
            stop_reason=reason, message=STOP_MESSAGES[reason], wall_time=ev.elapsed,
            kernel_time=ev.kernel_time, optimizer=self.name, options=self.options(),
            seed=seed_repr(seed), nit=int(nit or 0), budget=ev.budget,
            problem=str(getattr(problem, "name", "")), breakdown=bd,
            j_pen=float(getattr(problem, "j_pen", math.inf)),
            collisions=(int(np.asarray(problem.collisions(x[None, :]))[0])
                        if hasattr(problem, "collisions") and ev.best_x is not None else None),
        )


def check_option(cond: bool, message: str) -> None:
    """Raise :class:`InvalidOptionError` with ``message`` unless ``cond``."""
    if not cond:
        raise InvalidOptionError(message)
