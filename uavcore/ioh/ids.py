"""The one IOH numbering of the suite: which IOH function, instance and name a suite instance is.

Both ways into IOHanalyzer use it: ``uav-bench ioh`` (the :mod:`uavcore.ioh.bridge`, runs
through ``ioh``) and ``uav-bench ioh-export`` (:mod:`uavcore.ioh.export`, existing records).
It follows IOH's conventions, one function per problem class and the class's problems as that
function's instances:

* function ``5615 UAV56v1_T15``: the 15-threat instances (even suite indices);
* function ``5630 UAV56v1_T30``: the 30-threat instances (odd suite indices);
* IOH instance ``index // 2 + 1`` (1..28): the class's terrains in suite order;
* dimension ``3 * DV`` (the waypoint count is not part of the name).

Pure: no ``ioh`` import, so the export works without the package.
"""

from __future__ import annotations

from typing import NamedTuple

from uavcore.suite import parse_instance_ref

__all__ = ["IOH_FUNCTIONS", "IOHIds", "ioh_ids"]

IOH_FUNCTIONS = {15: (5615, "UAV56v1_T15"), 30: (5630, "UAV56v1_T30")}
"""Threat count -> (IOH function id, function name)."""


class IOHIds(NamedTuple):
    """Where a suite instance sits in IOH: ``function_id``, ``function_name``, ``instance`` (1..28)."""

    function_id: int
    function_name: str
    instance: int


def ioh_ids(instance: int | str) -> IOHIds:
    """The IOH function id, function name and instance of a suite instance (index or id).

    Raises:
        InvalidInstanceError: not a suite instance.
    """
    i = parse_instance_ref(instance)
    fid, name = IOH_FUNCTIONS[30 if i % 2 else 15]
    return IOHIds(fid, name, i // 2 + 1)
