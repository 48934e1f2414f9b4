"""Helpers shared by the CLI commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from uavcore.model.instance import Instance
from uavcore.suite import load_instance


def resolve_instance(ref: str) -> Instance:
    """A suite id/index, or a path to an instance file written by ``Instance.save``."""
    p = Path(ref)
    if p.suffix == ".npz" and p.exists():
        return Instance.load(p)
    return load_instance(ref)


def load_vector(path: str) -> np.ndarray:
    """A decision vector from ``.npy``, ``.json`` (a list) or whitespace/comma separated text."""
    p = Path(path)
    if not p.exists():
        msg = f"decision-vector file {p} does not exist"
        raise FileNotFoundError(msg)
    if p.suffix == ".npy":
        return np.load(p, allow_pickle=False).astype(np.float64).ravel()
    text = p.read_text()
    if p.suffix == ".json":
        return np.asarray(json.loads(text), dtype=np.float64).ravel()
    return np.asarray(text.replace(",", " ").split(), dtype=np.float64)


def breakdown_lines(terms: np.ndarray, weights: tuple[float, ...]) -> list[str]:
    """Human-readable cost breakdown (unweighted and weighted)."""
    names = ("F1 length", "F2 threat", "F3 altitude", "F4 smoothness")
    out = []
    for n, t, w in zip(names, terms, weights):
        out.append(f"  {n:<14} {t:14.4f}   x{w:g} = {w * t:14.4f}")
    out.append(f"  {'total':<14} {'':14}        {float(np.dot(terms, weights)):14.4f}")
    return out
