"""The one registry of optimizers, with metadata, and the ``minimize`` entry point.

Algorithms live one per module in :mod:`uavcore.optim.algorithms`; each registers its
class with :func:`register`. The registry imports that package on first use, so adding
an algorithm means adding a module, nothing else.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from uavcore.errors import InvalidOptionError, UnknownOptimizerError
from uavcore.optim.evaluator import ProgressCallback
from uavcore.optim.optimizer import Optimizer
from uavcore.optim.problems import BoxProblem
from uavcore.optim.result import OptimizeResult
from uavcore.rng import SeedLike

__all__ = ["OPTIMIZERS", "OptimizerInfo", "Registry", "make_optimizer", "minimize", "register", "study_optimizers"]

T = TypeVar("T", bound=type[Optimizer])


@dataclass(frozen=True)
class OptimizerInfo:
    """Metadata of a registered optimizer.

    Attributes:
        name: registry name (e.g. ``"LSHADE"``).
        family: ``"DE"``, ``"PSO"``, ``"GSK"``, ``"CMA-hybrid"``, ``"DIRECT"``, ``"simplex"``, ...
        batchable: evaluates whole populations per call (False: point by point).
        deterministic: uses no randomness (the seed does not change the result).
        reference: the paper / code the implementation follows.
        summary: one line for listings.
        in_study: one of the twelve optimizers of the study (False for the random-search
            baseline and for methods beyond the study); ``study_optimizers()`` lists them.
        revision: the revision of the implementation's **results**, starting at 1. It goes up by
            one with every change that alters any result of this optimizer (a deliberate fix),
            and never for a change that keeps every result bit for bit. Run records carry it, and
            a record of another revision is a different method (``EBOwithCMAR@rev1``): a resumed
            sweep runs it again and scoring leaves it out, so results of different code never mix
            (``docs/records-and-stats.md``). ``tests/test_optim_pins.py`` refuses new pins for an
            optimizer whose revision did not change.
    """

    name: str
    family: str
    batchable: bool
    deterministic: bool
    reference: str
    summary: str
    cls: type[Optimizer]
    in_study: bool = True
    revision: int = 1


class Registry(Mapping[str, OptimizerInfo]):
    """Name -> :class:`OptimizerInfo`; raises on collisions and on unknown names."""

    def __init__(self, package: str | None = None) -> None:
        self._items: dict[str, OptimizerInfo] = {}
        self._package = package
        self._loaded = package is None
        self._errors: list[str] = []

    def _load(self) -> None:
        if not self._loaded:
            self._loaded = True
            pkg = importlib.import_module(self._package)  # type: ignore[arg-type]
            for mod in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
                if mod.name.startswith("_"):
                    continue
                try:
                    importlib.import_module(f"{self._package}.{mod.name}")
                except Exception as exc:
                    self._errors.append(f"{self._package}.{mod.name}: {type(exc).__name__}: {exc}")
        if self._errors:
            # never serve a silently partial registry
            msg = "optimizer module(s) failed to import: " + "; ".join(self._errors)
            raise ImportError(msg)

    def add(self, info: OptimizerInfo) -> None:
        """Register ``info``; a second optimizer under the same name is an error."""
        if info.name in self._items and self._items[info.name].cls is not info.cls:
            msg = f"optimizer name {info.name!r} is already registered"
            raise RuntimeError(msg)
        self._items[info.name] = info

    def __getitem__(self, name: str) -> OptimizerInfo:
        self._load()
        try:
            return self._items[name]
        except KeyError:
            folded = {k.upper().replace("-", "_"): k for k in self._items}
            key = str(name).upper().replace("-", "_")
            if key in folded:
                return self._items[folded[key]]
            msg = f"unknown optimizer {name!r}; valid names: {', '.join(sorted(self._items))}"
            raise UnknownOptimizerError(msg) from None

    def __iter__(self) -> Iterator[str]:
        self._load()
        return iter(sorted(self._items))

    def __len__(self) -> int:
        self._load()
        return len(self._items)

    def select(self, **flags: Any) -> list[str]:
        """Names whose info matches all ``flags`` (e.g. ``batchable=True``)."""
        return [n for n in self if all(getattr(self[n], k) == v for k, v in flags.items())]


OPTIMIZERS = Registry("uavcore.optim.algorithms")
"""All registered optimizers."""


def register(name: str, *, family: str, batchable: bool, deterministic: bool = False,
             reference: str = "", summary: str = "", in_study: bool = True, revision: int = 1) -> Callable[[T], T]:
    """Class decorator registering an :class:`Optimizer` subclass under ``name``
    (the arguments are the :class:`OptimizerInfo` attributes)."""
    if isinstance(revision, bool) or not isinstance(revision, int) or revision < 1:
        msg = f"revision of optimizer {name!r} must be an integer >= 1, got {revision!r}"
        raise ValueError(msg)

    def deco(cls: T) -> T:
        cls.name = name
        OPTIMIZERS.add(OptimizerInfo(name=name, family=family, batchable=batchable,
                                     deterministic=deterministic, reference=reference,
                                     summary=summary or (cls.__doc__ or "").strip().splitlines()[0], cls=cls,
                                     in_study=in_study, revision=revision))
        return cls

    return deco


def study_optimizers() -> list[str]:
    """The twelve optimizers of the study (sorted), without baselines and extensions."""
    return OPTIMIZERS.select(in_study=True)


def make_optimizer(name: str | Optimizer, **options: Any) -> Optimizer:
    """An optimizer instance from a registry name and options (validated)."""
    if isinstance(name, Optimizer):
        if options:
            return dataclasses.replace(name, **options)
        return name
    info = OPTIMIZERS[name]
    valid = info.cls.option_names()
    unknown = sorted(set(options) - set(valid))
    if unknown:
        msg = (f"unknown option(s) {', '.join(unknown)} for {info.name}; "
               f"valid options: {', '.join(valid) if valid else '(none)'}")
        raise InvalidOptionError(msg)
    return info.cls(**options)


def minimize(problem: BoxProblem | Callable[..., Any], optimizer: str | Optimizer, *, budget: int,
             seed: SeedLike = None, bounds: Any = None, vectorized: bool = False,
             time_limit: float | None = None, target: float | None = None,
             should_stop: Callable[[], bool] | None = None, callback: ProgressCallback | None = None,
             callback_interval: float = 0.2, x0: Any = None, **options: Any) -> OptimizeResult:
    """Run a registered optimizer on ``problem``, a problem object or a plain function.

    Args:
        problem: a :class:`~uavcore.optim.problems.BoxProblem` (``uavcore.Problem``, a
            ``FunctionProblem``, ...) or, scipy-style, a callable ``fun(x[dim]) -> float`` with
            ``bounds`` (``vectorized=True``: ``fun(X[pop, dim]) -> f[pop]``). Either way every
            evaluation goes through the one counting evaluator, so ``nfev <= budget`` exactly.
        optimizer: a registry name (``"DE"``, ``"LSHADE"``, ...) or an optimizer instance.
        budget: evaluations (an exact upper bound on ``nfev``).
        seed: the seed (same seed, same result).
        bounds: the box of a callable: ``[(low, high), ...]`` per coordinate or a
            ``scipy.optimize.Bounds`` (:func:`~uavcore.optim.problems.box_bounds`).
        vectorized: the callable takes a whole batch (one row per point).
        time_limit, target, should_stop, callback, callback_interval: see
            :meth:`uavcore.optim.optimizer.Optimizer.minimize`.
        x0: a warm start, one point or ``(k, dim)`` points inside the box (see
            :meth:`uavcore.optim.optimizer.Optimizer.minimize`).
        **options: the optimizer's options (``pop_size=50``).

    Example:
        >>> import uavcore
        >>> prob = uavcore.Problem(uavcore.load_instance(0), 5)
        >>> res = uavcore.minimize(prob, "DE", budget=3000, seed=1)
        >>> res.nfev <= 3000
        True
        >>> res = uavcore.minimize(lambda x: float(sum((x - 1.0) ** 2)), "DE", bounds=[(-5, 5)] * 3,
        ...                        budget=3000, seed=1)
        >>> res.nfev, bool(res.f < 1e-3)
        (3000, True)
    """
    from uavcore.optim.problems import as_problem

    box = as_problem(problem, bounds, vectorized=vectorized)
    opt = make_optimizer(optimizer, **options)
    return opt.minimize(box, budget, seed, time_limit=time_limit, target=target,
                        should_stop=should_stop, callback=callback, callback_interval=callback_interval, x0=x0)
