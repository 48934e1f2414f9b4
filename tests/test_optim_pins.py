"""Bit-for-bit pins of every registered optimizer's results.

Each registered optimizer runs with its default options on two suite instances x two DVs x
two seeds (and on a plain sphere, the Python evaluation path) at a small budget; the best
cost (exact float, as ``repr``), ``nfev``, ``evals_at_best`` and hashes of the best point and
of the convergence history must equal the values in ``tests/data/optim_pins.json``.

A refactoring of the optimizer internals must leave every pin unchanged. A deliberate change
of an algorithm's results regenerates the file with::

    .venv/bin/python tests/test_optim_pins.py --write

and says in its commit which optimizers changed and why.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from uavcore.model.problem import Problem
from uavcore.optim import OPTIMIZERS, minimize
from uavcore.optim.problems import sphere
from uavcore.suite import load_instance

PINS = Path(__file__).parent / "data" / "optim_pins.json"
INSTANCES = (0, 17)
WAYPOINTS = (3, 6)
SEEDS = (1, 2)
BUDGET = 1500


def _cases() -> list[tuple[str, int | None, int, int]]:
    """``(optimizer, instance or None for the sphere, DV, seed)``."""
    out = []
    for name in OPTIMIZERS:
        for inst in INSTANCES:
            for n in WAYPOINTS:
                for seed in SEEDS:
                    out.append((name, inst, n, seed))
        for seed in SEEDS:
            out.append((name, None, 6, seed))
    return out


def _key(name: str, inst: int | None, n: int, seed: int) -> str:
    where = "sphere6" if inst is None else f"inst{inst}@DV{n}"
    return f"{name}|{where}|seed{seed}"


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()[:16]


def _problem(inst: int | None, n: int) -> Any:
    if inst is None:
        return sphere(n, shift=0.3)
    return Problem(load_instance(inst), n)


def _pin(name: str, inst: int | None, n: int, seed: int) -> dict[str, Any]:
    res = minimize(_problem(inst, n), name, budget=BUDGET, seed=seed)
    return {"f": repr(float(res.f)), "nfev": int(res.nfev), "evals_at_best": int(res.evals_at_best),
            "nit": int(res.nit), "x": _digest(res.x), "history": _digest(res.history)}


def _load() -> dict[str, Any]:
    return json.loads(PINS.read_text())


@pytest.mark.parametrize("name", list(OPTIMIZERS))
def test_optimizer_results_match_pins(name: str) -> None:
    pins = _load()
    cases = [c for c in _cases() if c[0] == name]
    assert cases
    diffs = []
    for c in cases:
        key = _key(*c)
        assert key in pins, f"no pin for {key}; regenerate {PINS.name} (see the module docstring)"
        got = _pin(*c)
        if got != pins[key]:
            diffs.append(f"{key}: pinned {pins[key]}, got {got}")
    assert not diffs, "results changed:\n" + "\n".join(diffs)


def test_pins_cover_every_registered_optimizer() -> None:
    pinned = {k.split("|")[0] for k in _load()}
    assert pinned == set(OPTIMIZERS), f"pinned {sorted(pinned)} != registered {sorted(OPTIMIZERS)}"


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_optim_pins.py --write")
    table = {_key(*c): _pin(*c) for c in _cases()}
    PINS.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(table)} pins to {PINS}")
