"""The study's protocol: its decision-space sizes (DVs), its base budgets and the budget rule.

Every run of the study gets ``3 * DV * B`` evaluations: ``3 * DV`` is the dimension of the
decision vector (``DV`` waypoints of three spherical coordinates each) and ``B`` the base budget
(1e3, 1e4, 1e5). :func:`study_budget` is that rule, :func:`base_budget_from` its inverse; nothing
else in uavcore writes ``3 * DV * B``.
"""

from __future__ import annotations

__all__ = ["STUDY_BASE_BUDGETS", "STUDY_DIMS", "base_budget_from", "study_budget"]

STUDY_DIMS = (5, 10, 15, 20)
"""The study's DVs (free waypoints per path)."""

STUDY_BASE_BUDGETS = (1000, 10000, 100000)
"""The study's base budgets B."""


def study_budget(dv: int, base_budget: int) -> int:
    """Evaluations of a run at DV ``dv`` and base budget ``B``: ``3 * DV * B``.

    Example:
        >>> study_budget(5, 1000)
        15000
    """
    return 3 * int(dv) * int(base_budget)


def base_budget_from(dv: int, budget: int) -> int | None:
    """The B whose :func:`study_budget` at DV ``dv`` is ``budget``, or ``None`` when ``budget`` is
    not a multiple of ``3 * DV`` (a run outside the protocol, e.g. a node request with its own budget).

    Example:
        >>> base_budget_from(5, 15000), base_budget_from(5, 15001)
        (1000, None)
    """
    q, r = divmod(int(budget), 3 * int(dv))
    return int(q) if r == 0 else None
