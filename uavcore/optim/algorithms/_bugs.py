"""The ``faithful_bugs`` option: reproduce selected reference-code bugs on request.

An optimizer lists the bugs it can reproduce (name -> description). The option is
``False`` (true bounds / intended behaviour, the default), ``True`` (every listed bug, i.e.
the reference code as the study ran it) or a tuple of bug names.
"""

from __future__ import annotations

from collections.abc import Mapping

from uavcore.errors import InvalidOptionError

__all__ = ["check_bugs", "resolve_bugs"]


def check_bugs(value: object, known: Mapping[str, str], owner: str) -> None:
    """Raise :class:`InvalidOptionError` unless ``value`` is a bool or a tuple of known names."""
    if isinstance(value, bool):
        return
    if not isinstance(value, (tuple, list, frozenset, set)) or not all(isinstance(v, str) for v in value):
        msg = (f"{owner}: faithful_bugs must be True, False or a tuple of bug names "
               f"({', '.join(known)}), got {value!r}")
        raise InvalidOptionError(msg)
    unknown = sorted(set(value) - set(known))
    if unknown:
        msg = f"{owner}: unknown faithful_bugs name(s) {', '.join(unknown)}; valid: {', '.join(known)}"
        raise InvalidOptionError(msg)


def resolve_bugs(value: bool | tuple[str, ...], known: Mapping[str, str]) -> frozenset[str]:
    """The set of bug names switched on by ``value``."""
    if value is True:
        return frozenset(known)
    if value is False:
        return frozenset()
    return frozenset(value)
