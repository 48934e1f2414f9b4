"""Variable-dimension planning: coarse paths first, refined by inserting waypoints.

Beyond the study (its open question on the "variable dimension" effect): at
small budgets paths with few waypoints are easier to optimise, but more waypoints can
give shorter, smoother paths. ``VD`` runs a registered optimizer (``inner``) in stages of
increasing waypoint count ``m1 < m2 < ... < n`` (``n`` = the problem's DV), all on the
*target* problem:

* A stage with ``m`` waypoints searches ``3 m`` variables. A candidate is embedded into
  the target dimension by splitting each of its ``m`` spherical steps ``(r, psi, phi)``
  into ``k`` equal steps ``(r / k, psi, phi)`` (the ``k`` of the ``m`` steps add up to
  ``n``). The split path passes through the same waypoints with collinear points in
  between, so every stage evaluates real target-problem paths: one evaluator counts every
  evaluation and the result is a target-dimension vector.
* The first stage searches the whole box (for a first, hopefully feasible, path). Each
  later stage searches a box of half-width ``refine_width`` x range around the previous
  stage's best, embedded into the new stage's waypoints (the previous path is inside it),
  so the optimizer refines the path with the inserted waypoints free to move. With
  ``seed_stages`` (default) that embedded previous best is also handed to the stage's
  optimizer as its warm start ``x0`` (a row of its initial population, or the start of
  NM's first run), so a stage never loses the path it refines.
* Stage ``i`` gets a share of the budget proportional to its dimension
  (``stage_budget="dim"``) or an equal share (``"equal"``); the last stage gets whatever is
  left.

The waypoint structure is what a :class:`uavcore.Problem` declares: an integer
``n_waypoints`` with ``dim == 3 * n_waypoints``, the decision vector being the interleaved
spherical steps ``(r, psi, phi)`` (see :mod:`uavcore.optim.problems`). On problems without
it ``VD`` simply runs ``inner``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from uavcore.optim.evaluator import Evaluator
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import OPTIMIZERS, make_optimizer, register

__all__ = ["VariableDimension", "embed_clipped", "embed_steps", "split_counts", "stage_waypoints", "waypoint_count"]


def waypoint_count(problem: BoxProblem) -> int | None:
    """The problem's ``n_waypoints`` when it has the waypoint structure (an integer with
    ``dim == 3 * n_waypoints``), else ``None``."""
    n = getattr(problem, "n_waypoints", None)
    if isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1 and problem.dim == 3 * int(n):
        return int(n)
    return None


def stage_waypoints(n: int, start: int, growth: float) -> list[int]:
    """The stages' waypoint counts: ``start, ceil(start * growth), ...``, ending at ``n``."""
    m = min(start, n)
    out = []
    while m < n:
        out.append(m)
        m = max(m + 1, math.ceil(m * growth))
    out.append(n)
    return out


def split_counts(m: int, n: int) -> np.ndarray:
    """How many target steps each of ``m`` steps becomes (as even as possible; sum ``n``)."""
    if not 1 <= m <= n:
        msg = f"need 1 <= m <= n, got m={m}, n={n}"
        raise ValueError(msg)
    k = np.full(m, n // m, dtype=np.int64)
    k[: n % m] += 1
    return k


def embed_steps(Z: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Split each spherical step of ``Z[pop, 3m]`` into ``counts[j]`` equal steps -> ``[pop, 3 sum(counts)]``."""
    pop = Z.shape[0]
    m = counts.size
    S = Z.reshape(pop, m, 3).copy()
    S[:, :, 0] /= counts[None, :]
    return np.repeat(S, counts, axis=1).reshape(pop, 3 * int(counts.sum()))


@nb.njit(cache=True)
def embed_clipped(Z: np.ndarray, counts: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:  # pragma: no cover
    """``np.clip(embed_steps(Z, counts), lo, hi)`` in one compiled pass (bit for bit, NaN and
    signed zeros included: ``max`` then ``min`` as NumPy's ``clip`` takes them)."""
    pop = Z.shape[0]
    m = counts.size
    out = np.empty((pop, lo.size))
    for i in range(pop):
        c = 0
        for j in range(m):
            k = counts[j]
            step = (Z[i, 3 * j] / k, Z[i, 3 * j + 1], Z[i, 3 * j + 2])
            for _ in range(k):
                for q in range(3):
                    v = step[q]
                    if not math.isnan(v):
                        v = v if v > lo[c] else lo[c]
                        v = v if v < hi[c] else hi[c]
                    out[i, c] = v
                    c += 1
    return out


class _Stage:
    """The box problem of one stage: ``3 m`` variables, evaluated on the target problem."""

    def __init__(self, ev: Evaluator, counts: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 t_lower: np.ndarray, t_upper: np.ndarray, name: str) -> None:
        self._ev = ev
        self._counts = counts
        self._tl, self._tu = t_lower, t_upper
        self.lower, self.upper = lower, upper
        self.dim = lower.size
        self.name = name

    def embed(self, Z: np.ndarray) -> np.ndarray:
        # uneven splits can leave r / k above the target's r bound: clip (target box)
        Z = np.ascontiguousarray(np.atleast_2d(Z), dtype=np.float64)
        return embed_clipped(Z, self._counts, self._tl, self._tu)

    def evaluate(self, Z: np.ndarray) -> np.ndarray:
        return self._ev(self.embed(Z))

    def evaluate_min(self, Z: np.ndarray) -> tuple[np.ndarray, float]:
        # the stage's evaluator takes the run's values and minimum as they are (a fresh array)
        return self._ev.evaluate_min(self.embed(Z))


@register("VD", family="variable-dimension", batchable=True,
          reference="beyond the study: staged waypoint insertion around a registered optimizer",
          summary="variable-dimension planning: few waypoints first, then refine with more", in_study=False)
@dataclass(frozen=True, kw_only=True)
class VariableDimension(Optimizer):
    """Staged waypoint insertion around ``inner`` (see the module docstring).

    Attributes:
        inner: registry name of the optimizer run in every stage (default ``"LSHADE"``).
        start_waypoints: waypoints of the first stage (5).
        growth: factor between stages' waypoint counts (2: e.g. 5 -> 10 -> 20).
        refine_width: half-width of a refinement stage's box, as a fraction of each
            variable's full range (0.1).
        stage_budget: ``"dim"`` (share proportional to the stage's dimension) or ``"equal"``.
        seed_stages: warm-start each refinement stage's optimizer from the previous stage's
            best (ignored for inners that only evaluate ``x0``, e.g. the DIRECT methods,
            where it would only repeat a known evaluation).
    """

    inner: str = "LSHADE"
    start_waypoints: int = 5
    growth: float = 2.0
    refine_width: float = 0.1
    stage_budget: str = "dim"
    seed_stages: bool = True

    def _validate(self) -> None:
        check_option(self.inner != "VD", "VD: inner must be another optimizer than VD")
        check_option(self.inner in OPTIMIZERS, f"VD: unknown inner optimizer {self.inner!r}; valid: "
                     f"{', '.join(n for n in OPTIMIZERS if n != 'VD')}")
        check_option(self.start_waypoints >= 1, f"VD: start_waypoints must be >= 1, got {self.start_waypoints}")
        check_option(self.growth > 1.0, f"VD: growth must be > 1, got {self.growth}")
        check_option(0.0 < self.refine_width <= 1.0, f"VD: refine_width must be in (0, 1], got {self.refine_width}")
        check_option(self.stage_budget in ("dim", "equal"),
                     f"VD: stage_budget must be 'dim' or 'equal', got {self.stage_budget!r}")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        inner = make_optimizer(self.inner)
        n = waypoint_count(problem)
        if n is None:
            return inner._run(problem, ev, rng)  # no waypoint structure: plain inner optimizer
        stages = stage_waypoints(n, self.start_waypoints, self.growth)
        weights = np.array([3.0 * m if self.stage_budget == "dim" else 1.0 for m in stages])
        shares = np.floor(ev.remaining * weights / weights.sum()).astype(np.int64)
        r_max_n = float(problem.upper[0])
        prev: np.ndarray | None = None  # previous stage's best, in its own coordinates
        prev_m = 0
        nit = 0
        for i, m in enumerate(stages):
            if ev.done:
                break
            lo = problem.lower[: 3 * m].copy()
            hi = problem.upper[: 3 * m].copy()
            hi[0::3] = r_max_n * n / m  # the m-waypoint problem's r bound: 2 |goal - start| / m
            c = None
            if prev is not None:
                c = np.clip(embed_steps(prev[None, :], split_counts(prev_m, m))[0], lo, hi)
                half = self.refine_width * (hi - lo)
                lo, hi = np.maximum(lo, c - half), np.minimum(hi, c + half)
            warm = c if (c is not None and self.seed_stages and type(inner).warm_start != "evaluated") else None
            stage = _Stage(ev, split_counts(m, n), lo, hi, problem.lower, problem.upper,
                           f"{getattr(problem, 'name', 'problem')}/stage{i}:DV{m}")
            budget = ev.remaining if i == len(stages) - 1 else int(min(shares[i], ev.remaining))
            if budget < 1:
                continue
            res = inner.minimize(stage, budget, np.random.SeedSequence(int(rng.integers(2**63))),
                                 should_stop=lambda: ev.done, x0=warm)
            nit += max(res.nit, 0)
            if np.isfinite(res.f):
                prev, prev_m = res.x, m
        return nit
