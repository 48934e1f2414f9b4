"""IOHprofiler bridge: the UAV instances as ``ioh`` problems, and logged optimizer runs.

* :class:`UAVIOHProblem` - one suite instance at ``n_waypoints`` as an
  ``ioh.problem.RealSingleObjective`` with the true per-dimension bounds (working around
  ioh 0.4.2 copying ``lb[0]``/``ub[0]`` to every coordinate), with the **fixed** function id,
  name and instance of :mod:`uavcore.ioh.ids` (the numbering ``ioh-export`` writes too:
  ``f5615 UAV56v1_T15`` / ``f5630 UAV56v1_T30``, instance ``index // 2 + 1``; ioh otherwise
  numbers problems by registration order per process); the optimum is unknown (raw ``y`` is
  logged);
* :class:`IOHBoxProblem` - what a uavcore optimizer sees: box bounds and a batch
  ``evaluate`` that calls the ioh problem, so every evaluation is counted and logged by ioh;
  the uavcore :class:`~uavcore.optim.Evaluator` still truncates batches to the budget, so
  ``result.nfev == problem.state.evaluations`` exactly;
* :func:`log_runs` - run a registered optimizer (``uavcore.OPTIMIZERS``) on one instance with
  an ``ioh.logger.Analyzer`` (IOHanalyzer format); picklable arguments only, so sweeps can
  submit it as a task (one Analyzer folder per task);
* :func:`run_ioh` - several instances, sequentially into one folder or in a process pool
  into one folder per instance.

ioh problems and loggers are not picklable: build them inside each worker (as here).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

try:
    import ioh
except ImportError as exc:  # pragma: no cover - ioh is a core extra installed by `make setup`
    msg = "uavcore.ioh.bridge needs the 'ioh' package: pip install 'uav-planner[ioh]' (ioh==0.4.2)"
    raise ImportError(msg) from exc

from uavcore.errors import InvalidInstanceError, InvalidOptionError
from uavcore.ioh.ids import ioh_ids
from uavcore.model.instance import Instance
from uavcore.model.options import ModelOptions
from uavcore.model.problem import Problem
from uavcore.optim.registry import OPTIMIZERS, minimize
from uavcore.optim.result import OptimizeResult
from uavcore.suite import SUITE_VERSION, load_instance, parse_instance_ref

__all__ = [
    "IOHBoxProblem",
    "UAVIOHProblem",
    "ioh_function_id",
    "ioh_problem_name",
    "log_runs",
    "make_analyzer",
    "options_info",
    "output_files",
    "run_ioh",
    "summarise",
]

def ioh_function_id(index: int | str) -> int:
    """Fixed ioh ``function_id`` of suite instance ``index`` (:func:`uavcore.ioh.ids.ioh_ids`):
    5615 for the 15-threat instances, 5630 for the 30-threat ones."""
    return ioh_ids(index).function_id


def ioh_problem_name(index: int | str) -> str:
    """ioh problem (function) name of suite instance ``index``: ``UAV56v1_T15`` or ``UAV56v1_T30``
    (the instance is ioh's instance number, the waypoint count its dimension ``3 * DV``)."""
    return ioh_ids(index).function_name


class UAVIOHProblem(ioh.problem.RealSingleObjective):
    """A UAV instance as an ioh single-objective minimisation problem.

    Args:
        instance: suite index / id (``7``, ``"uav56-v1/07"``) or an :class:`Instance`.
        n_waypoints: free waypoints n (dimension 3n).
        options: model options (default: the faithful cost).
        function_id: ioh function id (default :func:`ioh_function_id`; required for custom instances).
        name: ioh problem name (default :func:`ioh_problem_name`).
        ioh_instance: ioh instance number (default ``index // 2 + 1``, :mod:`uavcore.ioh.ids`; 1 for
            custom instances).

    Attributes:
        uav: the underlying :class:`uavcore.Problem` (evaluating it directly bypasses ioh).
    """

    def __init__(self, instance: int | str | Instance, n_waypoints: int, options: ModelOptions | None = None,
                 *, function_id: int | None = None, name: str | None = None,
                 ioh_instance: int | None = None) -> None:
        index: int | None
        if isinstance(instance, Instance):
            inst = instance
            try:
                index = parse_instance_ref(inst.id)
            except InvalidInstanceError:
                index = None
        else:
            index = parse_instance_ref(instance)
            inst = load_instance(index)
        if function_id is None:
            if index is None:
                msg = f"instance {inst.id!r} is not a suite instance: pass function_id (and name) explicitly"
                raise InvalidOptionError(msg)
            function_id = ioh_function_id(index)
        if name is None:
            name = ioh_problem_name(index) if index is not None else f"UAV_{inst.id}"
        if ioh_instance is None:
            ioh_instance = ioh_ids(index).instance if index is not None else 1
        uav = Problem(inst, n_waypoints, options, parallel=False)
        lb = np.array(uav.lower, dtype=np.float64)
        ub = np.array(uav.upper, dtype=np.float64)
        super().__init__(name, uav.dim, int(ioh_instance), True, ioh.iohcpp.RealBounds(lb, ub))
        # ioh 0.4.2 copies lb[0]/ub[0] to every coordinate when a subclass passes RealBounds:
        # assigning the vectors afterwards restores them (and survives reset()).
        self.bounds.lb = lb
        self.bounds.ub = ub
        self.set_id(int(function_id))
        self.uav = uav
        self.instance_index = index

    def evaluate(self, x: np.ndarray) -> float:
        """Cost of one decision vector (ioh calls this once per evaluation)."""
        return float(self.uav.evaluate(np.asarray(x, dtype=np.float64))[0])


class IOHBoxProblem:
    """A :class:`~uavcore.optim.problems.BoxProblem` whose evaluations go through an ioh problem.

    Args:
        problem: any ioh real single-objective **minimisation** problem (a
            :class:`UAVIOHProblem`, a BBOB function, ...).

    A :class:`UAVIOHProblem` also gets the UAV problem's ``describe`` (breakdown, collision
    count and ``j_pen`` of the best point for the result's ``extra``; not counted).
    """

    def __init__(self, problem: Any) -> None:
        if not problem.meta_data.optimization_type == ioh.OptimizationType.MIN:
            msg = f"ioh problem {problem.meta_data.name!r} is a maximisation problem; uavcore minimises"
            raise InvalidOptionError(msg)
        self.ioh_problem = problem
        self.lower = np.array(problem.bounds.lb, dtype=np.float64)
        self.upper = np.array(problem.bounds.ub, dtype=np.float64)
        self.dim = int(problem.meta_data.n_variables)
        self.name = f"ioh:f{problem.meta_data.problem_id}:{problem.meta_data.name}"
        uav = getattr(problem, "uav", None)
        if uav is not None:
            self.name = uav.name
            # post-run breakdown, collision count and verdict of the best point, not evaluations
            self.describe = uav.describe
            self.verdict = uav.verdict

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Objective values of the rows of X, each evaluated (and logged) by ioh."""
        X = np.ascontiguousarray(np.atleast_2d(X), dtype=np.float64)
        return np.asarray(self.ioh_problem(X), dtype=np.float64).reshape(X.shape[0])


def _json_safe(text: str) -> str:
    """ioh 0.4.2 writes strings into its JSON unescaped: keep them free of quotes and backslashes."""
    return "".join(c for c in str(text).replace('"', "'").replace("\\", "/") if c.isprintable())


def options_info(options: dict[str, Any]) -> str:
    """``"k1=v1 k2=v2"`` (sorted) for the JSON's ``algorithm.info``."""
    return " ".join(f"{k}={options[k]}" for k in sorted(options)) or "defaults"


def make_analyzer(root: str | os.PathLike[str], folder_name: str, optimizer: str, *, algorithm_info: str = "",
                  store_positions: bool = False, attributes: dict[str, Any] | None = None) -> Any:
    """An ``ioh.logger.Analyzer`` (improvement-triggered, IOHanalyzer format) with a ``seed``
    run attribute and ``attributes`` as experiment attributes."""
    lg = ioh.logger.Analyzer(root=str(root), folder_name=folder_name, algorithm_name=_json_safe(optimizer),
                             algorithm_info=_json_safe(algorithm_info or optimizer), store_positions=store_positions)
    for k, v in (attributes or {}).items():
        lg.add_experiment_attribute(_json_safe(str(k)), _json_safe(str(v)))
    lg.add_run_attribute("seed", 0.0)
    return lg


def _check_seeds(seeds: Sequence[int]) -> list[int]:
    out = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0 or s >= 2**53:
            msg = f"seeds must be non-negative integers below 2**53 (they are logged as numbers), got {s!r}"
            raise InvalidOptionError(msg)
        out.append(int(s))
    if not out:
        msg = "give at least one seed"
        raise InvalidOptionError(msg)
    return out


def log_runs(optimizer: str, instance: int | str, n_waypoints: int, budget: int, seeds: Sequence[int], *,
             root: str | os.PathLike[str] = "ioh_data", folder_name: str | None = None,
             algorithm_info: str = "", options: dict[str, Any] | None = None,
             model_options: ModelOptions | None = None, time_limit: float | None = None,
             store_positions: bool = False) -> list[OptimizeResult]:
    """Run ``optimizer`` once per seed on one instance through ioh, logging to IOHanalyzer files.

    Writes ``<root>/<folder_name>/IOHprofiler_f<id>_<name>.json`` and
    ``data_f<id>_<name>/IOHprofiler_f<id>_DIM<3n>.dat`` (``f5615_UAV56v1_T15`` or
    ``f5630_UAV56v1_T30``, :mod:`uavcore.ioh.ids`). Picklable arguments only,
    so a sweep can submit this as one task (use a distinct ``folder_name`` per task).

    Args:
        optimizer: a registered optimizer name (``uavcore.OPTIMIZERS``).
        instance: suite index or id.
        n_waypoints: waypoints n (dimension 3n).
        budget: evaluations per run (exact: ``nfev <= budget`` and ioh counts the same).
        seeds: one run per seed (logged as the ``seed`` run attribute).
        root, folder_name: output location (default folder ``<optimizer>_DV<n>``).
        algorithm_info: free text for the JSON (default: the options as JSON).
        options: optimizer options.
        model_options: cost-model options (default faithful).
        time_limit: optional per-run wall-time limit (seconds).
        store_positions: also log x of every logged evaluation.

    Returns:
        The results, one per seed.

    Raises:
        RuntimeError: if ioh's evaluation count ever differs from the result's ``nfev``.
    """
    info = OPTIMIZERS[optimizer]
    seeds = _check_seeds(seeds)
    options = dict(options or {})
    folder_name = folder_name or f"{info.name}_DV{int(n_waypoints)}"
    prob = UAVIOHProblem(instance, n_waypoints, model_options)
    lg = make_analyzer(root, folder_name, info.name,
                       algorithm_info=algorithm_info or options_info(options),
                       store_positions=store_positions,
                       attributes={"suite": SUITE_VERSION, "waypoints": int(n_waypoints), "budget": int(budget)})
    try:
        return _runs_on(lg, prob, info.name, budget, seeds, options, time_limit)
    finally:
        lg.close()


def _runs_on(lg: Any, prob: Any, optimizer: str, budget: int, seeds: list[int], options: dict[str, Any],
             time_limit: float | None) -> list[OptimizeResult]:
    """All seeds of one problem with ``lg`` attached; checks ioh's count against ``nfev``."""
    results = []
    prob.attach_logger(lg)
    try:
        box = IOHBoxProblem(prob)
        for s in seeds:
            lg.set_run_attribute("seed", float(s))
            res = minimize(box, optimizer, budget=budget, seed=s, time_limit=time_limit, **options)
            n_ioh = int(prob.state.evaluations)
            if n_ioh != res.nfev:
                msg = f"{optimizer} on {prob.meta_data.name}: ioh counted {n_ioh} evaluations, nfev is {res.nfev}"
                raise RuntimeError(msg)
            results.append(res)
            prob.reset()
    finally:
        prob.detach_logger()
    return results


def _log_runs_task(kw: dict[str, Any]) -> list[OptimizeResult]:
    return log_runs(**kw)


def run_ioh(optimizer: str, instances: Sequence[int | str], n_waypoints: int, budget: int, *, runs: int = 1,
            seed: int = 0, root: str | os.PathLike[str] = "ioh_data", folder_name: str | None = None,
            workers: int = 1, progress: bool = False, **kwargs: Any) -> list[OptimizeResult]:
    """Logged runs of ``optimizer`` on several instances (seeds ``seed .. seed + runs - 1``).

    With ``workers == 1`` everything goes into ``<root>/<folder_name>``; with more workers each
    instance is a process-pool task writing ``<root>/<folder_name>_i<II>`` (IOHanalyzer loads
    a folder or zip of such folders). Other keyword arguments go to :func:`log_runs`.

    Returns:
        All results, instance-major then seed.
    """
    if runs < 1:
        msg = f"runs must be >= 1, got {runs}"
        raise InvalidOptionError(msg)
    info = OPTIMIZERS[optimizer]
    idx = [parse_instance_ref(i) for i in instances]
    seeds = list(range(int(seed), int(seed) + int(runs)))
    folder_name = folder_name or f"{info.name}_DV{int(n_waypoints)}"
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(idx), desc=f"{info.name} via ioh", unit="instance")
    out: list[OptimizeResult] = []
    try:
        if workers <= 1 or len(idx) <= 1:
            # one logger, one folder: attach every problem in turn
            options = dict(kwargs.pop("options", None) or {})
            lg = make_analyzer(root, folder_name, info.name,
                               algorithm_info=kwargs.pop("algorithm_info", "") or options_info(options),
                               store_positions=kwargs.pop("store_positions", False),
                               attributes={"suite": SUITE_VERSION, "waypoints": int(n_waypoints),
                                           "budget": int(budget)})
            model_options = kwargs.pop("model_options", None)
            time_limit = kwargs.pop("time_limit", None)
            if kwargs:
                msg = f"unknown argument(s) {', '.join(sorted(kwargs))} for run_ioh"
                raise InvalidOptionError(msg)
            try:
                for i in idx:
                    out += _runs_on(lg, UAVIOHProblem(i, n_waypoints, model_options), info.name, budget,
                                    _check_seeds(seeds), options, time_limit)
                    if bar:
                        bar.update()
            finally:
                lg.close()
        else:
            from uavcore.pools import process_pool

            tasks = [dict(optimizer=info.name, instance=i, n_waypoints=n_waypoints, budget=budget, seeds=seeds,
                          root=str(root), folder_name=f"{folder_name}_i{i:02d}", **kwargs) for i in idx]
            with process_pool(min(workers, len(tasks))) as ex:
                for res in ex.map(_log_runs_task, tasks):
                    out += res
                    if bar:
                        bar.update()
    finally:
        if bar:
            bar.close()
    return out


def _finite_or_none(v: float) -> float | None:
    return v if math.isfinite(v) else None


def summarise(results: Sequence[OptimizeResult]) -> list[dict[str, Any]]:
    """One JSON-friendly line per result (problem, seed, f, nfev, feasible)."""
    return [{"problem": r.problem, "seed": r.seed, "f": _finite_or_none(r.f), "nfev": r.nfev,
             "evals_at_best": r.evals_at_best, "feasible": r.feasible} for r in results]


def output_files(root: str | os.PathLike[str]) -> list[Path]:
    """The IOHanalyzer files under ``root`` (JSON metadata and ``.dat`` tables)."""
    base = Path(root)
    return sorted([*base.rglob("IOHprofiler_*.json"), *base.rglob("IOHprofiler_*.dat")])
