"""The optional CUDA batch cost: checked in Numba's CUDA simulator against the CPU kernel.

The simulator runs the same kernel source on the CPU (in Python), in a subprocess because
``NUMBA_ENABLE_CUDASIM`` must be set before ``numba.cuda`` is imported. On a machine with a
GPU, ``test_gpu_matches_cpu_on_device`` runs the compiled kernel too.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import uavcore
from uavcore.errors import InvalidOptionError
from uavcore.model import _cuda

SCRIPT = textwrap.dedent("""
    import math, warnings
    import numpy as np
    from uavcore.model.instance import Instance
    from uavcore.model.options import ModelOptions
    from uavcore.model.problem import Problem

    rng = np.random.default_rng(5)
    H = rng.normal(100, 50, (60, 70))
    inst = Instance(H=H, threats=[[30, 30, 80, 6], [45, 20, 0, 4], [10, 50, 0, 3]], start=[2, 2, 150],
                    goal=[68, 58, 150], threat_heights=[50.0, math.inf, 300.0])
    worst = 0.0
    for opts in (ModelOptions(), ModelOptions(terrain_clearance=True, finite_height_threats=True,
                                              j_pen=math.inf, turning_max=20.0)):
        cpu = Problem(inst, 4, opts)
        gpu = Problem(inst, 4, opts, device="cuda")
        X = cpu.random(7, rng)
        X[1, 0] = 0.0                 # start = first waypoint
        X[2, 4] = math.pi / 2         # vertical step
        X[3, 3:6] = [40.0, 0.0, 0.0]  # axis-aligned move
        X[4, 2] = np.nan              # non-finite row
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fc, fg = cpu.evaluate(X), gpu.evaluate(X)
        tc, tg = cpu.breakdown(X), gpu.breakdown(X)
        assert np.array_equal(np.isnan(tc), np.isnan(tg)) and np.array_equal(np.isinf(fc), np.isinf(fg))
        ok = np.isfinite(fc)
        worst = max(worst, float(np.max(np.abs(fc[ok] - fg[ok]) / np.abs(fc[ok]))))
        t_ok = np.isfinite(tc)
        worst = max(worst, float(np.max(np.abs(tc[t_ok] - tg[t_ok]) / np.maximum(np.abs(tc[t_ok]), 1e-300))))
        assert gpu.evaluate(np.zeros((0, cpu.dim))).shape == (0,)
    print("WORST", worst)
""")


def test_cuda_simulator_matches_cpu_kernel() -> None:
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stdout + out.stderr
    worst = float(out.stdout.split("WORST")[1])
    assert worst <= 1e-9


def test_device_argument_is_validated() -> None:
    inst = uavcore.load_instance(0)
    with pytest.raises(InvalidOptionError, match="device"):
        uavcore.Problem(inst, 5, device="tpu")
    if not _cuda.available():
        with pytest.raises(InvalidOptionError, match="CUDA"):
            uavcore.Problem(inst, 5, device="cuda")
    with pytest.raises(ValueError, match="64 waypoints"):
        _cuda.check_size(70, 3)


@pytest.mark.skipif(not _cuda.available(), reason="no CUDA GPU")
def test_gpu_matches_cpu_on_device() -> None:
    cpu = uavcore.Problem(uavcore.load_instance(1), 10)
    gpu = uavcore.Problem(uavcore.load_instance(1), 10, device="cuda")
    X = cpu.random(4096, np.random.default_rng(0))
    fc, fg = cpu.evaluate(X), gpu.evaluate(X)
    rel = np.abs(fc - fg) / fc
    # libdevice transcendentals may differ in the last bits: rare rounding flips at x.5 cells aside,
    # the totals agree closely
    assert np.median(rel) <= 1e-12 and np.mean(rel <= 1e-9) >= 0.999
