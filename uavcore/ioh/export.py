"""Export run records to IOHanalyzer's data format, without re-running anything.

The records hold every improvement of every run (``history``: ``(nfev, best f)`` rows) and
the best point, which is what IOHprofiler's improvement-triggered logger writes. The export
follows IOH's conventions so IOHanalyzer aggregates the way its users expect:

* **one function per problem class**: the suite's two threat densities are two functions,
  ``f5615 UAV56v1_T15`` (even indices, 15 threats) and ``f5630 UAV56v1_T30`` (odd, 30 threats);
* **the suite's instances are that function's instances**: instance ``i`` is terrain
  ``i // 2``, exported as IOH instance ``i // 2 + 1`` (1..28);
* **dimension** = ``3 * DV`` (one ``IOHprofiler_f<id>_DIM<d>.dat`` per dimension);
* **one algorithm per configuration**: the method label with its non-default options
  (``DE``, ``DE[pop_size=20]``), one folder each; when the records hold several base budgets
  B, each (method, B) is its own algorithm ``<label>@B<B>`` (runs of different budgets are
  never pooled).

Layout of one algorithm folder (what ``ioh.logger.Analyzer`` writes)::

    <root>/<folder>/IOHprofiler_f5615_UAV56v1_T15.json     meta data, one entry per run
    <root>/<folder>/data_f5615_UAV56v1_T15/IOHprofiler_f5615_DIM15.dat
        evaluations raw_y          <- header line starting each run
        1 67629.73...              <- one line per improvement of the best-so-far cost
        15000 5885.41...           <- the run's last evaluation (its budget use), best cost

**Re-export never duplicates**: each folder keeps ``.uavcore-export`` (JSON; not ``*.json`` so
IOH readers ignore it), the exported runs by run key (:func:`uavcore.records.key.run_key`); a
new export merges into it (runs already exported are not added again) and rewrites the IOH
files from it. Only finished sweep-style runs on suite instances are exported (node requests
each have their own start/goal, so they are not runs of one problem; failed runs have no data).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavcore.ioh.ids import IOH_FUNCTIONS, ioh_ids
from uavcore.records import RunRecord, read_runs
from uavcore.records.key import run_key
from uavcore.study.admission import admit, base_budget_of
from uavcore.study.method import Method

__all__ = ["IOH_FUNCTIONS", "ExportSummary", "export_ioh", "ioh_function_of"]

MANIFEST = ".uavcore-export"


def ioh_function_of(instance_id: str) -> tuple[int, str, int] | None:
    """``(function_id, function_name, ioh_instance)`` of a suite instance id (:func:`uavcore.ioh.ids.ioh_ids`,
    the numbering ``uav-bench ioh`` uses too), ``None`` for others."""
    from uavcore.errors import InvalidInstanceError

    try:
        return tuple(ioh_ids(instance_id))  # type: ignore[return-value]
    except InvalidInstanceError:
        return None


@dataclass
class ExportSummary:
    """What :func:`export_ioh` did: runs ``added``, ``already`` exported, ``skipped`` (with reasons),
    and the IOH files written."""

    root: Path
    added: int = 0
    already: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    algorithms: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        s = (f"ioh export: {self.added} run(s) added, {self.already} already exported, "
             f"{len(self.algorithms)} algorithm(s) ({', '.join(self.algorithms)}), {len(self.files)} file(s) -> "
             f"{self.root}")
        if self.skipped:
            s += "; skipped: " + ", ".join(f"{n} {why}" for why, n in sorted(self.skipped.items()))
        return s


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=@+-]+", "_", name)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _run_entry(r: Any, fid: int, iid: int) -> dict[str, Any]:
    hist = [[int(n), float(f)] for n, f in r.history if math.isfinite(float(f))]
    if not hist or hist[-1][0] != int(r.nfev):  # close the run at its last evaluation
        hist.append([int(r.nfev), float(r.f)])
    k = run_key(r)
    return {"key": "|".join(str(v) for v in k), "function_id": fid, "instance": iid, "dimension": r.dim,
            "evals": int(r.nfev), "best_evals": int(r.evals_at_best) or hist[-1][0], "best_y": float(r.f),
            "x": [float(v) for v in r.x], "seed": str(r.seed), "instance_id": r.instance_id, "history": hist}


def export_ioh(paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]], root: str | os.PathLike[str],
               *, errors: list[str] | None = None) -> ExportSummary:
    """Write the runs recorded under ``paths`` as IOHanalyzer data under ``root`` (merging, never duplicating).

    Args:
        paths: record files or folders (sweep outputs; node requests are skipped).
        root: output root; one folder per algorithm (method label, and ``@B<B>`` with several B).
        errors: receives read warnings of the records.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    runs: list[RunRecord] = []
    for p in paths:
        runs += read_runs(Path(p), errors)
    res = admit(runs, errors)  # the runs the study's scoring counts, as it counts them
    out = ExportSummary(root=Path(root))
    if res.node_runs:
        out.skipped["node requests"] = len(res.node_runs)
    if res.rejected:
        out.skipped["input rejections"] = len(res.rejected)
    if res.superseded:
        out.skipped["runs of older optimizer revisions"] = len(res.superseded)
    if res.other_problem:
        out.skipped["runs of another problem (instance content or cost model)"] = len(res.other_problem)
    budgets = sorted({base_budget_of(r) for r in res.runs})
    groups: dict[str, list[tuple[Any, tuple[int, str, int]]]] = {}
    for r in res.runs:
        if not r.ok:
            out.skipped["failed runs"] = out.skipped.get("failed runs", 0) + 1
            continue
        fn = ioh_function_of(r.instance_id)
        if fn is None:
            out.skipped["runs on non-suite instances"] = out.skipped.get("runs on non-suite instances", 0) + 1
            continue
        label = Method.of_record(r).label
        algo = label if len(budgets) == 1 else f"{label}@B{base_budget_of(r)}"
        groups.setdefault(algo, []).append((r, fn))
    root_p = Path(root)
    for algo in sorted(groups):
        folder = root_p / _safe(algo)
        folder.mkdir(parents=True, exist_ok=True)
        mf = folder / MANIFEST
        manifest = json.loads(mf.read_text()) if mf.exists() else {"algorithm": algo, "runs": {}}
        if manifest.get("algorithm") != algo:
            msg = f"{folder} holds the IOH export of {manifest.get('algorithm')!r}, not {algo!r}"
            raise ValueError(msg)
        first = groups[algo][0][0]
        manifest["info"] = json.dumps({"optimizer": first.optimizer, "options": first.options,
                                       "base_budget": base_budget_of(first)}, sort_keys=True)
        for r, (fid, _name, iid) in groups[algo]:
            e = _run_entry(r, fid, iid)
            if e["key"] in manifest["runs"]:
                out.already += 1
                continue
            manifest["runs"][e["key"]] = e
            out.added += 1
        out.files += _write_folder(folder, algo, manifest)
        mf.write_text(json.dumps(manifest, separators=(",", ":")))
        out.algorithms.append(algo)
    return out


def _write_folder(folder: Path, algo: str, manifest: dict[str, Any]) -> list[Path]:
    """Rewrite every IOH file of one algorithm folder from its manifest."""
    from uavcore.suite import SUITE_VERSION

    written: list[Path] = []
    names = {fid: name for fid, name in IOH_FUNCTIONS.values()}
    by_f: dict[int, dict[int, list[dict[str, Any]]]] = {}
    for e in sorted(manifest["runs"].values(), key=lambda e: (e["function_id"], e["dimension"], e["instance"],
                                                               e["key"])):
        by_f.setdefault(e["function_id"], {}).setdefault(e["dimension"], []).append(e)
    for fid, dims in by_f.items():
        name = names[fid]
        data_dir = folder / f"data_f{fid}_{name}"
        data_dir.mkdir(exist_ok=True)
        scenarios = []
        for dim in sorted(dims):
            runs = dims[dim]
            rel = f"data_f{fid}_{name}/IOHprofiler_f{fid}_DIM{dim}.dat"
            lines: list[str] = []
            for e in runs:
                lines.append("evaluations raw_y")
                lines += [f"{n} {y:.10f}" for n, y in e["history"]]
            (folder / rel).write_text("\n".join(lines) + "\n")
            written.append(folder / rel)
            scenarios.append({"dimension": dim, "path": rel, "runs": [
                {"instance": e["instance"], "evals": e["evals"],
                 "best": {"evals": e["best_evals"], "y": _finite(e["best_y"]), "x": e["x"]},
                 "seed": e["seed"], "uav_instance": e["instance_id"]} for e in runs]})
        meta = {"version": "0.4.2", "suite": SUITE_VERSION, "function_id": fid, "function_name": name,
                "maximization": False, "algorithm": {"name": algo, "info": manifest.get("info", "")},
                "experiment_attributes": [{"exported_from": "uavcore run records"}],
                "run_attributes": ["seed", "uav_instance"], "attributes": ["evaluations", "raw_y"],
                "scenarios": scenarios}
        jf = folder / f"IOHprofiler_f{fid}_{name}.json"
        jf.write_text(json.dumps(meta, indent=1))
        written.append(jf)
    return written
