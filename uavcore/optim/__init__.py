"""Optimizers: framework, registry and the algorithms."""

from uavcore.optim.base import (
    STOP_MESSAGES,
    BoxProblem,
    BudgetExhausted,
    Evaluator,
    OptimizeResult,
    Optimizer,
    StopReason,
)
from uavcore.optim.problems import FunctionProblem
from uavcore.optim.registry import OPTIMIZERS, OptimizerInfo, make_optimizer, minimize, register

__all__ = [
    "BoxProblem", "BudgetExhausted", "Evaluator", "FunctionProblem", "OPTIMIZERS", "OptimizeResult",
    "Optimizer", "OptimizerInfo", "STOP_MESSAGES", "StopReason", "make_optimizer", "minimize", "register",
]
