"""Ask/tell: any registered optimizer driven batch by batch by its caller (as pycma, nevergrad).

    >>> import numpy as np
    >>> from uavcore.optim import ask_tell
    >>> opt = ask_tell("DE", [(-5, 5)] * 3, budget=1000, seed=1)
    >>> while not opt.done:
    ...     X = opt.ask()                               # the next batch, X[k, dim]
    ...     opt.tell(X, np.sum((X - 1.0) ** 2, axis=1))  # its values, f[k]
    >>> opt.result.nfev
    1000

**How: the algorithm is not rewritten.** Its ``_run`` runs unchanged, through the one counting
:class:`~uavcore.optim.evaluator.Evaluator`, on a helper thread; the problem it sees is a
:class:`_Handoff` whose ``evaluate(X)`` hands the batch to the caller and waits for the values.
Only one side runs at a time (a coroutine over batches), so the run is the very run that
:func:`uavcore.optim.minimize` makes on a :class:`~uavcore.optim.problems.FunctionProblem` of
the same function, bounds, budget and seed: the same batches, the same result, bit for bit. The
evaluator truncates each batch to the budget before it is asked, so ``nfev <= budget`` exactly,
and every told value is counted. No Numba code is involved here: the kernels the algorithms call
stay where they are.

Every registered optimizer can be driven so (all of them evaluate through the evaluator when the
problem has no compiled objective, as here); the tests check DE, LSHADE, EA4eig, and more,
against ``minimize``.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from uavcore.optim.evaluator import BudgetExhausted
from uavcore.optim.optimizer import Optimizer
from uavcore.optim.problems import box_bounds
from uavcore.optim.registry import make_optimizer
from uavcore.optim.result import OptimizeResult
from uavcore.rng import SeedLike

__all__ = ["AskTell", "ask_tell"]


class _Handoff:
    """The box problem the algorithm sees: ``evaluate(X)`` asks the caller for ``f(X)``."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray, name: str, owner: AskTell) -> None:
        self.lower = lower
        self.upper = upper
        self.dim = int(lower.size)
        self.name = name
        self._owner = owner

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Hand the batch to the caller and wait for its values (the algorithm's thread only)."""
        return self._owner._exchange(np.array(X, dtype=np.float64, copy=True))


class AskTell:
    """A registered optimizer run by its caller: :meth:`ask` a batch, :meth:`tell` its values.

    Args:
        optimizer: a registry name (``"DE"``, ``"LSHADE"``, ``"EA4eig"``, ...) or an instance.
        bounds: the box, scipy-style: ``[(low, high), ...]`` or a ``scipy.optimize.Bounds``.
        budget: evaluations (an exact upper bound on the rows told in all).
        seed: the seed (same seed, same batches).
        x0: optional warm start inside the box (as for ``minimize``).
        time_limit, target: stop criteria as for ``minimize`` (the wall time includes the
            caller's own evaluation time).
        name: the problem's name in the result.
        **options: the optimizer's options (``pop_size=50``).

    The first batch is prepared at construction, so a bad option, budget or ``x0`` is an error
    here. :attr:`done` turns True when the run is over (budget, target, time, the algorithm's
    own convergence, or :meth:`stop`); :attr:`result` then holds the
    :class:`~uavcore.optim.result.OptimizeResult`, equal to ``minimize``'s for the same inputs.
    """

    def __init__(self, optimizer: str | Optimizer, bounds: Any, budget: int, seed: SeedLike = None, *,
                 x0: Any = None, time_limit: float | None = None, target: float | None = None,
                 name: str = "function", **options: Any) -> None:
        lower, upper = box_bounds(bounds)
        self.optimizer: Optimizer = make_optimizer(optimizer, **options)
        self._problem = _Handoff(lower, upper, name, self)
        self._cv = threading.Condition()
        self._turn = "algorithm"  # who runs now: "algorithm" or "caller"
        self._batch: np.ndarray | None = None  # the batch waiting for its values
        self._asked = False
        self._values: np.ndarray | None = None
        self._stopping = False
        self._result: OptimizeResult | None = None
        self._error: BaseException | None = None
        self.nfev = 0
        """Evaluations told so far."""
        self._thread = threading.Thread(target=self._drive, args=(budget, seed, x0, time_limit, target),
                                        name=f"ask_tell-{self.optimizer.name}", daemon=True)
        self._thread.start()
        self._wait_turn()

    # ------------------------------------------------------------------ the algorithm's side
    def _drive(self, budget: int, seed: SeedLike, x0: Any, time_limit: float | None, target: float | None) -> None:
        try:
            self._result = self.optimizer.minimize(self._problem, budget, seed, time_limit=time_limit,
                                                   target=target, should_stop=lambda: self._stopping, x0=x0)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller, raised there
            self._error = exc
        finally:
            with self._cv:
                self._batch = None
                self._turn = "caller"
                self._cv.notify_all()

    def _exchange(self, X: np.ndarray) -> np.ndarray:
        if threading.current_thread() is not self._thread:
            msg = "ask/tell: the algorithm evaluated from another thread; it cannot be driven by ask/tell"
            raise RuntimeError(msg)
        with self._cv:
            self._batch, self._asked, self._values = X, False, None
            self._turn = "caller"
            self._cv.notify_all()
            self._cv.wait_for(lambda: self._turn == "algorithm")
            if self._stopping:
                # not counted: the evaluator accounts a batch only when its values come back; the
                # run then ends as cancelled (BudgetExhausted is what minimize ends a run on)
                raise BudgetExhausted
            values = self._values
        assert values is not None
        return values

    # ------------------------------------------------------------------ the caller's side
    def _wait_turn(self) -> None:
        with self._cv:
            self._cv.wait_for(lambda: self._turn == "caller")
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    @property
    def done(self) -> bool:
        """True when the run is over (nothing more to ask); :attr:`result` is then set."""
        return self._batch is None

    def ask(self) -> np.ndarray:
        """The next batch ``X[k, dim]`` to evaluate (a copy; ``k`` may be smaller than the
        population at the end of the budget).

        Raises:
            RuntimeError: the run is over, or the last batch was not told yet.
        """
        if self._batch is None:
            msg = f"ask(): the run is over ({self.result.message}); read .result"
            raise RuntimeError(msg)
        if self._asked:
            msg = "ask(): the last batch asked has not been told yet: tell(X, f) first"
            raise RuntimeError(msg)
        self._asked = True
        return self._batch.copy()

    def tell(self, X: np.ndarray, f: Any) -> None:
        """The values ``f[k]`` of the batch ``X`` that :meth:`ask` returned; runs the algorithm on
        to its next batch (or to its end).

        Raises:
            RuntimeError: nothing was asked.
            ValueError: ``X`` is not the batch asked, or ``f`` does not hold one number per row.
        """
        if self._batch is None or not self._asked:
            msg = "tell(): nothing was asked: call ask() first"
            raise RuntimeError(msg)
        if not np.array_equal(np.asarray(X, dtype=np.float64), self._batch):
            msg = "tell(): X is not the batch the last ask() returned (tell the values of that batch, in its order)"
            raise ValueError(msg)
        values = np.array(f, dtype=np.float64).reshape(-1)
        if values.shape != (len(self._batch),):
            msg = f"tell(): f must hold one value per row of X ({len(self._batch)}), got shape {np.shape(f)}"
            raise ValueError(msg)
        with self._cv:
            self._values = values
            self.nfev += len(values)
            self._turn = "algorithm"
            self._cv.notify_all()
        self._wait_turn()

    def stop(self) -> OptimizeResult:
        """End the run now (a batch asked and not told is not counted) and return its result
        (``stop_reason`` ``cancelled`` unless it was over already)."""
        if self._batch is not None:
            with self._cv:
                self._stopping = True
                self._turn = "algorithm"
                self._cv.notify_all()
            self._wait_turn()
        return self.result

    @property
    def result(self) -> OptimizeResult:
        """The run's result, once :attr:`done`.

        Raises:
            RuntimeError: the run is not over (tell until :attr:`done`, or :meth:`stop` it).
        """
        if self._result is None:
            msg = "result: the run is not over; tell() until .done, or stop() it"
            raise RuntimeError(msg)
        return self._result

    def close(self) -> None:
        """Stop the run if it is not over (frees its thread: a run left unfinished keeps it waiting,
        so close it, or use the object as a context manager); idempotent."""
        if self._batch is not None:
            self.stop()

    def __enter__(self) -> AskTell:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def ask_tell(optimizer: str | Optimizer, bounds: Any, budget: int, seed: SeedLike = None, **kwargs: Any) -> AskTell:
    """An :class:`AskTell` run of ``optimizer`` on the box ``bounds`` (see there for the
    arguments): ``opt = ask_tell("DE", bounds, budget, seed)``, then ``X = opt.ask()``,
    ``opt.tell(X, f)`` until ``opt.done``, and ``opt.result``."""
    return AskTell(optimizer, bounds, budget, seed, **kwargs)
