"""Bit-for-bit pins of every registered optimizer's results.

Each registered optimizer runs with its default options on two suite instances x two DVs x
two seeds (and on a plain sphere, the Python evaluation path) at a small budget; the best
cost (exact float, as ``repr``), ``nfev``, ``evals_at_best`` and hashes of the best point and
of the convergence history must equal the values in ``tests/data/optim_pins.json``.

A refactoring of the optimizer internals must leave every pin unchanged. A deliberate change
of an algorithm's results bumps the optimizer's ``revision`` in its ``register(...)`` call (run
records carry it, so results of the old code are never pooled with the new), regenerates the
file with::

    .venv/bin/python tests/test_optim_pins.py --write

and says in its commit which optimizers changed and why. The file also holds the revision of
every optimizer it was made with; ``--write`` refuses changed pins of an optimizer whose
revision did not go up.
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
    return json.loads(PINS.read_text())["pins"]


def _revisions() -> dict[str, int]:
    return {n: int(OPTIMIZERS[n].revision) for n in OPTIMIZERS}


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
    assert not diffs, ("results changed (if on purpose: bump the optimizer's revision and regenerate the pins, "
                       "see this module's docstring):\n" + "\n".join(diffs))


def test_pins_cover_every_registered_optimizer() -> None:
    pinned = {k.split("|")[0] for k in _load()}
    assert pinned == set(OPTIMIZERS), f"pinned {sorted(pinned)} != registered {sorted(OPTIMIZERS)}"


def test_pins_were_made_by_the_registered_revisions() -> None:
    stored = json.loads(PINS.read_text())["revisions"]
    assert stored == _revisions(), (f"the pins were made with optimizer revisions {stored}, the registry has "
                                    f"{_revisions()}; regenerate the pins (see this module's docstring)")


def unrevised_changes(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Optimizers whose pins differ between two pin files while their revision is the same."""
    out = []
    for name, rev in new["revisions"].items():
        if old.get("revisions", {}).get(name) != rev:
            continue  # new optimizer or bumped revision: its pins may change
        keys = {k for k in set(old["pins"]) | set(new["pins"]) if k.split("|")[0] == name}
        if any(old["pins"].get(k) != new["pins"].get(k) for k in keys):
            out.append(name)
    return sorted(out)


def test_write_refuses_changed_pins_without_a_new_revision() -> None:
    old = {"revisions": {"DE": 1, "PSO": 1}, "pins": {"DE|a": {"f": "1.0"}, "PSO|a": {"f": "2.0"}}}
    same = {"revisions": {"DE": 1, "PSO": 1}, "pins": {"DE|a": {"f": "1.0"}, "PSO|a": {"f": "2.0"}}}
    assert unrevised_changes(old, same) == []
    changed = {"revisions": {"DE": 1, "PSO": 1}, "pins": {"DE|a": {"f": "1.5"}, "PSO|a": {"f": "2.0"}}}
    assert unrevised_changes(old, changed) == ["DE"]
    bumped = {"revisions": {"DE": 2, "PSO": 1}, "pins": {"DE|a": {"f": "1.5"}, "PSO|a": {"f": "2.0"}}}
    assert unrevised_changes(old, bumped) == []
    added = {"revisions": {"DE": 1, "PSO": 1, "NEW": 1}, "pins": {**old["pins"], "NEW|a": {"f": "0"}}}
    assert unrevised_changes(old, added) == []


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_optim_pins.py --write")
    table = {"revisions": _revisions(), "pins": {_key(*c): _pin(*c) for c in _cases()}}
    if PINS.exists():
        bad = unrevised_changes(json.loads(PINS.read_text()), table)
        if bad:
            sys.exit(f"the results of {', '.join(bad)} changed but their revision did not: bump `revision=` in "
                     "their register(...) call (so records of the old code are not pooled with the new), then "
                     "write again")
    PINS.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(table['pins'])} pins of {len(table['revisions'])} optimizers to {PINS}")
