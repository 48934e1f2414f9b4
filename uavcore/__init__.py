"""uavcore: the ROS-free core of uav-planner.

The UAV path-planning model of Shehadeh & Kůdela's benchmark (Phung & Ha's SPSO cost),
McClure terrains, the 56-instance suite, twelve global optimizers, sweeps, MCAP run
records and the study's statistics. Never imports ``rclpy``.
"""

from uavcore.model import FAITHFUL, TERM_NAMES, Instance, ModelOptions, Problem
from uavcore.optim import OPTIMIZERS, OptimizeResult, make_optimizer, minimize
from uavcore.suite import DEFAULT_INSTANCE, SUITE_VERSION, load_instance, load_suite

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_INSTANCE",
    "FAITHFUL",
    "OPTIMIZERS",
    "SUITE_VERSION",
    "TERM_NAMES",
    "Instance",
    "ModelOptions",
    "OptimizeResult",
    "Problem",
    "__version__",
    "load_instance",
    "load_suite",
    "make_optimizer",
    "minimize",
]
