"""The run record: one optimizer run (sweep or planner-node request) and its MCAP encoding.

Each run is three messages with the **same** ``log_time`` (unique and increasing per file),
written together and flushed as one chunk:

==========================  ============================  ===========================================
topic                       type                          content
==========================  ============================  ===========================================
``/uavcore/run/path``       ``nav_msgs/msg/Path``         best path, frame ``map`` (metres, ENU)
``/uavcore/run/cost``       ``diagnostic_msgs/msg/        total, F1-F4, feasible, nfev, ... as
                            DiagnosticArray``             KeyValues (what Foxglove/RViz users read)
``/uavcore/run``            ``std_msgs/msg/String``       the full record as JSON (authoritative)
==========================  ============================  ===========================================

The JSON message is written last: a run is complete when it is present. Non-finite floats are
written as the strings ``"inf"``, ``"-inf"``, ``"nan"`` so the JSON stays standard.

Reading a record is pure I/O: no instance is loaded and no kernel runs. The JSON carries its
format version (``"format": "uavcore.run/<k>"``, :attr:`RunRecord.format_version`); a record of
an older version reads as it was written and is upgraded explicitly by the study's admission
(:func:`uavcore.study.admission.upgrade`).

==========  ====================================================================================
version     what it adds
==========  ====================================================================================
1           the layout; records written before the collision count have no ``collisions``
2           every finished run carries ``collisions`` and ``feasible_basis`` (format-1 records
            that have them already read as version 2)
==========  ====================================================================================

Optional fields that need no version: ``reported_f``, ``reported_x``, ``reported_history``,
``reported_collisions``, ``reported_breakdown`` and ``reported_path`` hold the value an optimizer
reported of its own (:class:`uavcore.optim.Report`, e.g. EBOwithCMAR's ``bestold`` in the study
preset) beside the evaluator's best in ``f``, ``x``, ... . Records without them (every older
record, and every run whose optimizer reports nothing of its own) read with ``None``: the
optimizer reported the evaluator's best. Which of the two values counts in scoring is the
study's admission (:func:`uavcore.study.admission.counted`).
"""

from __future__ import annotations

import functools
import json
import math
import platform
import time
from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from uavcore.model.problem import TERM_NAMES
from uavcore.optim.result import OptimizeResult
from uavcore.records.key import current_revision

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "TOPIC_COST",
    "TOPIC_PATH",
    "TOPIC_RUN",
    "TYPE_COST",
    "TYPE_PATH",
    "TYPE_RUN",
    "RunRecord",
    "package_versions",
]

FORMAT_VERSION = 2
"""The version of the JSON record layout this code writes (see the module docstring)."""

FORMAT = f"uavcore.run/{FORMAT_VERSION}"
"""Identifier (and version) of the JSON record layout."""

_NOT_UPGRADED = ("threshold: recorded (a format-1 record without a collision count, not upgraded: "
                 "uavcore.study.admission.upgrade recounts it)")

TOPIC_RUN, TYPE_RUN = "/uavcore/run", "std_msgs/msg/String"
TOPIC_PATH, TYPE_PATH = "/uavcore/run/path", "nav_msgs/msg/Path"
TOPIC_COST, TYPE_COST = "/uavcore/run/cost", "diagnostic_msgs/msg/DiagnosticArray"


@functools.lru_cache(maxsize=1)
def package_versions() -> dict[str, str]:
    """Versions of the packages that determine a run's result."""
    from importlib import metadata

    import uavcore

    out = {"uavcore": uavcore.__version__, "python": platform.python_version()}
    for pkg in ("numpy", "numba", "scipy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:  # pragma: no cover - all are dependencies
            out[pkg] = "?"
    return out


def _clean(v: Any) -> Any:
    """JSON-safe copy: numpy -> Python, non-finite floats -> "inf"/"-inf"/"nan"."""
    if isinstance(v, dict):
        return {str(k): _clean(u) for k, u in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(u) for u in v]
    if isinstance(v, np.ndarray):
        if v.dtype.kind in "iub" or (v.dtype.kind == "f" and bool(np.isfinite(v).all())):
            return v.tolist()  # fast path: nothing to replace
        return _clean(v.tolist())
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isfinite(f):
            return f
        return "nan" if math.isnan(f) else ("inf" if f > 0 else "-inf")
    return v


def _arr(v: Any, cols: int) -> np.ndarray:
    a = np.asarray(v if v is not None else [], dtype=np.float64)
    return a.reshape(-1, cols) if cols else a.ravel()


@dataclass
class RunRecord:
    """One optimizer run as recorded (configuration, result, history, best path).

    Configuration:
        run_id: unique key of the run (sweeps: ``"OPT|instance|DVn|Bb|rK"``; the node: a
            request id). Resumed sweeps skip run ids that are already recorded.
        source: ``"sweep"``, ``"node"`` (or another producer's name).
        instance_id, instance_digest: the instance's stable id and content SHA-256.
        n_waypoints: DV; ``dim = 3 * n_waypoints``.
        budget: evaluation budget; base_budget: the study's B (``budget = 3 * DV * B``) if any.
        optimizer, options, seed: what ran (``seed`` as passed to ``uavcore.minimize``).
        time_limit: per-run wall-time cap in seconds, if any.
        model: the cost model options (``ModelOptions.to_dict()``).
        config: free-form extras (sweep: repeat, master seed; node: the request).
        versions: package versions (:func:`package_versions`).
        revision: the revision of the optimizer's results that made the run
            (:attr:`uavcore.optim.OptimizerInfo.revision`); ``None`` in records written before
            records carried it (read as revision 1, :data:`uavcore.records.key.BASELINE_REVISION`).
    Result:
        status: ``"ok"`` or ``"failed"`` (then ``error`` says why and the result fields are empty).
        f, breakdown (``[F1, F2, F3, F4]`` unweighted), feasible, collisions, nfev, evals_at_best,
        nit, stop_reason, wall_time, kernel_time, compile_time: as in :class:`uavcore.OptimizeResult`;
        ``feasible`` is ``collisions == 0``; ``compile_time`` (Numba compilation inside ``wall_time``)
        is ``None`` in records written before records carried it (their wall time includes it).
        feasible_basis: where ``feasible`` comes from: ``"count"`` (recorded), ``"recounted"`` (an
            older record without the count, recounted by the admission's upgrade from ``x`` and the
            resolved suite instance) or ``"threshold: <why>"`` (the old ``f < J_pen`` kept: not
            upgraded yet, or the instance could not be resolved).
        x: best decision vector; history: ``(k, 2)`` of ``(nfev, best f)``.
        path: ``(n + 2, 3)`` best path in model coordinates (cells, absolute altitude).
        resolution, origin: metres per cell and the map-frame position of cell coordinate
            ``(0, 0)``; the ``nav_msgs/Path`` is ``origin + resolution * (x, y)``, ``z``.
        created_ns: wall-clock time the record was made (ns since the epoch).
        format_version: the version of the layout the record was read from (:data:`FORMAT_VERSION`
            for new records); written back as ``"format"``.
    Reported value (``None`` unless the optimizer reported a value of its own, see the module
    docstring; ``f``, ``x``, ``history``, ``collisions``, ``breakdown`` and ``path`` above are
    always the evaluator's best):
        reported_f, reported_x, reported_history (``(k, 2)`` of ``(nfev, reported f)``),
        reported_collisions, reported_breakdown, reported_path: the reported point, its
        value, its history and what the problem says of it.
    """

    run_id: str
    source: str
    instance_id: str
    instance_digest: str
    n_waypoints: int
    budget: int
    optimizer: str
    options: dict[str, Any] = field(default_factory=dict)
    seed: int | str | None = None
    base_budget: int | None = None
    time_limit: float | None = None
    model: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    revision: int | None = None
    status: str = "ok"
    error: str | None = None
    f: float = math.inf
    breakdown: list[float] | None = None
    feasible: bool = False
    collisions: int | None = None
    feasible_basis: str = "count"
    nfev: int = 0
    evals_at_best: int = 0
    nit: int = 0
    stop_reason: str = ""
    wall_time: float = 0.0
    kernel_time: float = 0.0
    compile_time: float | None = None
    x: np.ndarray = field(default_factory=lambda: np.empty(0))
    history: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    path: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    resolution: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    created_ns: int = field(default_factory=time.time_ns)
    format_version: int = field(default=FORMAT_VERSION, compare=False)
    reported_f: float | None = None
    reported_x: np.ndarray | None = None
    reported_history: np.ndarray | None = None
    reported_collisions: int | None = None
    reported_breakdown: list[float] | None = None
    reported_path: np.ndarray | None = None
    file: ClassVar[str | None] = None
    """The file a record was read from (set by the readers; not part of the record)."""
    counted_from: ClassVar[RunRecord | None] = None
    """On the study admission's counted view of a record (:func:`uavcore.study.admission.counted`):
    the record as written, whose ``f``, ``x``, ... are the evaluator's best (``None`` on a record
    as written). A view is written back as that record."""

    def __post_init__(self) -> None:
        if self.status not in ("ok", "failed"):
            msg = f"RunRecord.status must be 'ok' or 'failed', got {self.status!r}"
            raise ValueError(msg)
        self.x = _arr(self.x, 0)
        self.history = _arr(self.history, 2)
        self.path = _arr(self.path, 3)
        self.f = float(self.f)
        if self.breakdown is not None:
            self.breakdown = [float(b) for b in self.breakdown]
        self.origin = (float(self.origin[0]), float(self.origin[1]))
        if self.revision is not None:
            self.revision = int(self.revision)
        if self.reported_f is not None:
            self.reported_f = float(self.reported_f)
            self.reported_x = _arr(self.reported_x, 0)
            self.reported_history = _arr(self.reported_history, 2)
            self.reported_path = _arr(self.reported_path, 3)
            if self.reported_breakdown is not None:
                self.reported_breakdown = [float(b) for b in self.reported_breakdown]
            if self.reported_collisions is not None:
                self.reported_collisions = int(self.reported_collisions)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_result(cls, problem: Any, result: OptimizeResult, *, config: dict[str, Any] | None = None,
                    source: str = "sweep", run_id: str | None = None, base_budget: int | None = None,
                    time_limit: float | None = None, origin: tuple[float, float] = (0.0, 0.0)) -> RunRecord:
        """The record of ``result``, a run of ``uavcore.minimize`` on ``problem`` (a :class:`uavcore.Problem`).

        Args:
            problem: the problem that was optimised (its instance, DV and model options are recorded).
            result: the optimizer's result.
            config: free-form JSON-able extras (e.g. the node's request).
            source: who produced the run (``"sweep"`` or ``"node"``).
            run_id: unique key; default ``"<source>-<created_ns>"``.
            base_budget: the study's B, when ``budget = 3 * DV * B``.
            time_limit: the wall-time cap the run had, if any.
            origin: map-frame position (metres) of cell coordinate ``(0, 0)``.
        """
        inst = problem.instance
        created = time.time_ns()
        config = {"n_threats": int(inst.n_threats), **(config or {})}
        x = np.asarray(result.x, dtype=np.float64)
        breakdown = result.extra.get("breakdown")
        collisions = result.extra.get("collisions")
        path = problem.decode(x) if x.size == problem.dim and np.all(np.isfinite(x)) else np.empty((0, 3))
        rep: dict[str, Any] = {}
        if result.report is not None:
            rx = np.asarray(result.report.x, dtype=np.float64)
            rb = result.report.extra.get("breakdown")
            rep = {"reported_f": result.report.f, "reported_x": rx, "reported_history": result.report.history,
                   "reported_collisions": result.report.extra.get("collisions"),
                   "reported_breakdown": None if rb is None else [float(b) for b in rb],
                   "reported_path": (problem.decode(rx) if rx.size == problem.dim and np.all(np.isfinite(rx))
                                     else np.empty((0, 3)))}
        return cls(
            run_id=run_id or f"{source}-{created}", source=source, instance_id=inst.id,
            instance_digest=inst.digest(), n_waypoints=problem.n_waypoints, budget=int(result.budget),
            optimizer=result.optimizer, options=dict(result.options), seed=result.seed, base_budget=base_budget,
            time_limit=time_limit, model=problem.options.to_dict(), config=config,
            versions=package_versions(), revision=current_revision(result.optimizer), status="ok", error=None,
            f=result.f,
            breakdown=None if breakdown is None else [float(b) for b in breakdown],
            feasible=result.feasible, collisions=collisions,
            feasible_basis="count" if collisions is not None else "threshold: no collision count",
            nfev=int(result.nfev), evals_at_best=int(result.evals_at_best),
            nit=int(result.nit), stop_reason=result.stop_reason.value, wall_time=float(result.wall_time),
            kernel_time=float(result.kernel_time), compile_time=float(result.compile_time), x=x,
            history=result.history, path=path,
            resolution=float(inst.resolution), origin=origin, created_ns=created, **rep,
        )

    @classmethod
    def failed(cls, *, run_id: str, source: str, error: str, instance_id: str, n_waypoints: int, budget: int,
               optimizer: str, **kw: Any) -> RunRecord:
        """The record of a run that raised ``error`` (the sweep records it and goes on)."""
        kw.setdefault("versions", package_versions())
        kw.setdefault("revision", current_revision(optimizer))
        return cls(run_id=run_id, source=source, status="failed", error=error, instance_id=instance_id,
                   instance_digest=kw.pop("instance_digest", ""), n_waypoints=n_waypoints, budget=budget,
                   optimizer=optimizer, **kw)

    # ------------------------------------------------------------------ derived
    @property
    def ok(self) -> bool:
        """True for a run that finished (``status == "ok"``)."""
        return self.status == "ok"

    @property
    def reported(self) -> bool:
        """True when the optimizer reported a value of its own (the ``reported_*`` fields)."""
        return self.reported_f is not None

    @property
    def reported_feasible(self) -> bool | None:
        """The verdict on the reported point (no collision counted); ``None`` without a report
        or without its collision count."""
        if self.reported_f is None or self.reported_collisions is None:
            return None
        return self.reported_collisions == 0

    @property
    def dim(self) -> int:
        """Dimension of the decision vector (3 DV)."""
        return 3 * self.n_waypoints

    def map_path(self) -> np.ndarray:
        """The best path in the ``map`` frame (metres): ``origin + resolution * (x, y)``, absolute ``z``."""
        P = self.path.copy()
        if len(P):
            P[:, 0] = self.origin[0] + self.resolution * P[:, 0]
            P[:, 1] = self.origin[1] + self.resolution * P[:, 1]
        return P

    # ------------------------------------------------------------------ JSON
    def to_json_dict(self) -> dict[str, Any]:
        """The JSON object stored in the ``/uavcore/run`` message (a counted view writes the
        record it was made from)."""
        if self.counted_from is not None:
            return self.counted_from.to_json_dict()
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "format_version"}
        d = {"format": f"uavcore.run/{self.format_version}", **d}
        return _clean(d)

    def to_json(self) -> str:
        """Compact standard JSON (no NaN/Infinity literals)."""
        return json.dumps(self.to_json_dict(), separators=(",", ":"), allow_nan=False)

    @classmethod
    def from_json(cls, text: str | dict[str, Any]) -> RunRecord:
        """Inverse of :meth:`to_json` (unknown keys of newer minor versions are ignored).

        The record is taken as written: a format-1 record without a collision count keeps its
        recorded verdict (``feasible_basis`` says it is not upgraded) until the study's admission
        upgrades it.
        """
        d = json.loads(text) if isinstance(text, str) else dict(text)
        fmt = d.pop("format", None)
        version = str(fmt).removeprefix("uavcore.run/") if fmt is not None else ""
        if fmt is None or not str(fmt).startswith("uavcore.run/") or not version.isdigit():
            msg = f"not a uavcore run record (format {fmt!r})"
            raise ValueError(msg)
        d.pop("format_version", None)
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        for k in ("f", "wall_time", "kernel_time", "compile_time", "resolution", "reported_f"):
            if k in kw and kw[k] is not None:
                kw[k] = float(kw[k])
        if kw.get("time_limit") is not None:
            kw["time_limit"] = float(kw["time_limit"])
        if kw.get("origin") is not None:
            kw["origin"] = tuple(kw["origin"])
        rec = cls(**kw)
        rec.format_version = int(version)
        if rec.format_version < 2:
            if "collisions" in d:  # written after the count existed: already what version 2 says
                rec.format_version = 2
            elif rec.ok:
                rec.feasible_basis = _NOT_UPGRADED
        return rec

    def summary_keyvalues(self) -> list[tuple[str, str]]:
        """The ``(key, value)`` pairs of the ``/uavcore/run/cost`` DiagnosticStatus."""
        kv = [("run_id", self.run_id), ("status", self.status), ("total", repr(self.f)),
              ("feasible", str(self.feasible).lower()),
              ("collisions", "" if self.collisions is None else str(self.collisions))]
        if self.reported_f is not None:  # the optimizer's own reported value (the study preset)
            kv += [("reported_total", repr(self.reported_f)),
                   ("reported_collisions", "" if self.reported_collisions is None else str(self.reported_collisions))]
        if self.breakdown is not None:
            kv += [(name, repr(v)) for name, v in zip(TERM_NAMES, self.breakdown)]
        kv += [("nfev", str(self.nfev)), ("budget", str(self.budget)), ("evals_at_best", str(self.evals_at_best)),
               ("planning_time", f"{self.wall_time:.6f}"), ("stop_reason", self.stop_reason),
               ("optimizer", self.optimizer), ("revision", "" if self.revision is None else str(self.revision)),
               ("seed", str(self.seed)), ("instance", self.instance_id),
               ("waypoints", str(self.n_waypoints)), ("source", self.source)]
        if self.error:
            kv.append(("error", self.error))
        return kv

    def same_result(self, other: RunRecord, *, rtol: float = 0.0, atol: float = 0.0) -> bool:
        """True when both records hold the same best cost, breakdown, nfev and path (within tolerances)."""
        if self.status != other.status or self.nfev != other.nfev or self.path.shape != other.path.shape:
            return False
        if not np.allclose(self.path, other.path, rtol=rtol, atol=atol, equal_nan=True):
            return False
        if (self.reported_f is None) != (other.reported_f is None):
            return False
        a, b = self.reported_f, other.reported_f
        if a is not None and b is not None and not (np.isclose(a, b, rtol=rtol, atol=atol) or a == b):
            return False
        return bool(np.isclose(self.f, other.f, rtol=rtol, atol=atol) or self.f == other.f)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict of the fields (arrays kept as numpy)."""
        return asdict(self)
