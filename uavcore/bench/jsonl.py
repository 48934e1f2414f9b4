"""Resumable JSON-lines result files of the benchmark commands (one run per line)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["done_keys"]


def done_keys(out: Path, fields: Sequence[str]) -> set[tuple[Any, ...]]:
    """The keys (values of ``fields``, in order) of the runs already in ``out``; empty when it
    does not exist yet. A command appends only runs whose key is not in the set, so an
    interrupted run resumes without repeating or duplicating runs."""
    if not out.exists():
        return set()
    keys = set()
    for line in out.read_text().splitlines():
        if line.strip():
            d = json.loads(line)
            keys.add(tuple(d[f] for f in fields))
    return keys
