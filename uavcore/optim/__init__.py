"""Optimizers: framework, registry and the algorithms."""

from uavcore.optim.ask_tell import AskTell, ask_tell
from uavcore.optim.evaluator import BudgetExhausted, Evaluator
from uavcore.optim.optimizer import Optimizer
from uavcore.optim.problems import BoxProblem, FunctionProblem
from uavcore.optim.registry import OPTIMIZERS, OptimizerInfo, make_optimizer, minimize, register
from uavcore.optim.result import STOP_MESSAGES, OptimizeResult, Report, StopReason

__all__ = [
    "OPTIMIZERS",
    "STOP_MESSAGES",
    "AskTell",
    "BoxProblem",
    "BudgetExhausted",
    "Evaluator",
    "FunctionProblem",
    "OptimizeResult",
    "Optimizer",
    "OptimizerInfo",
    "Report",
    "StopReason",
    "ask_tell",
    "make_optimizer",
    "minimize",
    "register",
]
