"""The UAV path-planning model: instances, options, the batch cost."""

from uavcore.model.instance import Instance
from uavcore.model.options import FAITHFUL, ModelOptions
from uavcore.model.problem import TERM_NAMES, Problem

__all__ = ["FAITHFUL", "TERM_NAMES", "Instance", "ModelOptions", "Problem"]
