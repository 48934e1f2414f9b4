"""Compatibility imports of the optimizer framework.

The framework lives in :mod:`uavcore.optim.result` (:class:`OptimizeResult`,
:class:`StopReason`), :mod:`uavcore.optim.evaluator` (:class:`Evaluator`) and
:mod:`uavcore.optim.optimizer` (:class:`Optimizer`, :func:`check_option`); the problem
protocol in :mod:`uavcore.optim.problems`. New code imports from those modules or from
:mod:`uavcore.optim`.
"""

from uavcore.optim.evaluator import BudgetExhausted, Evaluator, ProgressCallback, check_start_points
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.result import STOP_MESSAGES, OptimizeResult, StopReason

__all__ = [
    "STOP_MESSAGES",
    "BoxProblem",
    "BudgetExhausted",
    "Evaluator",
    "OptimizeResult",
    "Optimizer",
    "ProgressCallback",
    "StopReason",
    "check_option",
    "check_start_points",
]
