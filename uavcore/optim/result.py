"""The result of one optimizer run and why it ended."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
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
