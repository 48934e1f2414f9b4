"""A small, regenerable results table: median best cost of every registered optimizer.

:func:`run_results_table` runs each optimizer (all registered ones: the study's twelve
plus the uniform random-search baseline ``RS``) on a few suite instances at one DV and
one base budget ``B`` (budget ``3·DV·B`` evaluations, as in the study), over several
seeds, and :meth:`ResultsTable.to_markdown` renders the medians with, per optimizer, the
number of instances on which its median beats RS's median. Optionally the same comparison
is counted over a wider instance set (``wins_over``, e.g. the whole suite), so that a
verdict does not hang on the three instances shown. Deterministic optimizers (registry
metadata: BIRMIN, I-DTC-GL) are run once per instance, their result standing for every
seed. ``uav-bench results`` (:mod:`uavcore.cli.cmd_results`) writes it to
``docs/results-dv5.md``.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from uavcore.errors import InvalidOptionError
from uavcore.study.protocol import study_budget

__all__ = ["BASELINE", "DEFAULT_INSTANCES", "ResultsTable", "run_results_table"]

DEFAULT_INSTANCES: tuple[int, ...] = (2, 10, 20)
"""Three 15-threat instances on three different terrains (1, 5 and 10)."""

BASELINE = "RS"


@dataclass
class ResultsTable:
    """Median best costs ``medians[optimizer][instance]`` and the run settings.

    Attributes:
        instances: suite indices shown as columns; n_waypoints: DV; base: B (budget = 3·DV·B).
        seeds: the seeds run for every (optimizer, instance).
        wins_over: instances of the wider "beats RS" count (empty: none).
        values: all best costs ``values[optimizer][instance] -> [len(seeds)]`` (instances of
            both sets).
        wall: seconds per optimizer (sum over the runs it made); runs: how many.
        elapsed: seconds for the whole table.
    """

    instances: tuple[int, ...]
    n_waypoints: int
    base: int
    seeds: tuple[int, ...]
    wins_over: tuple[int, ...] = ()
    values: dict[str, dict[int, list[float]]] = field(default_factory=dict)
    wall: dict[str, float] = field(default_factory=dict)
    runs: dict[str, int] = field(default_factory=dict)
    elapsed: float = 0.0

    @property
    def budget(self) -> int:
        """Evaluations per run (``3·DV·B``)."""
        return study_budget(self.n_waypoints, self.base)

    def median(self, name: str, inst: int) -> float:
        """Median best cost of ``name`` on instance ``inst``."""
        return float(np.median(self.values[name][inst]))

    def wins_over_baseline(self, name: str, instances: Sequence[int] | None = None) -> int:
        """Instances (default: the shown ones) on which the median of ``name`` is below RS's."""
        insts = self.instances if instances is None else instances
        return sum(self.median(name, i) < self.median(BASELINE, i) for i in insts)

    def command(self) -> str:
        """How to regenerate this table: the ``uav-bench results`` command line (or, for
        seeds other than ``0..N-1``, which the command cannot express, the API call)."""
        from uavcore.optim.registry import study_optimizers
        from uavcore.suite import N_INSTANCES

        names = [n for n in self.values if n != BASELINE]
        wide = ("all" if self.wins_over == tuple(range(N_INSTANCES))
                else (",".join(map(str, self.wins_over)) if self.wins_over else "none"))
        if self.seeds != tuple(range(len(self.seeds))):
            return (f"run_results_table({list(self.instances)}, n_waypoints={self.n_waypoints}, base={self.base}, "
                    f"seeds={self.seeds}, optimizers={names}, wins_over={list(self.wins_over)})")
        cmd = (f"uav-bench results --instances {','.join(map(str, self.instances))} --dv {self.n_waypoints} "
               f"--base {self.base} --seeds {len(self.seeds)} --wins-on {wide}")
        if sorted(names) != sorted(study_optimizers()):
            cmd += f" --optimizers {','.join(names)}"
        return cmd

    def seconds_per_run(self, name: str) -> float:
        """Mean wall time of one run of ``name`` (0 when it made none)."""
        return self.wall.get(name, 0.0) / max(self.runs.get(name, 0), 1)

    @staticmethod
    def _which_code(names: Sequence[str]) -> str:
        """Which configuration and code revision made the rows (``uav-bench optimizers``)."""
        from uavcore.optim.registry import OPTIMIZERS

        revs = ", ".join(f"{n} {OPTIMIZERS[n].revision}" for n in names if n in OPTIMIZERS)
        return ("Each optimizer runs with its defaults: the corrected algorithms the node uses, not the "
                "study preset that the grid pages run (`uav-bench sweep -a study`). Code revision of each "
                f"row (`uav-bench optimizers`): {revs}.")

    def to_markdown(self) -> str:
        """The table as Markdown (one row per optimizer, best median per column in bold)."""
        from uavcore.suite import instance_id

        names = list(self.values)
        wide = len(self.wins_over)
        head = (["optimizer"] + [f"{instance_id(i)}" for i in self.instances] + ["beats RS"]
                + ([f"beats RS on {wide}"] if wide else []) + ["s / run"])
        lines = [
            f"# Results: DV = {self.n_waypoints}, B = {self.base:g} (budget {self.budget} evaluations)",
            "",
            f"Median best cost over {len(self.seeds)} seeds ({', '.join(map(str, self.seeds))}) of "
            f"{len(names) - 1} optimizers and uniform random search (RS) on {len(self.instances)} suite "
            f"instances; lower is better. A value >= 10000 (J_pen) mostly means that the best path "
            "crosses a threat, but a long collision-free detour can cost that much too: feasibility is "
            "the counted collisions, not this threshold (docs/cost-model.md). \"beats RS\" counts the "
            "instances on which the median is "
            "below uniform random search's median with the same budget; \"s / run\" is the mean wall time "
            "of one run on the generating machine. Regenerate with "
            f"`{self.command()}` (see docs/optimizers-ii.md).",
            "",
        ]
        lines += [self._which_code(names), ""]
        if wide:
            lines += [
                f"\"beats RS on {wide}\" makes the same comparison (medians over the same seeds) on {wide} "
                f"instances ({_span(self.wins_over)}), so that a verdict does not hang on the three shown. "
                "Deterministic optimizers are run once per instance.",
                "",
            ]
        lines += [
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
            if wide:
                wins += " | " + ("-" if n == BASELINE else f"{self.wins_over_baseline(n, self.wins_over)}/{wide}")
            lines.append(f"| {n} | " + " | ".join(cells) + f" | {wins} | {self.seconds_per_run(n):.3f} |")
        lines += ["", f"Generated in {self.elapsed:.0f} s on {platform.machine()} with Python "
                      f"{platform.python_version()} (numpy {np.__version__})."]
        return "\n".join(lines) + "\n"


def _span(insts: Sequence[int]) -> str:
    """``"0-55"`` for a contiguous range, else the comma-separated indices."""
    v = sorted(insts)
    if v == list(range(v[0], v[-1] + 1)) and len(v) > 2:
        return f"suite indices {v[0]}-{v[-1]}"
    return "suite indices " + ", ".join(map(str, v))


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
                      wins_over: Sequence[int] = (), workers: int = 1,
                      progress: Callable[[int, int], None] | None = None) -> ResultsTable:
    """Run the table's grid and return the :class:`ResultsTable`.

    Args:
        instances: suite indices (0..55).
        n_waypoints: DV.
        base: base budget B (budget ``3·DV·B``).
        seeds: seeds per (optimizer, instance).
        optimizers: names (default: the study's twelve and RS); RS is added when missing
            since the table compares against it.
        wins_over: more instances for the wider "beats RS" count (run with the same seeds).
        workers: processes (1: in this process).
        progress: optional ``progress(done, total)`` callback.

    Raises:
        InvalidOptionError: empty instance/seed lists, bad DV/B, instance indices outside the
            suite, or unknown names.
    """
    from uavcore.optim.registry import OPTIMIZERS, study_optimizers
    from uavcore.suite import N_INSTANCES

    if not instances or not seeds:
        msg = "results table needs at least one instance and one seed"
        raise InvalidOptionError(msg)
    if n_waypoints < 1 or base < 1 or workers < 1:
        msg = f"n_waypoints, base and workers must be >= 1, got {n_waypoints}, {base}, {workers}"
        raise InvalidOptionError(msg)
    bad = sorted({int(i) for i in (*instances, *wins_over)} - set(range(N_INSTANCES)))
    if bad:
        msg = f"instance indices must be in 0..{N_INSTANCES - 1}, got {', '.join(map(str, bad))}"
        raise InvalidOptionError(msg)
    names = [OPTIMIZERS[n].name for n in optimizers] if optimizers else study_optimizers()
    names = [n for n in names if n != BASELINE] + [BASELINE]
    table = ResultsTable(tuple(int(i) for i in instances), int(n_waypoints), int(base), tuple(int(s) for s in seeds),
                         wins_over=tuple(sorted({int(i) for i in wins_over})))
    every = list(dict.fromkeys((*table.instances, *table.wins_over)))
    for n in names:
        table.values[n] = {i: [np.nan] * len(table.seeds) for i in every}
        table.wall[n] = 0.0
    # a deterministic optimizer gives the same result for every seed: run it once
    tasks = [(n, i, table.n_waypoints, table.budget, s) for n in names for i in every
             for s in (table.seeds[:1] if OPTIMIZERS[n].deterministic else table.seeds)]
    t0 = time.perf_counter()
    seed_pos = {s: k for k, s in enumerate(table.seeds)}
    if workers == 1:
        _one((names[0], table.instances[0], table.n_waypoints, 10, 0))  # JIT warm-up / instance cache, untimed
        results = map(_one, tasks)
        pool = None
    else:
        from uavcore.pools import process_pool

        pool = process_pool(workers, initializer=_one,
                            initargs=((names[0], table.instances[0], table.n_waypoints, 10, 0),))
        results = pool.map(_one, tasks, chunksize=max(1, len(tasks) // (8 * workers)))
    try:
        for k, (n, i, s, f, w) in enumerate(results, 1):
            if OPTIMIZERS[n].deterministic:
                table.values[n][i] = [f] * len(table.seeds)
            else:
                table.values[n][i][seed_pos[s]] = f
            table.wall[n] += w
            table.runs[n] = table.runs.get(n, 0) + 1
            if progress is not None:
                progress(k, len(tasks))
    finally:
        if pool is not None:
            pool.shutdown()
    table.elapsed = time.perf_counter() - t0
    return table
