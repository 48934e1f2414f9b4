"""The result of one optimizer run and why it ended."""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["STOP_MESSAGES", "OptimizeResult", "StopReason"]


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


@dataclass(frozen=True)
class OptimizeResult:
    """The result of one optimizer run.

    Attributes:
        x: best decision vector found.
        f: its cost.
        nfev: evaluations used (``<= budget``).
        evals_at_best: evaluation count at which ``x`` was found.
        history: ``(k, 2)`` array of ``(nfev, best f)`` at every improvement.
        stop_reason: why the run ended; ``message`` says it in words.
        wall_time: seconds for the whole run; ``kernel_time``: seconds inside the cost.
        optimizer, options, seed: what ran; ``nit``: iterations (generations).
        budget: the evaluation budget; ``problem``: the problem's name.
        extra: what the problem says about ``x`` (its ``describe(x)`` as a dict, not to be
            changed; empty for problems without one, or when nothing was evaluated), computed
            after the run and not counted in ``nfev``. A :class:`uavcore.Problem` gives ``breakdown`` (the
            four unweighted cost terms), ``collisions``, ``j_pen`` and ``summary``.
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
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """True when ``f`` is finite and ``x`` violates no constraint: ``extra["collisions"] == 0``
        when the problem counts them (a :class:`uavcore.Problem`: no collision), else ``f < extra["j_pen"]``
        (``f < inf`` for problems that give neither)."""
        if not math.isfinite(self.f):  # a cost that is not a number is no verdict of feasibility
            return False
        count = self.extra.get("collisions")
        if count is not None:
            return int(count) == 0
        return bool(self.f < float(self.extra.get("j_pen", math.inf)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict: the fields, ``feasible`` and the entries of ``extra`` (arrays as lists)."""
        return {
            "x": self.x.tolist(), "f": self.f, "nfev": self.nfev, "evals_at_best": self.evals_at_best,
            "history": self.history.tolist(), "stop_reason": self.stop_reason.value, "message": self.message,
            "wall_time": self.wall_time, "kernel_time": self.kernel_time, "optimizer": self.optimizer,
            "options": self.options, "seed": self.seed, "nit": self.nit, "budget": self.budget,
            "problem": self.problem, "feasible": self.feasible,
            **{k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in self.extra.items()},
        }

    def __str__(self) -> str:
        lines = [
            f"{self.optimizer} on {self.problem or 'problem'}: f = {self.f:.6g} "
            f"({'feasible' if self.feasible else 'INFEASIBLE'})",
            f"  nfev = {self.nfev}/{self.budget}, best at {self.evals_at_best}, nit = {self.nit}, "
            f"stop: {self.message}",
            f"  wall {self.wall_time:.3f} s (cost kernel {self.kernel_time:.3f} s), seed = {self.seed}",
        ]
        summary = self.extra.get("summary")
        if summary:
            lines.append(f"  {summary}")
        return "\n".join(lines)
