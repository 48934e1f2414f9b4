"""Planner status codes and the one function that maps errors to them.

The codes follow Nav2's ``ComputePathToPose`` result (``NONE = 0``, ``UNKNOWN = 200``,
``INVALID_PLANNER = 201``, ``START_OUTSIDE_MAP = 203`` ... ``NO_VALID_PATH = 208``) so a
Nav2 user reads them at once; the codes from 220 on are this node's own. They are
published as the ``error_code`` / ``status`` KeyValues of ``~/cost``.

Every error raised on purpose by the adapter derives from :class:`PlannerError`, which
carries its :class:`PlanStatus`. :func:`status_of` maps any exception (adapter or
:mod:`uavcore`) to a status, with ``UNKNOWN`` as the fallback.
"""

from __future__ import annotations

import enum

from uavcore.errors import (
    BudgetError,
    InvalidInstanceError,
    InvalidOptionError,
    NoFeasiblePathError,
    PlanningCancelled,
    UnknownOptimizerError,
)

__all__ = [
    "NAV2_CODES",
    "FrameError",
    "GoalAltitudeError",
    "GoalOccupiedError",
    "GoalOutsideMapError",
    "InvalidConfigError",
    "InvalidMapError",
    "InvalidThreatsError",
    "NoValidPathError",
    "NotReadyError",
    "PlanCancelledError",
    "PlanPreemptedError",
    "PlanStatus",
    "PlannerError",
    "QueueFullError",
    "StartAltitudeError",
    "StartOccupiedError",
    "StartOutsideMapError",
    "TimeLimitError",
    "nav2_error",
    "status_of",
]


class PlanStatus(enum.IntEnum):
    """Outcome of one planning request (Nav2-compatible numbering where Nav2 has one)."""

    OK = 0
    UNKNOWN = 200
    INVALID_PLANNER = 201
    TF_ERROR = 202
    START_OUTSIDE_MAP = 203
    GOAL_OUTSIDE_MAP = 204
    START_OCCUPIED = 205
    GOAL_OCCUPIED = 206
    TIMEOUT = 207
    NO_VALID_PATH = 208
    INVALID_MAP = 220
    INVALID_THREATS = 221
    INVALID_CONFIG = 222
    GOAL_ALTITUDE_OUT_OF_BAND = 223
    START_ALTITUDE_OUT_OF_BAND = 224
    PREEMPTED = 230
    NOT_READY = 231
    CANCELLED = 232
    QUEUE_FULL = 233


class PlannerError(Exception):
    """Base class of the adapter's errors; ``status`` says which :class:`PlanStatus` it is."""

    status: PlanStatus = PlanStatus.UNKNOWN


class InvalidMapError(ValueError, PlannerError):
    """A heightmap message or file was rejected (encoding, size, non-finite, too many cells)."""

    status = PlanStatus.INVALID_MAP


class InvalidThreatsError(ValueError, PlannerError):
    """A threat MarkerArray was rejected (non-cylinder, degenerate or non-finite marker)."""

    status = PlanStatus.INVALID_THREATS


class InvalidConfigError(ValueError, PlannerError):
    """A parameter value or a params file was rejected."""

    status = PlanStatus.INVALID_CONFIG


class FrameError(ValueError, PlannerError):
    """A pose is stamped in a frame other than ``map`` (there is no tf2 on PyPI to transform it)."""

    status = PlanStatus.TF_ERROR


class StartOutsideMapError(ValueError, PlannerError):
    """The start lies outside the map (or below the terrain)."""

    status = PlanStatus.START_OUTSIDE_MAP


class GoalOutsideMapError(ValueError, PlannerError):
    """The goal lies outside the map (or below the terrain)."""

    status = PlanStatus.GOAL_OUTSIDE_MAP


class StartOccupiedError(ValueError, PlannerError):
    """The start lies inside a threat (radius + drone size)."""

    status = PlanStatus.START_OCCUPIED


class GoalOccupiedError(ValueError, PlannerError):
    """The goal lies inside a threat (radius + drone size)."""

    status = PlanStatus.GOAL_OCCUPIED


class NoValidPathError(PlannerError):
    """The optimizer finished but its best path still crosses a threat."""

    status = PlanStatus.NO_VALID_PATH


class PlanPreemptedError(PlannerError):
    """The request was superseded: a newer ``goal_pose`` arrived before its plan was published."""

    status = PlanStatus.PREEMPTED


class TimeLimitError(PlannerError):
    """``time_limit`` ran out before any path was found (no route seed, the optimizer did not start)."""

    status = PlanStatus.TIMEOUT


class PlanCancelledError(PlannerError):
    """The request was cancelled because the node shut down (SIGINT/SIGTERM) before it finished."""

    status = PlanStatus.CANCELLED


class QueueFullError(PlannerError):
    """A ``get_plan`` call found the bounded service queue full (it is answered at once, empty)."""

    status = PlanStatus.QUEUE_FULL


class GoalAltitudeError(ValueError, PlannerError):
    """The goal's altitude above the terrain lies outside the altitude band ``[altitude_min, altitude_max]``."""

    status = PlanStatus.GOAL_ALTITUDE_OUT_OF_BAND


class StartAltitudeError(ValueError, PlannerError):
    """The start's altitude above the terrain lies outside the altitude band ``[altitude_min, altitude_max]``."""

    status = PlanStatus.START_ALTITUDE_OUT_OF_BAND


class NotReadyError(PlannerError):
    """The node has no usable environment yet."""

    status = PlanStatus.NOT_READY


def status_of(exc: BaseException) -> PlanStatus:
    """The :class:`PlanStatus` for an exception raised while planning.

    Adapter errors carry their own status; :mod:`uavcore` errors map as
    ``UnknownOptimizerError -> INVALID_PLANNER``, ``BudgetError``/``InvalidOptionError ->
    INVALID_CONFIG``, ``InvalidInstanceError -> INVALID_MAP``, ``NoFeasiblePathError ->
    NO_VALID_PATH``, ``PlanningCancelled -> PREEMPTED``; anything else is ``UNKNOWN``.

    Args:
        exc: the exception.

    Returns:
        The status code.
    """
    if isinstance(exc, PlannerError):
        return exc.status
    table: tuple[tuple[type[BaseException], PlanStatus], ...] = (
        (UnknownOptimizerError, PlanStatus.INVALID_PLANNER),
        (BudgetError, PlanStatus.INVALID_CONFIG),
        (InvalidOptionError, PlanStatus.INVALID_CONFIG),
        (InvalidInstanceError, PlanStatus.INVALID_MAP),
        (NoFeasiblePathError, PlanStatus.NO_VALID_PATH),
        (PlanningCancelled, PlanStatus.PREEMPTED),
    )
    for cls, status in table:
        if isinstance(exc, cls):
            return status
    return PlanStatus.UNKNOWN


NAV2_CODES: dict[PlanStatus, int] = {
    PlanStatus.OK: 0,  # NONE
    PlanStatus.UNKNOWN: 200,
    PlanStatus.INVALID_PLANNER: 201,
    PlanStatus.TF_ERROR: 202,
    PlanStatus.START_OUTSIDE_MAP: 203,
    PlanStatus.GOAL_OUTSIDE_MAP: 204,
    PlanStatus.START_OCCUPIED: 205,
    PlanStatus.GOAL_OCCUPIED: 206,
    PlanStatus.TIMEOUT: 207,
    PlanStatus.NO_VALID_PATH: 208,
    # the node's own codes, onto the Nav2 code that says the same to a Nav2 caller
    PlanStatus.INVALID_MAP: 200,  # the scene, not the request: UNKNOWN
    PlanStatus.INVALID_THREATS: 200,
    PlanStatus.INVALID_CONFIG: 200,
    PlanStatus.GOAL_ALTITUDE_OUT_OF_BAND: 204,  # outside the flyable volume: GOAL_OUTSIDE_MAP
    PlanStatus.START_ALTITUDE_OUT_OF_BAND: 203,  # START_OUTSIDE_MAP
    PlanStatus.PREEMPTED: 200,
    PlanStatus.NOT_READY: 200,
    PlanStatus.CANCELLED: 200,
    PlanStatus.QUEUE_FULL: 200,
}
"""Every :class:`PlanStatus` as the ``error_code`` of Nav2's ``ComputePathToPose`` result (``NONE = 0``,
``UNKNOWN = 200`` ... ``NO_VALID_PATH = 208``): Nav2's own codes as they are, each of the node's codes
(220 on) onto the Nav2 code that fits, else ``UNKNOWN``. The node's own status is always in the
result's ``error_msg`` as well (:func:`nav2_error`)."""


def nav2_error(status: PlanStatus, message: str) -> tuple[int, str]:
    """``(error_code, error_msg)`` of a ``ComputePathToPose`` result for an outcome.

    ``error_code`` is :data:`NAV2_CODES` of ``status``; ``error_msg`` is empty for ``OK`` and
    otherwise ``"<STATUS> (<node code>): <message>"``, so the node's own status is never lost.
    """
    if status == PlanStatus.OK:
        return 0, ""
    return NAV2_CODES.get(status, 200), f"{status.name} ({int(status)}): {message}"
