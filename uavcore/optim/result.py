"""The result of one optimizer run and why it ended."""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["STOP_MESSAGES", "OptimizeResult", "Report", "StopReason"]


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
class Report:
    """What an optimizer reports as its result when that is not the evaluator's best.

    Some reference codes return a value of their own (EBOwithCMAR's ``bestold``, which only
    in-box points may update; APGSK-IMODE's population minimum at the end of its last whole
    iteration). An optimizer with such an option states it with :meth:`Evaluator.report`; the
    result keeps it here, beside the evaluator's best (:attr:`OptimizeResult.f`), which stays
    the true best of the run.

    Attributes:
        x: the reported point; f: the reported value (the cost the optimizer holds for ``x``).
        history: ``(k, 2)`` array of ``(nfev, reported f)`` at every change of the reported value.
        extra, verdict: the problem's ``describe(x)`` and ``verdict(x)`` of the reported point
            (computed after the run, not counted), as for the evaluator's best.
    """

    x: np.ndarray
    f: float
    history: np.ndarray
    extra: Mapping[str, Any] = field(default_factory=dict)
    verdict: bool | None = None

    @property
    def feasible(self) -> bool:
        """The problem's verdict on the reported point (``f < inf`` without one)."""
        if self.verdict is not None:
            return bool(self.verdict)
        return bool(self.f < math.inf)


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
        wall_time: seconds for the whole run; ``kernel_time``: seconds inside the cost;
            ``compile_time``: seconds of ``wall_time`` that Numba spent compiling (or loading
            compiled code from its cache: a process's first run of an optimizer), left out of
            ``kernel_time`` (:mod:`uavcore.optim.jit`); the run proper took ``wall_time - compile_time``.
        optimizer, options, seed: what ran; ``nit``: iterations (generations).
        budget: the evaluation budget; ``problem``: the problem's name.
        extra: what the problem says about ``x`` (its ``describe(x)`` as a dict, not to be
            changed; empty for problems without one, or when nothing was evaluated), computed
            after the run and not counted in ``nfev``. A :class:`uavcore.Problem` gives ``breakdown`` (the
            four unweighted cost terms), ``collisions``, ``j_pen`` and ``summary``.
        verdict: the problem's verdict on ``x`` (its ``verdict(x)``: no constraint violated),
            computed after the run and not counted; ``None`` for problems without one, or when
            nothing was evaluated. :attr:`feasible` reads it.
        report: what the optimizer itself reports when an option asks it to report a value
            other than the evaluator's best (:class:`Report`); ``None`` otherwise.
            :attr:`reported_f` and :attr:`reported_x` read it (``f`` and ``x`` without one).
            ``f``/``x`` are always the evaluator's best: what the node and ``uav-bench solve`` use.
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
    verdict: bool | None = None
    report: Report | None = None
    compile_time: float = 0.0

    @property
    def reported_f(self) -> float:
        """The value the optimizer reports: :attr:`Report.f` when it has a report, else :attr:`f`."""
        return self.f if self.report is None else self.report.f

    @property
    def reported_x(self) -> np.ndarray:
        """The point the optimizer reports: :attr:`Report.x` when it has a report, else :attr:`x`."""
        return self.x if self.report is None else self.report.x

    @property
    def feasible(self) -> bool:
        """True when ``f`` is finite and ``x`` violates no constraint: the problem's :attr:`verdict`
        (a :class:`uavcore.Problem`: no collision counted), else ``f < inf`` (problems without
        constraints). A cost that is not a finite number is never feasible, whatever the verdict."""
        if not math.isfinite(self.f):
            return False
        if self.verdict is not None:
            return bool(self.verdict)
        return True

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict: the fields, ``feasible`` and the entries of ``extra`` (arrays as lists)."""
        return {
            "x": self.x.tolist(), "f": self.f, "nfev": self.nfev, "evals_at_best": self.evals_at_best,
            "history": self.history.tolist(), "stop_reason": self.stop_reason.value, "message": self.message,
            "wall_time": self.wall_time, "kernel_time": self.kernel_time, "compile_time": self.compile_time,
            "optimizer": self.optimizer,
            "options": self.options, "seed": self.seed, "nit": self.nit, "budget": self.budget,
            "problem": self.problem, "feasible": self.feasible,
            **({} if self.report is None else {"reported_f": self.report.f, "reported_x": self.report.x.tolist(),
                                               "reported_feasible": self.report.feasible}),
            **{k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in self.extra.items()},
        }

    def __str__(self) -> str:
        lines = [
            f"{self.optimizer} on {self.problem or 'problem'}: f = {self.f:.6g} "
            f"({'feasible' if self.feasible else 'INFEASIBLE'})",
            f"  nfev = {self.nfev}/{self.budget}, best at {self.evals_at_best}, nit = {self.nit}, "
            f"stop: {self.message}",
            f"  wall {self.wall_time:.3f} s (cost kernel {self.kernel_time:.3f} s"
            + (f", Numba compilation {self.compile_time:.3f} s" if self.compile_time >= 0.0005 else "")
            + f"), seed = {self.seed}",
        ]
        if self.report is not None:
            lines.append(f"  reported by the optimizer: f = {self.report.f:.6g} "
                         f"({'feasible' if self.report.feasible else 'INFEASIBLE'}); the line above is the "
                         "evaluator's best")
        summary = self.extra.get("summary")
        if summary:
            lines.append(f"  {summary}")
        return "\n".join(lines)
