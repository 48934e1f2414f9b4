"""Fast smoke tests of the core wiring (the detailed tests live beside them)."""

import subprocess
import sys

import numpy as np

import uavcore


def test_uavcore_never_imports_rclpy():
    code = ("import sys, uavcore, uavcore.optim, uavcore.suite, uavcore.plots, uavcore.cli; "
            "import uavcore.optim.registry as r; list(r.OPTIMIZERS); "
            "bad = sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('rclpy', 'rcl_interfaces', 'rosidl_runtime_py')); "
            "print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr


def test_minimize_rs_counts_budget_exactly():
    prob = uavcore.Problem(uavcore.load_instance(0), 5)
    res = uavcore.minimize(prob, "RS", budget=2500, seed=3, batch_size=1000)
    assert res.nfev == 2500
    assert res.history[-1, 0] == res.evals_at_best
    assert np.isclose(res.f, prob.cost(res.x))
