"""uavcore: the ROS-free core of uav-planner.

The UAV path-planning model of Shehadeh & Kůdela's benchmark (Phung & Ha's SPSO cost),
McClure terrains, the 56-instance suite, twelve global optimizers, sweeps, MCAP run
records and the study's statistics. Never imports ``rclpy``.
"""

import os
import sys

# Intel SVML would let Numba vectorise libm calls (math.exp, math.sin, ...) with SVML's own
# implementations, whose last bits differ from libm's: results would depend on whether the
# icc_rt package is installed and on the CPU. Numba reads this once, when it is first imported.
os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")
if "numba" in sys.modules and sys.modules["numba"].config.USING_SVML:  # imported before uavcore
    import warnings

    warnings.warn("numba was imported before uavcore with Intel SVML enabled: compiled results may differ "
                  "from machine to machine (set NUMBA_DISABLE_INTEL_SVML=1, or import uavcore first)",
                  RuntimeWarning, stacklevel=2)

# Numba stamps a cached kernel with its own file only: a change to a function it calls from
# another module would leave the old machine code in use. Stamp uavcore's kernels with all of its
# sources (uavcore/_kernel_cache.py), before the first kernel is defined.
from uavcore import _kernel_cache

_kernel_cache.install()

from uavcore.model import FAITHFUL, TERM_NAMES, Instance, ModelOptions, Problem  # noqa: E402
from uavcore.optim import OPTIMIZERS, OptimizeResult, ask_tell, make_optimizer, minimize  # noqa: E402
from uavcore.suite import DEFAULT_INSTANCE, SUITE_VERSION, load_instance, load_suite  # noqa: E402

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
    "ask_tell",
    "load_instance",
    "load_suite",
    "make_optimizer",
    "minimize",
]
