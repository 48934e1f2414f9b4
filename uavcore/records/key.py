"""Run identity: what makes two run records the same run, and the method label.

A run is identified by its whole configuration, never by its ``run_id`` alone (node sessions
number their requests ``node-1-get_plan``, ``node-2-...`` in every session, and sweeps of
two option variants of one optimizer write the same ids):

``RunKey = (method, instance, DV, budget, seed, repeat, source)``

(for a node request, ``repeat`` is the request: its id, start and goal, since every node
session numbers its requests from 1 and different requests share everything else)

where ``method`` is :func:`method_label` - the optimizer's registry name followed by its
**canonical non-default options** in brackets, e.g. ``DE[pop_size=20]`` (options equal to
the optimizer's defaults are dropped, the rest sorted by name, values written as compact
JSON), so option variants are separate methods in every table and figure, and a default
run is labelled by the bare name (``DE``) exactly as records written before labels existed.

A record made by another **revision** of the optimizer's code than the registered one
(:attr:`uavcore.optim.OptimizerInfo.revision`, bumped whenever a change alters its results) is
a different method: its label ends in ``@rev<k>`` (``EBOwithCMAR@rev1``, ``DE[pop_size=20]@rev1``),
so its run id is not the current task's (a resumed sweep runs it again) and scoring never pools
it with the current code's runs. Records written before records carried a revision are read as
:data:`BASELINE_REVISION`.

Everything else is computed from fields every record has always held (``optimizer``, ``options``,
``instance_id``, ``n_waypoints``, ``budget``, ``seed``, ``config["repeat"]``, ``source``),
so folders written by older code get the same keys.
"""

from __future__ import annotations

import functools
import json
from typing import Any, NamedTuple

__all__ = ["BASELINE_REVISION", "RunKey", "canonical_defaults", "canonical_value", "current_revision", "is_superseded",
           "method_label", "non_default_options", "record_revision", "revision_suffix", "run_key", "sweep_run_id"]

BASELINE_REVISION = 1
"""The revision of records that carry none: every optimizer's first revision (the code up to the
commit that started recording revisions)."""


class RunKey(NamedTuple):
    """The identity of a run (see the module docstring)."""

    method: str
    instance_id: str
    n_waypoints: int
    budget: int
    seed: str
    repeat: str
    source: str


def canonical_value(v: Any) -> str:
    """Compact, key-sorted JSON of an option value (``1.0`` and ``1`` stay distinct only if JSON does)."""
    if isinstance(v, float) and v.is_integer():
        v = int(v) if abs(v) < 2**53 else v
    return json.dumps(v, sort_keys=True, separators=(",", ":"), default=str)


@functools.lru_cache(maxsize=64)
def _defaults(optimizer: str) -> dict[str, str] | None:
    try:
        from uavcore.optim import OPTIMIZERS

        info = OPTIMIZERS[optimizer]
        return {k: canonical_value(v) for k, v in info.cls().options().items()}
    except Exception:
        return None


def canonical_defaults(optimizer: str) -> dict[str, str] | None:
    """The registered optimizer's default options as canonical JSON (``None`` when it is not registered)."""
    d = _defaults(optimizer)
    return None if d is None else dict(d)


def non_default_options(optimizer: str, options: dict[str, Any] | None) -> dict[str, str]:
    """The options that differ from ``optimizer``'s defaults, as canonical JSON strings, sorted by name.

    For an optimizer that is not registered (records of removed code) every option is kept; a
    recorded option the registered optimizer no longer has is dropped (the current code cannot
    vary it, and dropping it keeps folders written before an option was removed resumable).
    """
    defaults = _defaults(optimizer)
    out = {}
    for k in sorted(options or {}):
        c = canonical_value(options[k])
        if defaults is None or (k in defaults and defaults[k] != c):
            out[k] = c
    return out


def current_revision(optimizer: str) -> int | None:
    """The registered revision of ``optimizer``'s results (``None`` when it is not registered)."""
    try:
        from uavcore.optim import OPTIMIZERS

        return int(OPTIMIZERS[optimizer].revision)
    except Exception:
        return None


def record_revision(run: Any) -> int:
    """The optimizer revision a record was made by (:data:`BASELINE_REVISION` when it carries none)."""
    rev = getattr(run, "revision", None)
    return BASELINE_REVISION if rev is None else int(rev)


def _revision_suffix(optimizer: str, revision: int | None) -> str:
    cur = current_revision(optimizer)
    if revision is None or cur is None or int(revision) == cur:
        return ""
    return f"@rev{int(revision)}"


def revision_suffix(optimizer: str, revision: int | None) -> str:
    """``"@rev<k>"`` when ``revision`` is given and is not the registered one, else ``""``."""
    return _revision_suffix(optimizer, revision)


def is_superseded(run: Any) -> bool:
    """True for a record of another revision of its (registered) optimizer than the current one."""
    return bool(_revision_suffix(run.optimizer, record_revision(run)))


def method_label(optimizer: str, options: dict[str, Any] | None = None, revision: int | None = None) -> str:
    """``DE`` for default options, ``DE[pop_size=20]`` (``,``-separated, sorted) otherwise; with
    ``@rev<k>`` appended when ``revision`` is given and is not the registered one.

    Example:
        >>> method_label("DE", {"pop_size": 100, "F": 0.5, "CR": 0.9})
        'DE'
        >>> method_label("DE", {"pop_size": 20, "F": 0.5})
        'DE[pop_size=20]'
    """
    nd = non_default_options(optimizer, options)
    base = optimizer if not nd else f"{optimizer}[{','.join(f'{k}={v}' for k, v in nd.items())}]"
    return base + _revision_suffix(optimizer, revision)


def _repeat(run: Any) -> int | None:
    v = (run.config or {}).get("repeat")
    try:
        return None if v is None else int(v)
    except (TypeError, ValueError):
        return None


def _repeat_key(run: Any) -> str:
    rep = _repeat(run)
    if rep is not None:
        return f"r{rep}"
    req = (run.config or {}).get("request")
    if isinstance(req, dict):
        return "request " + canonical_value({k: req.get(k) for k in ("request_id", "start", "goal", "source")})
    return ""


def run_key(run: Any) -> RunKey:
    """The :class:`RunKey` of a :class:`~uavcore.records.RunRecord`."""
    return RunKey(method_label(run.optimizer, run.options, record_revision(run)), run.instance_id,
                  int(run.n_waypoints), int(run.budget), "" if run.seed is None else str(run.seed), _repeat_key(run),
                  str(run.source))


def sweep_run_id(run: Any) -> str | None:
    """The sweep run id a record answers, recomputed from its fields (``None`` for non-sweep records).

    ``"<method>|<instance>|DV<n>|B<b>|r<k>"`` with ``method`` from :func:`method_label`; for a
    default-options run this is the id the sweep wrote, old code included. A record of another
    optimizer revision than the registered one answers ``"<method>@rev<k>|..."``, which no task of
    the current code has.
    """
    if run.source != "sweep" or run.base_budget is None:
        return None
    rep = _repeat(run)
    if rep is None:
        return None
    rev = record_revision(run)
    label = (method_label(run.optimizer, run.options, rev) if run.ok
             else _failed_label(run) + _revision_suffix(run.optimizer, rev))
    return f"{label}|{run.instance_id}|DV{int(run.n_waypoints)}|B{int(run.base_budget)}|r{rep}"


def _failed_label(run: Any) -> str:
    # failed records hold the options as passed (not resolved); the run id they were written under
    # starts with the label of the task, which is what resume must match
    head = str(run.run_id).split("|", 1)[0]
    return head if head.startswith(run.optimizer) else method_label(run.optimizer, run.options)
