"""Reports: the study's tables and figures from run records (sweeps and node bags alike).

:func:`write_report` reads every ``.mcap`` record under the given paths and writes into one
output folder:

* ``tables/<name>.md|.csv|.tex`` - per (DV, B) summary (mean relative error, wins, Friedman
  ranks, Wilcoxon vs the best with Holm), improvement across budgets per method and threat
  density, variable-dimension tables (per DV and per instance);
* ``runs.csv`` - one line per run (configuration and result);
* ``tables/node_requests.*`` - planner-node requests, scored apart (their own table);
* ``tables/ert_*``, ``tables/fixed_budget_*``, ``tables/cd_*`` - the anytime views
  (:mod:`uavcore.stats.anytime`): expected running time per relative-error target,
  fixed-budget relative errors at 1 %, 10 % and 100 % of the budget, Nemenyi critical difference;
* ``figures/`` - boxplots of relative errors per DV, fixed-budget convergence (median and
  quartile band over instances, to the full budget), fixed-target ECDFs, critical-difference
  diagrams per DV, best-run convergence plots, trajectories over the terrain (via :mod:`uavcore.plots`);
* ``report.md`` - everything above in one Markdown file.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.records import RunRecord
from uavcore.stats.anytime import DEFAULT_TARGETS, AnytimeGroup, anytime_group, cd_groups, critical_difference
from uavcore.stats.core import friedman_ranks, relative_error
from uavcore.stats.repeats import (
    MIN_INTERVAL_INSTANCES,
    RankIntervals,
    critical_difference_repeats,
    friedman_ranks_repeats,
    rank_intervals,
)
from uavcore.stats.tables import (
    Results,
    Table,
    improvement_table,
    node_table,
    runtime_table,
    summary_table,
    variable_dimension_by_method,
    variable_dimension_table,
)
from uavcore.study.admission import base_budget_of

__all__ = ["RankView", "ReportSummary", "anytime_tables", "build_tables", "rank_view", "resolution_line",
           "write_report", "write_runs_csv"]

FORMATS = ("md", "csv", "tex")


@dataclass
class ReportSummary:
    """What :func:`write_report` wrote: ``out_dir``, the number of runs, tables, figures, and read errors."""

    out_dir: Path
    runs: int
    tables: list[Path] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    report: Path | None = None

    def __str__(self) -> str:
        s = (f"scored {self.runs} run(s): {len(self.tables)} table file(s), {len(self.figures)} figure(s) -> "
             f"{self.report or self.out_dir}")
        if self.errors:
            s += f"\n{len(self.errors)} warning(s):\n  " + "\n  ".join(self.errors[:10])
        return s


@dataclass
class RankView:
    """The ranks of one (DV, B) for the CD table, the CD figures and the resolution line.

    ``methods``: the comparison; ``extras``: other methods with runs there (not ranked);
    ``R``: runs per cell; ``ranks``, ``cd``; ``intervals`` (only with ``R > 1``).
    """

    dv: int
    B: int
    methods: list[str]
    extras: list[str]
    instances: list[str]
    R: int
    ranks: np.ndarray
    cd: float
    intervals: RankIntervals | None


def rank_view(res: Results, dv: int, B: int, *, alpha: float = 0.05, agg: str = "mean",
              methods: Sequence[str] | None = None, n_boot: int = 2000, seed: int = 0) -> RankView | None:
    """The ranks of the comparison ``methods`` (default all) at (DV, B); None with < 2 methods or instances.

    One run per cell: today's Friedman ranks and Nemenyi CD. Several: the ranks, CD and bootstrap
    intervals of :mod:`uavcore.stats.repeats`.
    """
    present = res.matrix(dv, B, agg=agg, instances=[])[2]
    comp = [m for m in present if methods is None or m in set(methods)]
    F, inst, comp, _ = res.matrix(dv, B, methods=comp, agg=agg)
    if len(comp) < 2 or len(inst) < 2:
        return None
    extras = [m for m in present if m not in set(comp)]
    Y, _ = res.cube(dv, B, comp, inst)
    R = Y.shape[2]
    if R == 1:
        ranks = friedman_ranks(F)
        return RankView(dv, B, comp, extras, inst, 1, ranks, critical_difference(len(comp), len(inst), alpha), None)
    return RankView(dv, B, comp, extras, inst, R, friedman_ranks_repeats(Y),
                    critical_difference_repeats(len(comp), len(inst), R, alpha),
                    rank_intervals(Y, n_boot=n_boot, seed=seed, level=1.0 - alpha)
                    if len(inst) >= MIN_INTERVAL_INSTANCES else None)


def resolution_line(v: RankView, alpha: float = 0.05) -> str:
    """What rank differences the data resolve: the CD with repeats, and the pairs whose bootstrap
    interval of the rank difference excludes 0 (only with repeats)."""
    k, n = len(v.methods), len(v.instances)
    how = (f"Nemenyi CD with {n} instances, one run per cell" if v.R == 1 else
           f"Nemenyi-type CD of the Mack-Skillings ranks with {n} instances x {v.R} runs per cell")
    head = (f"Resolution: mean ranks that differ by more than {v.cd:.2f} are significantly different at alpha = "
            f"{alpha} ({how}, {k} methods)")
    if v.intervals is None:
        return head + ("." if v.R == 1 else f"; with {n} instances no bootstrap interval is given (from "
                       f"{MIN_INTERVAL_INSTANCES} on).")
    pairs = v.intervals.resolved_pairs()
    m = k * (k - 1) // 2
    order = [int(j) for j in np.argsort(v.ranks, kind="stable")]
    rest = [(a, b) for x, a in enumerate(order) for b in order[x + 1:] if (a, b) not in set(pairs)]

    def listed(ps: list[tuple[int, int]], sep: str) -> str:
        return ", ".join(f"{v.methods[a]} {sep} {v.methods[b]}" for a, b in ps[:12]) + (" ..." if len(ps) > 12 else "")

    tail = (f": {listed(pairs, '<')}" if pairs and len(pairs) <= len(rest) else
            f"; not resolved: {listed(rest, '~')}" if rest else "")
    return (head + f"; {len(pairs)} of the {m} pair(s) have a {1 - alpha:.0%} bootstrap interval of their rank "
            f"difference that excludes 0 (each pair on its own, not adjusted for the {m} comparisons)" + tail + ".")


def anytime_tables(groups: Sequence[AnytimeGroup], res: Results, alpha: float = 0.05,
                   agg: str = "mean", methods: Sequence[str] | None = None, *, n_boot: int = 2000,
                   seed: int = 0) -> list[Table]:
    """ERT, fixed-budget and critical-difference tables of the anytime groups (the critical
    difference over the comparison ``methods``, default all; see :func:`rank_view`)."""
    tables: list[Table] = []
    for g in groups:
        cols = ["method", "runs"] + [f"ERT tau={t:g}" for t in g.targets]
        rows = [[m, int(g.runs[a])] + [float(v) for v in g.ert[a]] for a, m in enumerate(g.methods)]
        notes = ["Expected running time (evaluations) to reach relative error tau to the best final cost on each "
                 "instance: (evaluations of all runs until they hit tau, or all their evaluations if they never "
                 "do) / (runs that hit tau); inf = no run reached tau.",
                 "Success counts per target: " + "; ".join(
                     f"{m}: " + "/".join(str(int(v)) for v in g.successes[a]) for a, m in enumerate(g.methods))]
        tables.append(Table(f"Fixed target: ERT, DV = {g.dv}, B = {g.B} ({len(g.instances)} instances)", cols, rows,
                            notes, name=f"ert_DV{g.dv}_B{g.B}"))
        marks = [max(1, g.budget // 100), max(1, g.budget // 10), g.budget]
        idx = [int(np.searchsorted(g.grid, t)) for t in marks]
        cols = ["method"] + [f"median rel. err @ {t} evals" for t in marks] + [
            f"quartiles @ {g.budget}", f"instances inf @ {marks[0]}"]
        rows = []
        for a, m in enumerate(g.methods):
            rows.append([m] + [float(g.fb_median[a, k]) for k in idx]
                        + [f"{g.fb_q1[a, -1]:.4g} .. {g.fb_q3[a, -1]:.4g}", f"{g.fb_inf[a, idx[0]]:.0%}"])
        tables.append(Table(f"Fixed budget: DV = {g.dv}, B = {g.B} ({len(g.instances)} instances)", cols, rows,
                            ["Median (and quartiles) over instances of the relative error of the best-so-far cost "
                             "(mean over repeats) after 1 %, 10 % and 100 % of the budget; inf = no finite cost yet."],
                            name=f"fixed_budget_DV{g.dv}_B{g.B}"))
        v = rank_view(res, g.dv, g.B, alpha=alpha, agg=agg, methods=methods, n_boot=n_boot, seed=seed)
        if v is not None:
            tables.append(_cd_table(v, alpha))
    return tables


def _cd_table(v: RankView, alpha: float) -> Table:
    comp, ranks, cd, n = v.methods, v.ranks, v.cd, len(v.instances)
    grp = cd_groups(ranks, cd)
    order = np.argsort(ranks, kind="stable")
    ri = v.intervals
    cols = ["method", "average rank"] + ([f"{ri.level:.0%} interval"] if ri is not None else [])
    rows = [[comp[j], float(ranks[j])] + ([f"{ri.lo[j]:.2f} .. {ri.hi[j]:.2f}"] if ri is not None else [])
            for j in order]
    if v.R == 1:
        notes = [f"Nemenyi critical difference (Demsar 2006) at alpha = {alpha}: CD = {cd:.3f} for "
                 f"{len(comp)} methods on {n} instances; methods whose average ranks differ by less "
                 "are not significantly different."]
    else:
        notes = [f"Critical difference with {v.R} runs per cell at alpha = {alpha}: CD = {cd:.3f} for {len(comp)} "
                 f"methods on {n} instances (all runs of an instance ranked together, Mack-Skillings; "
                 "docs/records-and-stats.md); methods whose average ranks differ by less are not significantly "
                 "different."
                 + (f" Interval: expanded percentile bootstrap over the instances ({ri.n_boot} resamples, seed "
                    f"{ri.seed})." if ri is not None else ""), resolution_line(v, alpha)]
    notes.append("Groups within CD: " + ("; ".join("{" + ", ".join(comp[j] for j in gg) + "}"
                                                    for gg in grp) or "none (all pairs differ)"))
    if cd >= len(comp) - 1:
        notes.append(f"With {n} instances CD ({cd:.2f}) spans the whole rank range "
                     f"(1..{len(comp)}): no pair of methods can differ significantly.")
    if v.extras:
        notes.append(f"Not in the comparison (extra methods, not ranked): {', '.join(v.extras)}.")
    return Table(f"Critical difference, DV = {v.dv}, B = {v.B}", cols, rows, notes, name=f"cd_DV{v.dv}_B{v.B}")


def build_tables(res: Results, alpha: float = 0.05, agg: str = "mean", methods: Sequence[str] | None = None, *,
                 n_boot: int = 2000, seed: int = 0) -> list[Table]:
    """All tables of the study for the records in ``res`` (the anytime tables: :func:`anytime_tables`).

    ``methods``: the methods of the Friedman comparison (default all; the others are extra rows).
    """
    tables: list[Table] = []
    for B in res.budgets:
        for dv in res.dims:
            _F, inst, _, _ = res.matrix(dv, B, agg=agg)
            if len(inst):
                tables.append(summary_table(res, dv, B, alpha=alpha, agg=agg, methods=methods, n_boot=n_boot,
                                            seed=seed))
    if len(res.budgets) > 1:
        tables.append(improvement_table(res, agg=agg))
    if len(res.dims) > 1:
        for B in res.budgets:
            per_dv, per_inst = variable_dimension_table(res, B, agg=agg)
            if per_dv.rows:
                tables += [per_dv, per_inst]
            by_method = variable_dimension_by_method(res, B, agg=agg)
            if by_method.rows:
                tables.append(by_method)
    for B in res.budgets:
        rt = runtime_table(res, B)
        if rt.rows:
            tables.append(rt)
    if res.node_runs:
        tables.append(node_table(res))
    return tables


_RUN_COLUMNS = ["run_id", "source", "status", "method", "optimizer", "instance_id", "n_waypoints", "B", "budget",
                "repeat", "seed", "f", "feasible", "collisions", "F1_length", "F2_threat", "F3_altitude",
                "F4_smoothness", "nfev", "evals_at_best", "nit", "stop_reason", "wall_time", "kernel_time", "error"]


def write_runs_csv(runs: Sequence[RunRecord], path: str | os.PathLike[str]) -> Path:
    """One CSV line per run (configuration and result)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(_RUN_COLUMNS)
        for r in runs:
            bd = r.breakdown or [math.nan] * 4
            w.writerow([r.run_id, r.source, r.status, Results.method(r), r.optimizer, r.instance_id, r.n_waypoints,
                        base_budget_of(r), r.budget, r.config.get("repeat", ""), r.seed, repr(r.f), r.feasible,
                        "" if r.collisions is None else r.collisions, *map(repr, bd), r.nfev,
                        r.evals_at_best, r.nit, r.stop_reason, f"{r.wall_time:.6f}", f"{r.kernel_time:.6f}",
                        r.error or ""])
    return path


def _boxplots(res: Results, B: int, out: Path, agg: str) -> Path | None:
    from uavcore.plots import _plt, save

    dims = [d for d in res.dims if res.matrix(d, B, agg=agg)[1]]
    if not dims:
        return None
    plt = _plt()
    n_methods = max(len(res.matrix(d, B, agg=agg)[2]) for d in dims)
    width = max(4.2, 0.42 * n_methods + 1.0)  # room for one vertical label per method
    fig, axes = plt.subplots(1, len(dims), figsize=(max(5.0, width * len(dims)), 5.2), squeeze=False, sharey=True)
    for ax, d in zip(axes[0], dims):
        F, inst, methods, _ = res.matrix(d, B, agg=agg)
        R = relative_error(F)
        data = [col[np.isfinite(col)] for col in R.T]
        n_inf = [int(np.sum(~np.isfinite(col))) for col in R.T]  # failed/never-finite cells: named, not dropped
        labels = [m + (f" ({k} inf)" if k else "") for m, k in zip(methods, n_inf)]
        ax.boxplot([d if d.size else np.array([np.nan]) for d in data], tick_labels=labels, showfliers=True)
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.set_title(f"DV = {d} ({len(inst)} instances)")
        ax.tick_params(axis="x", labelrotation=90, labelsize=8)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0][0].set_ylabel("relative error to the best per instance")
    fig.suptitle(f"Relative errors per DV, B = {B}")
    return save(fig, out)


def _convergence(res: Results, dv: int, B: int, out: Path, agg: str) -> Path | None:
    from uavcore.plots import plot_convergence

    _, inst, methods, _ = res.matrix(dv, B, agg=agg)
    if not inst:
        return None
    i = inst[0]
    hists, labels, budgets = [], [], []
    for m in methods:
        runs = sorted((r for r in res.cell(m, i, dv, B) if r.ok and len(r.history)), key=lambda r: r.f)
        if runs:
            hists.append(runs[0].history)
            labels.append(f"{m} (f = {runs[0].f:.5g})")
            budgets.append(max(int(runs[0].budget), int(runs[0].nfev)))
    if not hists:
        return None
    plot_convergence(hists, labels, out=out, title=f"{i}, DV = {dv}, B = {B}: best run per method", budgets=budgets)
    return out


def _trajectories(res: Results, instance: str, out: Path) -> Path | None:
    from uavcore.plots import plot_paths
    from uavcore.suite import load_instance

    runs = [r for r in res.runs if r.instance_id == instance and r.ok and len(r.path)]
    if not runs:
        return None
    try:
        inst = load_instance(instance)
    except (ValueError, KeyError):
        return None  # not a suite instance: the terrain is not in the record
    runs = [r for r in runs if not r.instance_digest or r.instance_digest == _digest(inst)]
    if not runs:
        return None
    best: dict[str, RunRecord] = {}
    for r in runs:
        m = Results.method(r)
        if m not in best or r.f < best[m].f:
            best[m] = r
    chosen = sorted(best.values(), key=lambda r: r.f)
    labels = [f"{Results.method(r)} DV{r.n_waypoints} B{base_budget_of(r)}: {r.f:.5g}" for r in chosen]
    plot_paths(inst, [r.path for r in chosen], labels, out=out, title=f"{instance}: best path per method")
    return out


_DIGEST_CACHE: dict[str, str] = {}


def _digest(inst: Any) -> str:
    if inst.id not in _DIGEST_CACHE:
        _DIGEST_CACHE[inst.id] = inst.digest()
    return _DIGEST_CACHE[inst.id]


def _nonfinite_lines(runs: Sequence[RunRecord]) -> list[str]:
    """The report's line on evaluations whose cost was NaN (points an optimizer made non-finite),
    from the count the sweep records per run (``config["nonfinite_evaluations"]``); nothing when
    no run carries the count (records made before it)."""
    counted = [r for r in runs if r.ok and "nonfinite_evaluations" in (r.config or {})]
    if not counted:
        return []
    hit: dict[str, list[int]] = {}
    for r in counted:
        n = int(r.config["nonfinite_evaluations"])
        if n:
            hit.setdefault(Results.method(r), []).append(n)
    head = f"Evaluations with a NaN cost (counted as +inf), in the {len(counted)} run(s) that count them: "
    if not hit:
        return [head + "none.", ""]
    parts = [f"{m} {len(v)} run(s), {sum(v)} evaluation(s)" for m, v in sorted(hit.items())]
    return [head + "; ".join(parts) + ".", ""]


def _superseded_lines(res: Results, kept: bool) -> list[str]:
    """The report's line on records made by other optimizer revisions (left out, or scored apart)."""
    from uavcore.records.key import current_revision, is_superseded

    recs = [r for r in res.all_runs if is_superseded(r)] if kept else res.superseded
    counts: dict[str, tuple[str, int]] = {}  # label -> (optimizer, count)
    for r in recs:
        m = Results.method(r)
        counts[m] = (r.optimizer, counts.get(m, ("", 0))[1] + 1)
    if not counts:
        return []
    parts = [f"{m} {n} record(s) (current revision {current_revision(opt)})" for m, (opt, n) in sorted(counts.items())]
    if kept:
        return ["Records of other optimizer revisions, scored as methods of their own: " + "; ".join(parts) + ".", ""]
    return ["Left out as results of another revision of their optimizer's code (whose results differ from the "
            "current code's; `uav-bench score --keep-old-revisions` scores them as methods of their own, and a "
            "resumed sweep runs them again): " + "; ".join(parts) + ".", ""]


def _revision_lines(res: Results) -> list[str]:
    """The report's line on which code made the scored rows: per method, its optimizer's code
    revision (bumped whenever a change alters its results), its runs and runs per cell, and the
    library versions the records name."""
    from uavcore.records.key import record_revision

    per: dict[str, dict[str, object]] = {}
    for r in res.runs:
        d = per.setdefault(Results.method(r), {"revs": set(), "n": 0, "cells": {}})
        d["revs"].add(record_revision(r))  # type: ignore[union-attr]
        d["n"] = int(d["n"]) + 1  # type: ignore[call-overload]
        cell = (r.instance_id, r.n_waypoints, base_budget_of(r))
        d["cells"][cell] = d["cells"].get(cell, 0) + 1  # type: ignore[index,union-attr]
    if not per:
        return []

    def reps(cells: dict) -> str:  # noqa: ANN001
        lo, hi = min(cells.values()), max(cells.values())
        return f"{lo} per cell" if lo == hi else f"{lo}-{hi} per cell"

    parts = [f"{m} rev {'/'.join(str(v) for v in sorted(d['revs']))} ({d['n']} runs, {reps(d['cells'])})"  # type: ignore[arg-type]
             for m, d in sorted(per.items())]
    versions: dict[str, set[str]] = {}
    for r in res.runs:
        for k, v in (getattr(r, "versions", None) or {}).items():
            versions.setdefault(k, set()).add(str(v))
    libs = "; ".join(f"{k} {', '.join(sorted(v))}" for k, v in sorted(versions.items()))
    return ["Which code made these rows (the optimizer's code revision, `uav-bench optimizers`): " + "; ".join(parts)
            + "." + (f" Library versions named by the records: {libs}." if libs else ""), ""]


def _stopped_early_lines(res: Results) -> list[str]:
    """The report's line on scored runs that a wall-time limit (or a cancellation) ended before
    their budget: their cells compare them with runs that had the whole budget."""
    counts = res.stopped_early_counts()
    if not counts:
        return []
    limits = sorted({r.time_limit for r in res.stopped_early if r.time_limit is not None})
    cells = sorted({(Results.method(r), r.instance_id, r.n_waypoints, base_budget_of(r)) for r in res.stopped_early})
    shown = ", ".join(f"{m} {i} DV{dv} B{b}" for m, i, dv, b in cells[:6]) + (", ..." if len(cells) > 6 else "")
    parts = [f"{m} {n} run(s) (median {share:.0%} of the budget used)" for m, (n, share) in counts.items()]
    return ["Scored with the best cost they reached although they stopped before their budget"
            + (f" (wall-time limit {', '.join(f'{t:g} s' for t in limits)})" if limits else "")
            + f", so {len(cells)} cell(s) compare them with runs that had the whole budget ({shown}): "
            + "; ".join(parts) + ".", ""]


def write_report(paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]], out_dir: str | os.PathLike[str],
                 *, formats: Sequence[str] = FORMATS, figures: bool = True, alpha: float = 0.05, agg: str = "mean",
                 max_trajectories: int = 4, targets: Sequence[float] = DEFAULT_TARGETS,
                 figures_dir: str | os.PathLike[str] | None = None, keep_superseded: bool = False,
                 methods: Sequence[str] | None = None, n_boot: int = 2000, boot_seed: int = 0) -> ReportSummary:
    """Score the records under ``paths`` and write tables and figures into ``out_dir``.

    Args:
        paths: record files or folders (searched recursively for ``.mcap``).
        out_dir: output folder (created).
        formats: table formats among ``"md"``, ``"csv"``, ``"tex"``.
        figures: also draw the figures (matplotlib, Agg).
        alpha: significance level of the Holm-corrected Wilcoxon tests and of the Nemenyi CD.
        agg: aggregation of repeats per cell (``"mean"``, ``"median"``, ``"min"``).
        max_trajectories: trajectory figures for at most this many instances.
        targets: relative-error targets of the fixed-target views (ECDF, ERT).
        figures_dir: where the figures go (default ``<out_dir>/figures``; e.g. a docs folder, so one
            command regenerates the committed figures); ``report.md`` links them relatively.
        keep_superseded: score records of older optimizer revisions as methods of their own
            (``EBOwithCMAR@rev1``) instead of leaving them out (the report says which either way).
        methods: the methods that form the comparison (Friedman ranks, tests, CD); default every
            method but the study's extra ones (``EBOwithCMAR[fixed]``, ...:
            :func:`uavcore.study.method.comparison_methods`). Other methods with runs are listed as
            extra rows, never ranked with them.
        n_boot, boot_seed: resamples and seed of the rank intervals (grids with several runs per cell).

    Raises:
        FileNotFoundError: a path does not exist.
        uavcore.records.NotARecordError: a file is not MCAP, a folder holds no ``.mcap`` file, or
            not one run record could be read (every file corrupt: the message names them); nothing
            is written then.
    """
    from uavcore.records import record_files

    bad = sorted(set(formats) - set(FORMATS))
    if bad:
        msg = f"unknown table format(s) {bad}; valid: {list(FORMATS)}"
        raise ValueError(msg)
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    for p in paths:
        record_files(p, require=True)
    errors: list[str] = []
    from uavcore.records import NotARecordError, read_runs

    read: list[RunRecord] = []
    for p in paths:
        read += read_runs(p, errors)
    if not read:  # nothing to score: say why, and leave no empty report behind
        why = "; ".join(errors[:5]) or "the files hold no run record"
        msg = f"no run record could be read from {', '.join(str(p) for p in paths)}: {why}"
        raise NotARecordError(msg)
    res = Results(read, errors, keep_superseded=keep_superseded)
    if methods is None:  # the study's extra methods (corrected variants) are listed, never ranked with it
        from uavcore.study.method import comparison_methods

        methods = comparison_methods(res.methods)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = ReportSummary(out_dir=out, runs=len(res), errors=errors)
    summary.tables.append(write_runs_csv(res.all_runs, out / "runs.csv"))
    tables = build_tables(res, alpha=alpha, agg=agg, methods=methods, n_boot=n_boot, seed=boot_seed)
    groups = [g for B in res.budgets for dv in res.dims
              if (g := anytime_group(res, dv, B, targets=targets)) is not None]
    any_tables = anytime_tables(groups, res, alpha=alpha, agg=agg, methods=methods, n_boot=n_boot, seed=boot_seed)
    tdir = out / "tables"
    tdir.mkdir(exist_ok=True)
    for t in tables + any_tables:
        for fmt in formats:
            p = tdir / f"{t.name}.{fmt}"
            p.write_text({"md": t.to_markdown, "csv": t.to_csv, "tex": t.to_latex}[fmt]())
            summary.tables.append(p)
    figs: list[Path] = []
    any_figs: list[Path] = []
    if figures and len(res.runs):
        from uavcore.plots import plot_cd_diagram, plot_ecdf, plot_fixed_budget, plot_rank_intervals

        fdir = Path(figures_dir) if figures_dir is not None else out / "figures"
        for B in res.budgets:
            p = _boxplots(res, B, fdir / f"boxplot_relerr_B{B}.png", agg)
            if p:
                figs.append(p)
            gb = [g for g in groups if g.B == B]
            if gb:
                p = fdir / f"fixed_budget_B{B}.png"
                plot_fixed_budget(gb, out=p, title=f"Fixed-budget convergence, B = {B}")
                any_figs.append(p)
                p = fdir / f"ecdf_B{B}.png"
                plot_ecdf(gb, out=p, title=f"Fixed-target ECDF over the relative-error targets, B = {B}")
                any_figs.append(p)
            for dv in res.dims:
                v = rank_view(res, dv, B, alpha=alpha, agg=agg, methods=methods, n_boot=n_boot, seed=boot_seed)
                if v is not None:
                    p = fdir / f"cd_DV{dv}_B{B}.png"
                    plot_cd_diagram(v.methods, v.ranks, v.cd, cd_groups(v.ranks, v.cd), out=p,
                                    title=f"Critical difference (Nemenyi, alpha = {alpha}), DV = {dv}, B = {B}, "
                                          f"{len(v.instances)} instances" if v.R == 1 else
                                          f"Critical difference with repeats (Mack-Skillings ranks, alpha = "
                                          f"{alpha}), DV = {dv}, B = {B}, {len(v.instances)} instances x {v.R} runs")
                    any_figs.append(p)
                    if v.intervals is not None:
                        p = fdir / f"rank_intervals_DV{dv}_B{B}.png"
                        plot_rank_intervals(v.methods, v.ranks, v.intervals.lo, v.intervals.hi, v.cd, out=p,
                                            title=f"Mean ranks with {v.intervals.level:.0%} bootstrap intervals, "
                                                  f"DV = {dv}, B = {B}, {len(v.instances)} instances x {v.R} runs")
                        any_figs.append(p)
                p = _convergence(res, dv, B, fdir / f"convergence_DV{dv}_B{B}.png", agg)
                if p:
                    figs.append(p)
        for i in res.instances[:max_trajectories]:
            p = _trajectories(res, i, fdir / f"paths_{i.replace('/', '_')}.png")
            if p:
                figs.append(p)
    summary.figures = figs + any_figs
    n_ok = sum(r.ok for r in res.runs)
    lines = ["# uavcore benchmark report", "",
             f"{len(res.runs)} sweep run(s) ({n_ok} finished, {len(res.runs) - n_ok} failed) of "
             f"{len(res.optimizers)} method(s) ({', '.join(res.optimizers)}) on {len(res.instances)} instance(s), "
             f"DV {res.dims}, B {res.budgets}"
             + (f"; {len(res.node_runs)} planner-node request(s), scored apart" if res.node_runs else "")
             + (f"; {len(res.rejected)} run(s) whose input was rejected (not optimizer failures)"
                if res.rejected else "") + ".", ""]
    views = [v for B in res.budgets for dv in res.dims
             if (v := rank_view(res, dv, B, alpha=alpha, agg=agg, methods=methods, n_boot=n_boot,
                                seed=boot_seed)) is not None and v.R > 1]
    if views:
        lines += ["## Rank confidence", "",
                  "Cells hold several runs: the Friedman ranks rank all runs of an instance together, each table "
                  f"gives a {1 - alpha:.0%} bootstrap interval per method (from {MIN_INTERVAL_INSTANCES} instances "
                  "on), and per (DV, B) "
                  "(docs/records-and-stats.md):",
                  ""] + [f"- DV = {v.dv}, B = {v.B}: {resolution_line(v, alpha)}" for v in views] + [""]
    lines += _revision_lines(res)
    lines += _nonfinite_lines(res.runs)
    lines += _superseded_lines(res, keep_superseded)
    lines += _stopped_early_lines(res)
    if res.other_problem:
        lines += ["Left out as runs of another problem than their cell's: "
                  + "; ".join(f"{n} record(s): {why}" for why, n in res.other_problem_counts().items()) + ".", ""]
    if errors:
        lines += ["Warnings (truncated files keep their complete runs; records of one run that differ are kept as "
                  "repeats):", ""] + [f"- {e}" for e in errors] + [""]
    for t in tables:
        lines += [t.to_markdown(), ""]
    if any_tables or any_figs:
        lines += ["## Anytime analysis", "",
                  "Fixed budget, fixed target (ECDF and ERT over relative-error targets "
                  + ", ".join(f"{t:g}" for t in targets) + ") and critical differences; relative errors are to "
                  "the best final cost any run reached on the instance (docs/records-and-stats.md).", ""]
        lines += [t.to_markdown() + "\n" for t in any_tables]
        lines += [f"![{p.stem}]({Path(os.path.relpath(p, out)).as_posix()})" for p in any_figs] + [""]
    if figs:
        lines += ["## Figures", ""] + [f"![{p.stem}]({Path(os.path.relpath(p, out)).as_posix()})" for p in figs] + [""]
    summary.report = out / "report.md"
    summary.report.write_text("\n".join(lines))
    return summary
