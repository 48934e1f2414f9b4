"""Bit-for-bit pins of the study preset: the optimizers whose study preset is not their defaults,
run as the study ran them (:data:`uavcore.study.preset.STUDY`), including what they report.

``tests/test_optim_pins.py`` pins every optimizer with its **default** options; this file pins
the study preset of the seven whose preset differs (one suite instance at two DVs and a sphere,
one seed each): best cost, ``nfev``, hashes of the best point and of the history, and the
reported value and point where the preset reports one. Regenerate after a deliberate change
(which also bumps the optimizer's ``revision``) with::

    .venv/bin/python tests/test_study_pins.py --write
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
from uavcore.study import Method
from uavcore.study.preset import STUDY
from uavcore.suite import load_instance

PINS = Path(__file__).parent / "data" / "study_pins.json"
CASES = ((0, 3), (0, 6), (None, 6))  # (instance or None for the sphere, DV)
SEED = 1
BUDGET = 3000


def _key(name: str, inst: int | None, n: int) -> str:
    return f"{name}|{'sphere6' if inst is None else f'inst{inst}@DV{n}'}|seed{SEED}"


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()[:16]


def _pin(name: str, inst: int | None, n: int) -> dict[str, Any]:
    prob = sphere(n, shift=0.3) if inst is None else Problem(load_instance(inst), n)
    res = minimize(prob, Method.study(name).make(), budget=BUDGET, seed=SEED)
    out = {"f": repr(float(res.f)), "nfev": int(res.nfev), "x": _digest(res.x), "history": _digest(res.history)}
    if res.report is not None:
        out |= {"reported_f": repr(float(res.report.f)), "reported_x": _digest(res.report.x),
                "reported_history": _digest(res.report.history)}
    return out


def _revisions() -> dict[str, int]:
    return {n: int(OPTIMIZERS[n].revision) for n in sorted(STUDY)}


@pytest.mark.parametrize("name", sorted(STUDY))
def test_study_preset_results_match_pins(name: str) -> None:
    stored = json.loads(PINS.read_text())
    assert stored["revisions"][name] == _revisions()[name], "regenerate the study pins (module docstring)"
    diffs = [f"{_key(name, i, n)}: pinned {stored['pins'][_key(name, i, n)]}, got {got}"
             for i, n in CASES if (got := _pin(name, i, n)) != stored["pins"][_key(name, i, n)]]
    assert not diffs, "the study preset's results changed:\n" + "\n".join(diffs)


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_study_pins.py --write")
    table = {"revisions": _revisions(), "pins": {_key(n, i, d): _pin(n, i, d) for n in sorted(STUDY) for i, d in CASES}}
    if PINS.exists():
        old = json.loads(PINS.read_text())
        bad = sorted({k.split("|")[0] for k in table["pins"] if k in old["pins"] and old["pins"][k] != table["pins"][k]
                      and old["revisions"].get(k.split("|")[0]) == table["revisions"][k.split("|")[0]]})
        if bad:
            sys.exit(f"the study preset's results of {', '.join(bad)} changed but their revision did not")
    PINS.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    print(f"wrote {len(table['pins'])} study pins to {PINS}")
