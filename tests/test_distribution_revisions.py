"""Revision 2 of EA4eig, ELSHADE-SPACMA and EBOwithCMAR is the same algorithm as revision 1.

Revision 2 replaced BLAS/LAPACK by the project's own kernels (docs/optimizers.md,
*Machine-independent results*): every run takes another path after a few generations, so the pins
changed, but the distribution of final costs must not. ``tests/data/distribution/old-*.json``
holds revision 1's final costs (30 seeds x instances 0, 17, 40 x DV 5, 10 at B = 1e3, made with
``scripts/distribution_check.py run`` on a checkout of commit 06246d8); the slow tests run the
current code the same way and compare cell by cell (KS and Mann-Whitney, Holm over the cells),
and show that the comparison has power: a deliberately wrong variant (half the population) is
rejected. The fast tests check the comparison itself on synthetic samples.

Run the slow ones with ``pytest -m slow tests/test_distribution_revisions.py`` (about 10 minutes
on 2 cores).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data" / "distribution"
WRONG = {"EA4eig": {"pop_size": 50}, "ELSHADE-SPACMA": {"pop_factor": 9}, "EBOwithCMAR": {"pop_factor": 9}}


def _script() -> Any:
    spec = importlib.util.spec_from_file_location("distribution_check", ROOT / "scripts" / "distribution_check.py")
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


def _table(cells: dict[str, list[float]]) -> dict[str, Any]:
    return {"optimizer": "X", "options": {}, "base_budget": 1000, "seeds": list(range(30)), "cells": cells}


def test_compare_accepts_two_samples_of_one_distribution() -> None:
    rng = np.random.default_rng(5)
    a = _table({f"c{i}": list(rng.lognormal(8.0, 0.3, 30)) for i in range(6)})
    b = _table({f"c{i}": list(rng.lognormal(8.0, 0.3, 30)) for i in range(6)})
    res = _script().compare(a, b)
    assert res["verdict"] == "same", res
    assert len(res["rows"]) == 6


def test_compare_rejects_a_shifted_distribution() -> None:
    rng = np.random.default_rng(6)
    a = _table({f"c{i}": list(rng.lognormal(8.0, 0.3, 30)) for i in range(6)})
    b = _table({f"c{i}": list(rng.lognormal(8.0 + (0.4 if i < 2 else 0.0), 0.3, 30)) for i in range(6)})
    res = _script().compare(a, b)
    assert res["verdict"] == "different"
    assert set(res["rejected"]) <= {"c0", "c1"} and res["rejected"]


def test_holm_is_step_down_and_monotone() -> None:
    adj = _script()._holm([0.01, 0.04, 0.03, 0.5])
    assert adj == pytest.approx([0.04, 0.09, 0.09, 0.5])


def _run(name: str, options: dict[str, Any], reference: dict[str, Any]) -> dict[str, Any]:
    from uavcore import Problem, load_instance, minimize

    cells = {}
    for key in reference["cells"]:
        inst, dv = key.split("@DV")
        problem = Problem(load_instance(int(inst)), int(dv))
        cells[key] = [float(minimize(problem, name, budget=3 * int(dv) * reference["base_budget"], seed=s,
                                     **options).f) for s in reference["seeds"]]
    return {**reference, "options": options, "cells": cells}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(WRONG))
def test_revision_2_has_revision_1s_distribution(name: str) -> None:
    ref = json.loads((DATA / f"old-{name}.json").read_text())
    mod = _script()
    same = mod.compare(ref, _run(name, {}, ref))
    assert same["verdict"] == "same", same
    wrong = mod.compare(ref, _run(name, WRONG[name], ref))
    assert wrong["verdict"] == "different", wrong
