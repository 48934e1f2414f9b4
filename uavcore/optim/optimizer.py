"""The optimizer base class and the option checks.

An optimizer is a frozen, keyword-only dataclass of options whose :meth:`Optimizer.minimize`
builds the :class:`~uavcore.optim.evaluator.Evaluator` and the RNG, runs the algorithm's
``_run`` and returns the :class:`~uavcore.optim.result.OptimizeResult`.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from uavcore.errors import InvalidOptionError
from uavcore.optim.evaluator import BudgetExhausted, Evaluator, ProgressCallback
from uavcore.optim.problems import BoxProblem
from uavcore.optim.result import STOP_MESSAGES, OptimizeResult, Report, StopReason
from uavcore.rng import SeedLike, as_generator, seed_repr

__all__ = ["Optimizer", "check_option"]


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
            msg = (f"problem must provide lower, upper, dim and evaluate(X), got {type(problem).__name__}; a plain "
                   "function goes through uavcore.minimize(fun, optimizer, bounds=[(low, high), ...], budget=...) "
                   "or uavcore.optim.FunctionProblem(fun_of_batch, lower, upper)")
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
        describe = getattr(problem, "describe", None)
        extra = dict(describe(x)) if callable(describe) and ev.best_x is not None else {}
        judge = getattr(problem, "verdict", None)
        verdict = bool(judge(x)) if callable(judge) and ev.best_x is not None else None
        report = None
        if ev.reported_x is not None:  # the optimizer reports a value of its own (an option asked it to)
            rx = ev.reported_x
            report = Report(x=rx, f=ev.reported_f, history=ev.reported_history,
                            extra=dict(describe(rx)) if callable(describe) else {},
                            verdict=bool(judge(rx)) if callable(judge) else None)
        if ev.callback is not None and ev.best_x is not None:
            ev.callback(x, f, ev.nfev)
        return OptimizeResult(
            x=x, f=f, nfev=ev.nfev, evals_at_best=ev.evals_at_best, history=ev.history,
            stop_reason=reason, message=STOP_MESSAGES[reason], wall_time=ev.elapsed,
            kernel_time=ev.kernel_time, optimizer=self.name, options=self.options(),
            seed=seed_repr(seed), nit=int(nit or 0), budget=ev.budget,
            problem=str(getattr(problem, "name", "")), extra=extra, verdict=verdict, report=report,
            compile_time=ev.compile_time,
        )


def check_option(cond: bool, message: str) -> None:
    """Raise :class:`InvalidOptionError` with ``message`` unless ``cond``."""
    if not cond:
        raise InvalidOptionError(message)
