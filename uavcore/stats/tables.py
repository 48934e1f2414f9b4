"""The study's tables from run records (sweep and node records alike).

:class:`Results` indexes run records by (optimizer, instance, DV, B, repeat); the table
builders turn them into :class:`Table` objects (rendered as Markdown, CSV or LaTeX):

* :func:`summary_table` - per (DV, B): mean relative error, wins, Friedman rank,
  Wilcoxon vs the best-ranked method with Holm correction (and the Friedman test);
* :func:`improvement_table` - mean improvement (%) of the final cost when the budget grows,
  per method and threat density;
* :func:`variable_dimension_table` - which DV gives the best path per instance; relative
  error and wins per DV (over the best of all methods, or for one method);
  :func:`variable_dimension_by_method` - the same per method, one row each.

Which records count (upgrades of old records, dedup, superseded revisions, input rejections,
runs of another problem, early stops) is the study's admission (:mod:`uavcore.study.admission`);
``B`` is :func:`uavcore.study.admission.base_budget_of`.
"""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.records import RunRecord, read_runs
from uavcore.stats.core import (
    friedman_ranks,
    friedman_test,
    mean_relative_error,
    relative_error,
    wilcoxon_vs_best,
    wins,
)
from uavcore.stats.repeats import (
    MIN_INTERVAL_INSTANCES,
    friedman_ranks_repeats,
    friedman_test_repeats,
    rank_intervals,
)
from uavcore.study.admission import admit, base_budget_of, is_input_rejection, is_not_planned
from uavcore.study.method import Method
from uavcore.study.protocol import study_budget

__all__ = [
    "Results",
    "Table",
    "few_instances_note",
    "improvement_table",
    "node_table",
    "runtime_table",
    "summary_table",
    "variable_dimension_by_method",
    "variable_dimension_table",
]


def _n_threats(run: RunRecord) -> int | None:
    v = run.config.get("n_threats")
    if v is not None:
        return int(v)
    if run.instance_id.startswith("uav56-"):
        try:
            return 30 if int(run.instance_id.rsplit("/", 1)[1]) % 2 else 15
        except ValueError:
            return None
    return None


@dataclass
class Table:
    """A titled table: ``columns`` and ``rows`` (lists of cells), with notes under it."""

    title: str
    columns: list[str]
    rows: list[list[Any]]
    notes: list[str] = field(default_factory=list)
    name: str = "table"

    @staticmethod
    def _fmt(v: Any) -> str:
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, (float, np.floating)):
            f = float(v)
            if math.isnan(f):
                return "-"
            if math.isinf(f):
                return "inf" if f > 0 else "-inf"
            if f != 0 and (abs(f) < 1e-3 or abs(f) >= 1e6):
                return f"{f:.3e}"
            return f"{f:.4g}" if abs(f) < 10 else f"{f:.2f}"
        return str(v)

    def to_markdown(self) -> str:
        """GitHub-flavoured Markdown (title as a heading, notes as a list)."""
        lines = [f"### {self.title}", "", "| " + " | ".join(self.columns) + " |",
                 "|" + "|".join("---" for _ in self.columns) + "|"]
        lines += ["| " + " | ".join(self._fmt(v) for v in row) + " |" for row in self.rows]
        if self.notes:
            lines += [""] + [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"

    def to_csv(self) -> str:
        """CSV with a header row (full precision numbers)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for row in self.rows:
            w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])
        return buf.getvalue()

    def to_latex(self) -> str:
        """A ``booktabs`` tabular inside a table environment."""
        def esc(s: str) -> str:
            for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"),
                         ("|", r"\textbar{}"), ("$", r"\$")):
                s = s.replace(a, b)
            return s

        spec = "l" + "r" * (len(self.columns) - 1)
        lines = [r"\begin{table}[ht]", r"\centering", f"\\caption{{{esc(self.title)}}}",
                 f"\\begin{{tabular}}{{{spec}}}", r"\toprule",
                 " & ".join(esc(c) for c in self.columns) + r" \\", r"\midrule"]
        lines += [" & ".join(esc(self._fmt(v)) for v in row) + r" \\" for row in self.rows]
        lines += [r"\bottomrule", r"\end{tabular}"]
        for n in self.notes:
            lines.append(f"\\par\\footnotesize {esc(n)}")
        lines.append(r"\end{table}")
        return "\n".join(lines) + "\n"


class Results:
    """Run records indexed for scoring.

    * **Identity**: records are grouped by :func:`uavcore.records.key.run_key` (method label
      with its non-default options, instance, DV, budget, seed, repeat, source), never by
      ``run_id`` alone. Within one key: copies with the same content are one run (the same
      file scored twice); a finished (``ok``) record beats failed ones (a failed run retried
      with ``--retry-failed``); two finished records with **different** content are both kept
      (they become two repeats of the cell) and a warning naming both files is appended to
      :attr:`warnings`.
    * **Methods** are labels: ``DE`` and ``DE[pop_size=20]`` are different methods
      (:attr:`optimizers` lists the labels).
    * **Node requests** (``source == "node"``) are not sweep cells: they are kept in
      :attr:`node_runs` for their own table and never enter the per-(DV, B) statistics.
    * **Input rejections** (:func:`is_input_rejection`) are kept in :attr:`rejected` and are
      not optimizer failures.
    * **Older code**: records made by another revision of their optimizer than the registered
      one (:func:`uavcore.records.key.is_superseded`) are left out and kept in
      :attr:`superseded` (:meth:`superseded_counts` says which), unless ``keep_superseded``:
      then they are scored as methods of their own (``EBOwithCMAR@rev1``).
    * **Another problem**: a sweep record whose cost model differs from the one sweeps run
      (:class:`uavcore.model.options.ModelOptions` defaults), or whose instance content
      (``instance_digest``) is not the suite's instance of that id while other records of the
      id hold the suite's, solved another problem than its cell's: it is left out and kept in
      :attr:`other_problem` with the reason (:meth:`other_problem_counts`). The suite's instance
      is only loaded for an id recorded with several digests; several digests of a non-suite
      id give a warning.
    * **Stopped before the budget**: a finished sweep run that a wall-time limit (or a
      cancellation) ended before its evaluation budget is scored with the best cost it reached,
      as its method's result under that limit. Its cell then compares it with runs that had the
      whole budget, so such runs are listed in :attr:`stopped_early`
      (:meth:`stopped_early_counts`) and the report names them.

    Args:
        runs: the records.
        warnings: list that receives the duplicate-key warnings (also kept in :attr:`warnings`).
        keep_superseded: score records of older optimizer revisions as their own methods
            instead of leaving them out.
    """

    def __init__(self, runs: Iterable[RunRecord], warnings: list[str] | None = None, *,
                 keep_superseded: bool = False) -> None:
        adm = admit(runs, warnings, keep_superseded=keep_superseded)
        self.warnings: list[str] = adm.warnings
        self.superseded: list[RunRecord] = adm.superseded
        self.other_problem: list[tuple[RunRecord, str]] = adm.other_problem
        self.all_runs: list[RunRecord] = adm.all_runs
        self.node_runs: list[RunRecord] = adm.node_runs
        self.rejected: list[RunRecord] = adm.rejected
        self.runs: list[RunRecord] = adm.runs
        self.stopped_early: list[RunRecord] = adm.stopped_early
        self._cells: dict[tuple[str, str, int, int], list[RunRecord]] = defaultdict(list)
        for r in self.runs:
            self._cells[(self.method(r), r.instance_id, r.n_waypoints, base_budget_of(r))].append(r)
        self.optimizers: list[str] = sorted({self.method(r) for r in self.runs})
        self.instances: list[str] = sorted({r.instance_id for r in self.runs})
        self.dims: list[int] = sorted({r.n_waypoints for r in self.runs})
        self.budgets: list[int] = sorted({base_budget_of(r) for r in self.runs})

    @staticmethod
    def method(run: RunRecord) -> str:
        """The method label of a run (``DE``, ``DE[pop_size=20]``; ``DE@rev1`` for older code)."""
        return Method.of_record(run).label

    def other_problem_counts(self) -> dict[str, int]:
        """Records left out as runs of another problem: ``reason -> count``."""
        out: dict[str, int] = {}
        for _, why in self.other_problem:
            out[why] = out.get(why, 0) + 1
        return dict(sorted(out.items()))

    def stopped_early_counts(self) -> dict[str, tuple[int, float]]:
        """Scored runs that a wall-time limit or a cancellation stopped before their budget:
        ``label -> (runs, median share of the budget they used)``."""
        by: dict[str, list[float]] = {}
        for r in self.stopped_early:
            by.setdefault(self.method(r), []).append(r.nfev / r.budget if r.budget else math.nan)
        return {m: (len(v), float(np.median(v))) for m, v in sorted(by.items())}

    def superseded_counts(self) -> dict[str, int]:
        """Records left out as older code: ``{"EBOwithCMAR@rev1": 224, ...}`` (label -> count)."""
        out: dict[str, int] = {}
        for r in self.superseded:
            m = self.method(r)
            out[m] = out.get(m, 0) + 1
        return dict(sorted(out.items()))

    @property
    def methods(self) -> list[str]:
        """The method labels of the sweep runs (same as :attr:`optimizers`)."""
        return self.optimizers

    @classmethod
    def load(cls, paths: str | Path | Sequence[str | Path], errors: list[str] | None = None, *,
             keep_superseded: bool = False) -> Results:
        """Records of every ``.mcap`` file under the given files/folders."""
        if isinstance(paths, (str, Path)):
            paths = [paths]
        runs: list[RunRecord] = []
        for p in paths:
            runs += read_runs(p, errors)
        return cls(runs, errors, keep_superseded=keep_superseded)

    def __len__(self) -> int:
        return len(self.all_runs)

    def cell(self, optimizer: str, instance: str, dv: int, B: int) -> list[RunRecord]:
        """The runs (all repeats) of one cell."""
        return list(self._cells.get((optimizer, instance, dv, B), []))

    def value(self, optimizer: str, instance: str, dv: int, B: int, agg: str = "mean") -> float:
        """Aggregated final cost of a cell over its repeats (``nan`` if it has no runs;
        a failed run counts as ``+inf``)."""
        runs = self.cell(optimizer, instance, dv, B)
        if not runs:
            return math.nan
        f = np.array([r.f if r.ok else math.inf for r in runs])
        if agg == "mean":
            return float(np.mean(f))
        if agg == "median":
            return float(np.median(f))
        if agg == "min":
            return float(np.min(f))
        msg = f"agg must be 'mean', 'median' or 'min', got {agg!r}"
        raise ValueError(msg)

    def matrix(self, dv: int, B: int, methods: Sequence[str] | None = None, agg: str = "mean",
               instances: Sequence[str] | None = None) -> tuple[np.ndarray, list[str], list[str], list[str]]:
        """``(F, instances, methods, dropped)``: ``F[instance, method]`` for one (DV, B).

        Instances missing a run of any method are dropped (listed in ``dropped``).
        """
        methods = list(methods) if methods is not None else [
            m for m in self.optimizers if any(k[0] == m and k[2] == dv and k[3] == B for k in self._cells)]
        inst_all = list(instances) if instances is not None else self.instances
        rows, kept, dropped = [], [], []
        if not methods:
            return np.empty((0, 0)), [], [], []
        for i in inst_all:
            row = [self.value(m, i, dv, B, agg) for m in methods]
            if any(math.isnan(v) for v in row):
                if any(not math.isnan(v) for v in row):
                    dropped.append(i)
                continue
            rows.append(row)
            kept.append(i)
        F = np.array(rows, dtype=np.float64).reshape(len(rows), len(methods))
        return F, kept, methods, dropped

    def cube(self, dv: int, B: int, methods: Sequence[str], instances: Sequence[str]) -> tuple[np.ndarray, bool]:
        """``(Y, unequal)``: final costs ``Y[instance, method, run]`` (``+inf`` for a failed run).

        The number of runs is the smallest over the cells; a cell with more keeps its first ones
        by repeat (``unequal`` is then True).
        """
        cells = [[sorted(self.cell(m, i, dv, B), key=lambda r: (int(r.config.get("repeat", 0)), str(r.seed)))
                  for m in methods] for i in instances]
        sizes = [len(c) for row in cells for c in row]
        R = min(sizes) if sizes else 0
        Y = np.array([[[r.f if r.ok else math.inf for r in c[:R]] for c in row] for row in cells],
                     dtype=np.float64).reshape(len(instances), len(methods), R)
        return Y, bool(sizes) and max(sizes) != R


def summary_table(res: Results, dv: int, B: int, alpha: float = 0.05, agg: str = "mean",
                  methods: Sequence[str] | None = None, *, n_boot: int = 2000, seed: int = 0,
                  level: float = 0.95) -> Table:
    """Mean relative error, wins, Friedman rank and Wilcoxon/Holm vs the best, for one (DV, B).

    ``methods`` names the methods of the comparison (default: every method of the cell); the
    others with runs here are listed as extra rows under it (their relative error to the
    comparison's best per instance, negative when better), never ranked or tested with it.
    With several runs per cell the ranks are those of :mod:`uavcore.stats.repeats` (all runs of
    an instance ranked together) with a ``level`` bootstrap interval per method (``n_boot``
    resamples of the instances, ``seed``); with one run per cell the table is the one-run table.
    """
    present = res.matrix(dv, B, agg=agg, instances=[])[2]
    comp = [m for m in present if methods is None or m in set(methods)]
    extras = [m for m in present if m not in set(comp)]
    F, inst, comp, dropped = res.matrix(dv, B, methods=comp, agg=agg)
    title = f"DV = {dv}, B = {B} (budget {study_budget(dv, B)} evaluations): {len(inst)} instances"
    Y, unequal = res.cube(dv, B, comp, inst)
    R = Y.shape[2] if F.size else 1
    cols = ["method", "mean rel. error", "wins", "Friedman rank"] + (
        [f"rank {level:.0%} interval"] if R > 1 else []) + ["Wilcoxon p", "Holm p", "significant",
                                                           "feasible runs", "failed runs"]
    notes: list[str] = []
    name = f"summary_DV{dv}_B{B}"
    if F.size == 0:
        return Table(title, cols, [], ["no instance has runs of every method"], name=name)
    mre = mean_relative_error(F)
    w = wins(F)
    ri = (rank_intervals(Y, n_boot=n_boot, seed=seed, level=level)
          if R > 1 and len(inst) >= MIN_INTERVAL_INSTANCES else None)
    ranks = friedman_ranks(F) if R == 1 else friedman_ranks_repeats(Y)
    wil = {r.method: r for r in wilcoxon_vs_best(F, alpha)} if len(comp) >= 2 else {}
    best = int(np.argmin(ranks))

    def counts(m: str) -> list[Any]:
        runs = [r for i in inst for r in res.cell(m, i, dv, B)]
        return [f"{sum(1 for r in runs if r.ok and r.feasible)}/{len(runs)}", sum(1 for r in runs if not r.ok)]

    rows = []
    for j, m in enumerate(comp):
        if j == best:
            p = ph = math.nan
            sig = "(best)"
        else:
            p, ph = wil[j].pvalue, wil[j].pvalue_holm
            sig = ("yes" if wil[j].reject else "no")
        ci = [f"{ri.lo[j]:.2f} .. {ri.hi[j]:.2f}" if ri is not None else "-"] if R > 1 else []
        rows.append([m, float(mre[j]), int(w[j]), float(ranks[j]), *ci, p, ph, sig, *counts(m)])
    if extras:
        ref = F.min(axis=1)
        for m in extras:
            col = np.array([res.value(m, i, dv, B, agg) for i in inst])
            keep = ~np.isnan(col) & np.isfinite(ref)
            scale = np.where(ref == 0.0, 1.0, np.abs(ref))
            with np.errstate(invalid="ignore"):
                rel = (col - ref) / scale
            rel = rel[keep & ~np.isnan(rel)]
            rows.append([m, float(np.mean(rel)) if rel.size else math.nan, "-", "-", *(["-"] if R > 1 else []),
                         math.nan, math.nan, "(extra)", *counts(m)])
        notes.append(f"Extra rows ({', '.join(extras)}): not part of the comparison of the {len(comp)} methods "
                     "above, so not ranked or tested with them; their relative error is to the comparison's best "
                     "per instance (negative: better than every method of the comparison).")
    if len(comp) >= 3 and len(inst) >= 2:
        ft = friedman_test_repeats(Y) if R > 1 else friedman_test(F)
        if R > 1:
            notes.append(f"Friedman test with {R} runs per cell (Mack-Skillings): chi2 = {ft.statistic:.4f} "
                         f"(df {ft.k - 1}), p = {ft.pvalue:.4g}.")
        elif ft.unanimous:
            notes.append(f"Friedman test: chi2 = {ft.statistic:.4f} (df {ft.k - 1}), p = {ft.pvalue:.4g}; all "
                         f"{ft.n} instances rank the methods identically, so the Iman-Davenport F is undefined "
                         "(its denominator is zero) and is not reported.")
        else:
            notes.append(f"Friedman test: chi2 = {ft.statistic:.4f} (df {ft.k - 1}), p = {ft.pvalue:.4g}; "
                         f"Iman-Davenport F = {ft.iman_davenport:.4f}, p = {ft.iman_davenport_pvalue:.4g}")
    if R > 1:
        notes.append(f"Ranks from {R} runs per cell: on each instance all {len(comp) * R} runs are ranked together, "
                     f"each method's mean rank mapped onto 1..{len(comp)} (the mean one-run rank over all ways of "
                     f"picking one run per method); rank interval: {level:.0%} expanded percentile bootstrap over "
                     f"the instances ({n_boot} resamples, seed {seed})"
                     + ("." if ri is not None else f", given from {MIN_INTERVAL_INSTANCES} instances on "
                        f"(here {len(inst)})."))
        if unequal:
            notes.append(f"Cells hold unequal numbers of runs: each uses its first {R} by repeat.")
    else:
        notes.append("One run per cell: the run-to-run spread of the ranks is not measured, so no rank interval "
                     "is given (a grid with repeats, `uav-bench sweep -r`, gives one).")
    few = few_instances_note(len(inst), alpha)
    if few:
        notes.append(few)
    notes.append(f"Relative error to the best value per instance over these methods; costs are the {agg} over "
                 f"repeats; Wilcoxon signed-rank vs {comp[best]} (best Friedman rank), Holm-adjusted, "
                 f"alpha = {alpha}.")
    if dropped:
        notes.append(f"{len(dropped)} instance(s) dropped for missing runs: {', '.join(dropped[:8])}"
                     + (" ..." if len(dropped) > 8 else ""))
    return Table(title, cols, rows, notes, name=name)


def few_instances_note(n: int, alpha: float) -> str | None:
    """A note when ``n`` paired instances are too few for any two-sided Wilcoxon test to reach ``alpha``.

    With ``n`` non-zero paired differences the smallest attainable two-sided exact p-value is
    ``2 / 2**n`` (all differences of one sign), e.g. 0.125 for 4 instances, 0.0625 for 5.
    """
    if n < 1:
        return None
    pmin = 2.0 / 2.0**n
    if pmin <= alpha:
        return None
    return (f"Only {n} instance(s): the smallest two-sided Wilcoxon p-value attainable is 2/2^{n} = {pmin:.4g} > "
            f"alpha = {alpha}, so no method can be found significantly different here (more instances are needed).")


def improvement_table(res: Results, agg: str = "mean") -> Table:
    """Mean improvement (%) of the final cost from each budget to the next, per method and threat density.

    For a method, density and budget pair ``B1 -> B2``: the mean over instances and DVs (with
    runs at both budgets, finite costs) of ``100 (f(B1) - f(B2)) / f(B1)``.
    """
    pairs = list(zip(res.budgets[:-1], res.budgets[1:]))
    cols = ["method", "threats"] + [f"B {a} -> {b} (%)" for a, b in pairs]
    rows = []
    dens: dict[str, int | None] = {}
    for r in res.runs:
        dens.setdefault(r.instance_id, _n_threats(r))
    groups = sorted({d for d in dens.values() if d is not None})
    for m in res.optimizers:
        for g in [*groups, None]:
            label = "all" if g is None else str(g)
            row: list[Any] = [m, label]
            for a, b in pairs:
                vals = []
                for i in res.instances:
                    if g is not None and dens.get(i) != g:
                        continue
                    for d in res.dims:
                        fa, fb = res.value(m, i, d, a, agg), res.value(m, i, d, b, agg)
                        if math.isfinite(fa) and math.isfinite(fb) and fa != 0:
                            vals.append(100.0 * (fa - fb) / abs(fa))
                row.append(float(np.mean(vals)) if vals else math.nan)
            rows.append(row)
    notes = ["Positive values: the larger budget found cheaper paths (mean over instances and DVs)."]
    if not pairs:
        notes.append("Only one budget in the records: no improvement to report.")
    return Table("Improvement of the final cost when the budget grows", cols, rows, notes, name="improvement")


def runtime_table(res: Results, B: int) -> Table:
    """Where a sweep's time went at base budget ``B``: per method and DV, the median run time
    of a run (seconds, **without Numba compilation**) and the ratio of its runs' total run time
    to their total time inside the cost (``kernel_time``; 1.0 = the method costs nothing beside
    its evaluations), from the records; and the compilation, reported apart.

    The run time is ``wall_time - compile_time``: a process's first run of an optimizer compiles
    its kernels (or loads them from Numba's cache), which is not the method's cost per run
    (:mod:`uavcore.optim.jit`). Records written before records carried ``compile_time`` count
    their compilation as run time (the notes say how many). Wall times depend on the machine and
    on what else ran on it, so compare the ratios, which a shared machine moves much less than
    the seconds.
    """
    dims = res.dims
    cols = ["method", *[f"DV {d}: s / run" for d in dims], *[f"DV {d}: run / kernel" for d in dims],
            "compile s (all runs)", "runs"]
    rows: list[list[Any]] = []
    unmeasured = 0
    for m in res.optimizers:
        med, ratio, n, comp = [], [], 0, 0.0
        for d in dims:
            runs = [r for i in res.instances for r in res.cell(m, i, d, B) if r.ok]
            n += len(runs)
            unmeasured += sum(r.compile_time is None for r in runs)
            own = [max(0.0, r.wall_time - (r.compile_time or 0.0)) for r in runs]
            comp += sum(r.compile_time or 0.0 for r in runs)
            kern = sum(r.kernel_time for r in runs)
            med.append(float(np.median(own)) if runs else math.nan)
            ratio.append(sum(own) / kern if kern > 0 else math.nan)
        if n:
            rows.append([m, *med, *ratio, comp, n])
    notes = ["Run time is wall time without Numba compilation (compiling, or loading compiled code from the cache, "
             "on a process's first run of an optimizer), measured per run and reported apart in 'compile s (all "
             "runs)'. Median run time of one run and (sum of run times) / (sum of times inside the cost, also "
             "without compilation) over the method's runs at that DV, as recorded (machine load included: compare "
             "the ratios).",
             "For NM and exact SPSO, whose loops run compiled around the cost, the time inside the cost is the "
             "whole compiled loop, so their ratio is close to 1 by construction; likewise the compiled local "
             "searches of BIRMIN and EBOwithCMAR count as cost time."]
    if unmeasured:
        notes.append(f"{unmeasured} run(s) were recorded before records carried their compilation time: their "
                     "run time includes it.")
    return Table(f"Run time per method, B = {B}", cols, rows, notes, name=f"runtime_B{B}")


def variable_dimension_table(res: Results, B: int, method: str | None = None, agg: str = "mean") -> tuple[Table, Table]:
    """The variable-dimension analysis for one B.

    For every instance and DV, the cost of the best path found at that DV (by ``method``, or by
    the best of all methods when ``method`` is None); then per DV the mean relative error to
    the best over all DVs and the number of wins, and per instance the DV that gave the best path.

    Returns:
        ``(per_dv, per_instance)`` tables.
    """
    methods = [method] if method is not None else res.optimizers
    dims = res.dims
    rows, kept = [], []
    for i in res.instances:
        row = []
        for d in dims:
            vals = [res.value(m, i, d, B, agg) for m in methods]
            vals = [v for v in vals if not math.isnan(v)]
            row.append(min(vals) if vals else math.nan)
        if any(math.isnan(v) for v in row):
            continue
        rows.append(row)
        kept.append(i)
    who = method or "best of all methods"
    name = f"vd_B{B}" + (f"_{method}" if method else "")
    if not rows:
        empty = Table(f"Variable dimension, B = {B} ({who})", ["DV", "mean rel. error", "wins"], [],
                      ["no instance has runs at every DV"], name=name)
        return empty, Table(f"Best DV per instance, B = {B} ({who})", ["instance", "best DV"], [], name=name + "_inst")
    F = np.array(rows)
    mre = mean_relative_error(F)
    w = wins(F)
    per_dv = Table(f"Variable dimension, B = {B} ({who}): {len(kept)} instances",
                   ["DV", "mean rel. error", "wins"],
                   [[d, float(mre[k]), int(w[k])] for k, d in enumerate(dims)],
                   ["Relative error to the best path over all DVs per instance; ties all win."], name=name)
    R = relative_error(F)
    inst_rows = []
    for r, i in enumerate(kept):
        k = int(np.argmin(F[r]))
        inst_rows.append([i, dims[k], float(F[r, k])] + [float(R[r, c]) for c in range(len(dims))])
    per_inst = Table(f"Best DV per instance, B = {B} ({who})",
                     ["instance", "best DV", "best cost"] + [f"rel. err DV{d}" for d in dims], inst_rows,
                     name=name + "_inst")
    return per_dv, per_inst


def variable_dimension_by_method(res: Results, B: int, agg: str = "mean") -> Table:
    """Per method: at which DV its own best path was found, over the instances.

    For each method, the instances with runs at every DV; per DV the mean relative error of the
    method's cost at that DV to its best over all DVs, and the wins (ties all win).
    """
    dims = res.dims
    cols = ["method", "instances"] + [f"rel. err DV{d}" for d in dims] + [f"wins DV{d}" for d in dims]
    rows: list[list[Any]] = []
    for m in res.optimizers:
        F = []
        for i in res.instances:
            row = [res.value(m, i, d, B, agg) for d in dims]
            if not any(math.isnan(v) for v in row):
                F.append(row)
        if not F:
            continue
        A = np.array(F)
        mre, w = mean_relative_error(A), wins(A)
        rows.append([m, len(F), *[float(v) for v in mre], *[int(v) for v in w]])
    return Table(f"Variable dimension per method, B = {B}", cols, rows,
                 ["Each method's cost at a DV relative to its own best over all DVs, per instance."],
                 name=f"vd_by_method_B{B}")


def node_table(res: Results) -> Table:
    """The planner-node requests, one row per method (own table: requests are not sweep cells).

    Node requests have their own start/goal each, so they are not compared across methods by
    rank tests; the table counts what happened. Input rejections (a goal inside a threat or
    outside the altitude band, a start outside the map, ...) and requests not planned (superseded,
    cancelled, queue full, node not active) are counted apart from optimizer failures.
    """
    cols = ["method", "requests", "planned", "input rejections", "not planned", "optimizer failures",
            "feasible paths", "median cost", "median planning time (s)", "instances"]
    by: dict[str, list[RunRecord]] = defaultdict(list)
    for r in res.node_runs:
        by[Results.method(r)].append(r)
    rows: list[list[Any]] = []
    for m in sorted(by):
        runs = by[m]
        ok = [r for r in runs if r.ok]
        rej = [r for r in runs if is_input_rejection(r)]
        skipped = [r for r in runs if is_not_planned(r)]
        fail = len(runs) - len(ok) - len(rej) - len(skipped)
        feas = sum(1 for r in ok if r.feasible)
        rows.append([m, len(runs), len(ok), len(rej), len(skipped), fail, f"{feas}/{len(ok)}",
                     float(np.median([r.f for r in ok])) if ok else math.nan,
                     float(np.median([r.wall_time for r in ok])) if ok else math.nan,
                     ", ".join(sorted({r.instance_id for r in runs}))])
    notes = ["Planner-node requests (each with its own start and goal), scored apart from the sweep cells; "
             "input rejections are requests the node refused before planning (a pose off the map, in a threat or "
             "outside the altitude band, ...), 'not planned' those superseded by a newer goal, cancelled, or refused "
             "while the node was busy or inactive: neither is an optimizer failure."]
    return Table("Planner-node requests", cols, rows, notes, name="node_requests")
