"""Exception and warning hierarchy of :mod:`uavcore`.

Every error raised on purpose by the library derives from :class:`UavcoreError`,
mixed with the matching built-in (``ValueError`` for bad input) so that callers can
catch either.
"""

from __future__ import annotations

__all__ = [
    "BudgetError",
    "InvalidInstanceError",
    "InvalidOptionError",
    "NoFeasiblePathError",
    "NonFiniteCostWarning",
    "PlanningCancelled",
    "UavcoreError",
    "UnknownOptimizerError",
]


class UavcoreError(Exception):
    """Base class of all errors raised by uavcore."""


class InvalidInstanceError(ValueError, UavcoreError):
    """An instance (terrain, threats, start/goal, constants) failed validation.

    The message names the offending field.
    """


class InvalidOptionError(ValueError, UavcoreError):
    """An option value or option name is not valid for the component it was given to."""


class UnknownOptimizerError(KeyError, UavcoreError):
    """An optimizer name is not in the registry; the message lists the valid names."""

    def __str__(self) -> str:  # KeyError quotes its argument; keep the message readable
        return str(self.args[0]) if self.args else ""


class BudgetError(ValueError, UavcoreError):
    """A budget (evaluations, time) is not positive or not an integer."""


class NoFeasiblePathError(UavcoreError):
    """The optimizer finished but the best path still crosses a threat."""


class PlanningCancelled(UavcoreError):
    """Planning was cancelled through ``should_stop``."""


class NonFiniteCostWarning(UserWarning):
    """A cost evaluated to NaN; it was replaced by +inf.

    Attributes:
        count: how many rows of the batch had a NaN cost (0 when not given).
    """

    def __init__(self, message: str, count: int = 0) -> None:
        super().__init__(message)
        self.count = int(count)
