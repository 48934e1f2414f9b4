"""A small, regenerable results table: median best cost of every registered optimizer.

:func:`run_results_table` runs each optimizer (all registered ones: the study's twelve
plus the uniform random-search baseline ``RS``) on a few suite instances at one DV and
one base budget ``B`` (budget ``3·DV·B`` evaluations, as in the study), over several
seeds, and :meth:`ResultsTable.to_markdown` renders the medians with, per optimizer, the
number of instances on which its median beats RS's median. ``uav-bench results``
(:mod:`uavcore.cli.cmd_results`) writes it to ``docs/results-dv5.md``.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from uavcore.errors import InvalidOptionError

__all__ = ["DEFAULT_INSTANCES", "ResultsTable", "run_results_table", "BASELINE"]

DEFAULT_INSTANCES: tuple[int, ...] = (2, 10, 20)
"""Three 15-threat instances on three different terrains (1, 5 and 10)."""

BASELINE = "RS"


@dataclass
class ResultsTable:
    """Median best costs ``medians[optimizer][instance]`` and the run settings.

    Attributes:
        instances: suite indices; n_waypoints: DV; base: B (budget = 3·DV·B).
        seeds: the seeds run for every (optimizer, instance).
        values: all best costs ``values[optimizer][instance] -> [len(seeds)]``.
        wall: seconds per optimizer (sum over its runs).
        elapsed: seconds for the whole table.
    """

    instances: tuple[int, ...]
    n_waypoints: int
    base: int
    seeds: tuple[int, ...]
    values: dict[str, dict[int, list[float]]] = field(default_factory=dict)
    wall: dict[str, float] = field(default_factory=dict)
    elapsed: float = 0.0

    @property
    def budget(self) -> int:
        """Evaluations per run (``3·DV·B``)."""
        return 3 * self.n_waypoints * self.base

    def median(self, name: str, inst: int) -> float:
        """Median best cost of ``name`` on instance ``inst``."""
        return float(np.median(self.values[name][inst]))

    def wins_over_baseline(self, name: str) -> int:
        """Instances on which the median of ``name`` is below the median of RS."""
        return sum(self.median(name, i) < self.median(BASELINE, i) for i in self.instances)

    def to_markdown(self) -> str:
        """The table as Markdown (one row per optimizer, best median per column in bold)."""
        from uavcore.suite import instance_id

        names = list(self.values)
        head = ["optimizer"] + [f"{instance_id(i)}" for i in self.instances] + ["beats RS", "wall s"]
        lines = [
            f"# Results: DV = {self.n_waypoints}, B = {self.base:g} (budget {self.budget} evaluations)",
            "",
            f"Median best cost over {len(self.seeds)} seeds ({', '.join(map(str, self.seeds))}) of every "
            f"registered optimizer on {len(self.instances)} suite instances; lower is better, a value >= 10000 (J_pen) means "
            "the best path still crosses a threat. \"beats RS\" counts the instances on which the median is "
            "below uniform random search's median with the same budget; \"wall s\" sums the runs' wall "
            "times on the generating machine. Regenerate with "
            "`uav-bench results` (see docs/optimizers-ii.md).",
            "",
            "| " + " | ".join(head) + " |",
            "|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|",
        ]
        best = {i: min(self.median(n, i) for n in names) for i in self.instances}
        for n in names:
            cells = []
            for i in self.instances:
                m = self.median(n, i)
                s = f"{m:.1f}"
                cells.append(f"**{s}**" if m == best[i] else s)
            wins = "-" if n == BASELINE else f"{self.wins_over_baseline(n)}/{len(self.instances)}"
            lines.append(f"| {n} | " + " | ".join(cells) + f" | {wins} | {self.wall.get(n, 0.0):.1f} |")
        lines += ["", f"Generated in {self.elapsed:.0f} s on {platform.machine()} with Python "
                      f"{platform.python_version()} (numpy {np.__version__})."]
        return "\n".join(lines) + "\n"


def _one(args: tuple[str, int, int, int, int]) -> tuple[str, int, int, float, float]:
    from uavcore.model.problem import Problem
    from uavcore.optim.registry import minimize
    from uavcore.suite import load_instance

    name, inst, dv, budget, seed = args
    prob = Problem(load_instance(inst), dv)
    t = time.perf_counter()
    res = minimize(prob, name, budget=budget, seed=seed)
    return name, inst, seed, float(res.f), time.perf_counter() - t


def run_results_table(instances: Sequence[int] = DEFAULT_INSTANCES, *, n_waypoints: int = 5, base: int = 1000,
                      seeds: Sequence[int] = (0, 1, 2, 3, 4), optimizers: Sequence[str] | None = None,
                      workers: int = 1, progress: Callable[[int, int], None] | None = None) -> ResultsTable:
    """Run the table's grid and return the :class:`ResultsTable`.

    Args:
        instances: suite indices (0..55).
        n_waypoints: DV.
        base: base budget B (budget ``3·DV·B``).
        seeds: seeds per (optimizer, instance).
        optimizers: names (default: every registered optimizer, RS included); RS is added
            when missing since the table compares against it.
        workers: processes (1: in this process).
        progress: optional ``progress(done, total)`` callback.

    Raises:
        InvalidOptionError: empty instance/seed lists, bad DV/B, or unknown names.
    """
    from uavcore.optim.registry import OPTIMIZERS, study_optimizers

    if not instances or not seeds:
        msg = "results table needs at least one instance and one seed"
        raise InvalidOptionError(msg)
    if n_waypoints < 1 or base < 1 or workers < 1:
        msg = f"n_waypoints, base and workers must be >= 1, got {n_waypoints}, {base}, {workers}"
        raise InvalidOptionError(msg)
    names = [OPTIMIZERS[n].name for n in optimizers] if optimizers else study_optimizers()
    names = [n for n in names if n != BASELINE] + [BASELINE]
    table = ResultsTable(tuple(int(i) for i in instances), int(n_waypoints), int(base), tuple(int(s) for s in seeds))
    for n in names:
        table.values[n] = {i: [np.nan] * len(table.seeds) for i in table.instances}
        table.wall[n] = 0.0
    tasks = [(n, i, table.n_waypoints, table.budget, s) for n in names for i in table.instances for s in table.seeds]
    t0 = time.perf_counter()
    seed_pos = {s: k for k, s in enumerate(table.seeds)}
    if workers == 1:
        _one((names[0], table.instances[0], table.n_waypoints, 10, 0))  # JIT warm-up / instance cache, untimed
        results = map(_one, tasks)
        pool = None
    else:
        pool = ProcessPoolExecutor(max_workers=workers)
        results = pool.map(_one, tasks)
    try:
        for k, (n, i, s, f, w) in enumerate(results, 1):
            table.values[n][i][seed_pos[s]] = f
            table.wall[n] += w
            if progress is not None:
                progress(k, len(tasks))
    finally:
        if pool is not None:
            pool.shutdown()
    table.elapsed = time.perf_counter() - t0
    return table
