"""BIRMIN: globally-biased BIRECT with local searches.

Follows DIRECTGO ``dBIRMIN.m`` (Paulavičius, Sergeyev, Kvasov & Žilinskas 2020, MIT) for
behaviour:

* the box is mapped to the unit cube; each rectangle has two sampling points on a
  diagonal, at 1/3 and 2/3 (first: ``1/3`` and ``2/3`` of the cube);
* a selected rectangle is bisected along its first longest side; each child inherits
  one parent point and gets one new point (2 evaluations per division), so in the unit
  cube the division side and the rectangle size depend only on the number ``t`` of
  bisections the rectangle went through (its size group);
* size ``Diam = round((2/3)·||side lengths||, 1e-12)``;
* selection (``Find_po``): per size group the first min-cost rectangle; ``i_min`` is
  the group minimising ``(f - f_gen + max(ep·|f_gen|, 1e-8)) / Diam``; with ``jj`` the
  largest non-empty group, ``i_m = i_min - jj``; in the global phase
  (``fMinNotImpr > 5·D`` and ``fMinNotImpr mod 5 != 0``) ``i_m -= floor(6·i_m/8)``;
  if ``i_m > 1`` the candidates of groups ``jj..jj+i_m`` below the line through
  ``(Diam(i_min), f)`` and ``(Diam(jj), f_min(jj))`` (+1e-8) are reduced to their convex
  hull (collinear points kept), otherwise the group minima of those groups are taken;
* after every iteration: "not improved" when the partition's best changed by less than
  1 %; a local search (scipy, bounded, capped at ``ls_max_evals`` evaluations, finite
  differences counted) runs from the partition's best point when it was not improved and
  the best value differs by more than 1 % from the last local result; its result is not
  inserted into the partition;
* all new points of one iteration are evaluated as one batch through the evaluator.

The local search has two presets. ``"study"`` (default) is the branch of Kůdela's
``alg_BIRMIN.m`` that the study's experiment driver selects: the driver
(``Script_To_Run_All_Experiments.m``) sets ``opts.testflag = 1`` for every run, which makes
the local search ``fmincon`` SQP with ``MaxFunctionEvaluations = 1000·D``, central finite
differences and ``StepTolerance = 1e-20`` (scipy ``SLSQP`` here; its ``ObjectiveLimit``
at the known optimum never triggers on UAV problems, whose optimum is unknown).
``"directgo"`` is DIRECTGO's own default, ``fmincon`` interior point with
``MaxFunctionEvaluations = 3000`` and forward differences (scipy ``trust-constr`` here).
Those scipy methods run with ``ls_backend="scipy"``; the default ``"compiled"`` backend
runs both presets' caps, steps and tolerances through one compiled projected-BFGS search
(:mod:`uavcore.optim.local_kernels`), about 100 times faster, with different iterates.

Deviation: the reference stops only after the iteration that exceeds ``maxevals``; here
the evaluator truncates the last batch (or local search) at the budget exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavcore.optim.algorithms._birmin_select import GroupMinima
from uavcore.optim.algorithms._direct import (
    birmin_bisect_points,
    birmin_record,
    empty_rows,
    grow,
    hull_mask,
    initial_rows,
    rows_like,
)
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.local import FD_TYPES, LOCAL_METHODS, LS_BACKENDS, local_search
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["BIRMIN", "LS_PRESETS", "hull_points"]

LS_PRESETS: dict[str, dict[str, object]] = {
    # Kůdela's alg_BIRMIN.m with testflag = 1 (what the study's driver sets): fmincon 'sqp',
    # MaxFunctionEvaluations = 1000·D, FiniteDifferenceType 'central', StepTolerance 1e-20,
    # MaxIterations at fmincon's SQP default (400).
    "study": {"method": "SLSQP", "evals_per_dim": 1000, "max_evals": None, "max_iter": 400,
              "fd": "central", "step_tol": 1e-20},
    # DIRECTGO dBIRMIN.m: fmincon with default options (interior point, 3000 evaluations,
    # 1000 iterations, forward differences, StepTolerance 1e-10).
    "directgo": {"method": "trust-constr", "evals_per_dim": None, "max_evals": 3000, "max_iter": 1000,
                 "fd": "forward", "step_tol": 1e-10},
}
"""Local-search settings of BIRMIN's presets (fields ``ls_*`` override them)."""


def hull_points(x: np.ndarray, y: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """Indices of all points on the convex hull of ``(x, y)``, collinear ones included.

    Points are rounded to ``tol`` first (as DIRECTGO's ``conhull``); duplicates of a hull
    point are all returned.
    """
    xr = np.round(np.asarray(x, dtype=np.float64) / tol) * tol
    yr = np.round(np.asarray(y, dtype=np.float64) / tol) * tol
    pts, inv = np.unique(np.column_stack([xr, yr]), axis=0, return_inverse=True)
    keep = hull_mask(np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]))
    return np.flatnonzero(keep[np.asarray(inv).ravel()])


@register("BIRMIN", family="DIRECT", batchable=True, deterministic=True,
          reference="Paulavičius et al. 2020; DIRECTGO dBIRMIN.m (MIT); Kůdela alg_BIRMIN.m "
                    "(testflag = 1: SQP local search, scipy SLSQP)",
          summary="globally-biased BIRECT (bisection, 2 diagonal points) with capped local searches",
          # revision 2: the compiled local search no longer stops as "converged" at a bound
          revision=2)
@dataclass(frozen=True, kw_only=True)
class BIRMIN(Optimizer):
    """BIRMIN (DIRECTGO): globally-biased bisection DIRECT plus local searches.

    Attributes:
        ep: global/local weight ``ep`` of the selection (1e-4).
        preset: local-search settings, ``"study"`` (Kůdela's ``testflag = 1`` branch, which
            the study's driver selects: SQP, ``1000·D`` evaluations, central differences) or
            ``"directgo"`` (DIRECTGO's ``fmincon`` default: interior point, 3000
            evaluations, forward differences); see :data:`LS_PRESETS`.
        ls_method: ``"SLSQP"`` (stands for ``fmincon`` SQP) or ``"trust-constr"`` (for the
            interior point); ``None``: from the preset.
        ls_max_evals: evaluation cap per local search (``MaxFunctionEvaluations``);
            ``None``: from the preset.
        ls_max_iter: iteration cap per local search; ``None``: from the preset.
        ls_fd: ``"forward"`` or ``"central"`` finite differences; ``None``: from the preset.
        local_search: run the local phase at all (False gives globally-biased BIRECT).
        ls_backend: ``"compiled"`` (default: the Numba projected-BFGS search of
            :mod:`uavcore.optim.local_kernels`, one method for both presets) or ``"scipy"``
            (the scipy stand-in, ``ls_method``; slower, kept as the reference).
        max_level: deepest bisection count of one rectangle (guard; rectangles that deep are
            not divided again).
    """

    ep: float = 1e-4
    preset: str = "study"
    ls_method: str | None = None
    ls_max_evals: int | None = None
    ls_max_iter: int | None = None
    ls_fd: str | None = None
    local_search: bool = True
    ls_backend: str = "compiled"
    max_level: int = 2000

    def _validate(self) -> None:
        check_option(self.ep >= 0 and math.isfinite(self.ep), f"ep must be a finite value >= 0, got {self.ep}")
        check_option(self.preset in LS_PRESETS,
                     f"preset must be one of {', '.join(LS_PRESETS)}, got {self.preset!r}")
        check_option(self.ls_method is None or self.ls_method in LOCAL_METHODS,
                     f"ls_method must be one of {LOCAL_METHODS}, got {self.ls_method!r}")
        check_option(self.ls_fd is None or self.ls_fd in FD_TYPES,
                     f"ls_fd must be one of {FD_TYPES}, got {self.ls_fd!r}")
        check_option(self.ls_max_evals is None or self.ls_max_evals >= 1,
                     f"ls_max_evals must be >= 1, got {self.ls_max_evals}")
        check_option(self.ls_max_iter is None or self.ls_max_iter >= 1,
                     f"ls_max_iter must be >= 1, got {self.ls_max_iter}")
        check_option(self.ls_backend in LS_BACKENDS,
                     f"ls_backend must be one of {LS_BACKENDS}, got {self.ls_backend!r}")
        check_option(self.max_level >= 1, f"max_level must be >= 1, got {self.max_level}")

    def local_settings(self, dim: int) -> dict[str, object]:
        """The keyword arguments of :func:`capped_local_search` for a ``dim``-dimensional run."""
        pre = LS_PRESETS[self.preset]
        per_dim = pre["evals_per_dim"]
        max_evals = int(per_dim) * dim if per_dim is not None else int(pre["max_evals"])  # type: ignore[call-overload]
        return {
            "method": pre["method"] if self.ls_method is None else self.ls_method,
            "max_evals": max_evals if self.ls_max_evals is None else int(self.ls_max_evals),
            "max_iter": pre["max_iter"] if self.ls_max_iter is None else int(self.ls_max_iter),
            "fd": pre["fd"] if self.ls_fd is None else self.ls_fd,
            "tol": 1e-6,
            "step_tol": pre["step_tol"],
        }

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        return self.partition(problem, ev)[0]

    def partition(self, problem: BoxProblem, ev: Evaluator) -> tuple[int, dict[str, np.ndarray]]:
        """Run the method through ``ev``; return ``(iterations, partition)``.

        The partition holds the unit-cube sampling points ``P1``, ``P2``, their costs
        ``F1``, ``F2`` and the size groups ``G`` of the final rectangles, plus
        ``n_local`` (local searches run) and ``local_evals``.
        """
        lo = np.asarray(problem.lower, dtype=np.float64)
        hi = np.asarray(problem.upper, dtype=np.float64)
        span = hi - lo
        d = problem.dim
        cap_max = ev.budget // 2 + 2
        P1 = empty_rows(initial_rows(cap_max, d), (d,))  # reserved, touched as it fills
        cap = P1.shape[0]
        P2 = rows_like(cap, (d,))
        F1 = rows_like(cap)
        F2 = rows_like(cap)
        G = rows_like(cap, (), np.int64)
        P1[0] = 1.0 / 3.0
        P2[0] = 2.0 / 3.0
        f = ev(lo + np.vstack([P1[0], P2[0]]) * span)
        F1[0], F2[0] = f
        G[0] = 0
        n = 1
        FM = rows_like(cap)
        FM[0] = min(F1[0], F2[0])
        f_before = f_loc = f_gen = float(FM[0])
        not_impr = 0
        n_local = 0
        local_evals = 0
        diam: list[float] = []
        it = 0
        n_groups = 1
        ib = 0
        ls_kw = self.local_settings(d)

        def diameter(t: int) -> float:
            k, m = divmod(t, d)
            s = (d - m) * math.pow(4.0, -k) + m * math.pow(4.0, -(k + 1))
            return round((2.0 / 3.0) * math.sqrt(s), 12)

        minima = GroupMinima()
        changed = np.zeros(0, dtype=np.int64)
        diam_arr = np.zeros(0)
        lo_c, span_c, hi_c = np.ascontiguousarray(lo), np.ascontiguousarray(span), np.ascontiguousarray(hi)
        while not ev.done:
            it += 1
            if len(diam) < n_groups:
                while len(diam) < n_groups:
                    diam.append(diameter(len(diam)))
                diam_arr = np.asarray(diam)
            # Find_po compiled, on group minima kept up to date (the same result as
            # ``self._select`` on ``group_argmin``)
            rows = minima.select(FM, G, n, changed, n_groups, diam_arr, f_gen, not_impr, d, float(self.ep))
            rows = rows[G[rows] < self.max_level]
            if rows.size == 0:
                ev.converged()
                break
            m = int(rows.size)
            need = n + m
            if need > P1.shape[0]:
                P1, P2, F1, F2, G, FM = (grow(a, need, cap_max) for a in (P1, P2, F1, F2, G, FM))
            # one compiled call divides and maps the new points into the box, one evaluation,
            # one compiled call stores the costs and finds the partition's best
            fn = ev(birmin_bisect_points(P1, P2, F2, G, rows, n, lo_c, span_c, hi_c))
            gmax, changed, ib = birmin_record(F1, F2, FM, G, rows, n, fn, ib)
            n += m
            n_groups = max(n_groups, int(gmax) + 1)
            # Arewedone: improvement bookkeeping and local search (the partition's best can
            # only change to one of the divided rectangles' children: birmin_record)
            minval = float(FM[ib])
            if abs(minval - f_before) < 0.01 * abs(minval):
                not_impr += 1
            else:
                not_impr = 0
                f_before = minval
            f_gen = min(minval, f_gen)
            if (self.local_search and not ev.done and not_impr > 0
                    and abs(f_gen - f_loc) > 0.01 * abs(f_gen)):
                pmin = P1[ib] if F1[ib] < F2[ib] else P2[ib]
                res = local_search(ev, lo + pmin * span, lo, hi, backend=self.ls_backend, **ls_kw)  # type: ignore[arg-type]
                n_local += 1
                local_evals += res.nfev
                f_loc = res.f
                f_gen = min(f_gen, f_loc)
        part = {"P1": P1[:n], "P2": P2[:n], "F1": F1[:n], "F2": F2[:n], "G": G[:n],
                "n_local": np.array(n_local), "local_evals": np.array(local_evals)}
        return it, part

    def _select(self, idx: np.ndarray, val: np.ndarray, diam: np.ndarray, f_gen: float,
                not_impr: int, d: int) -> list[int]:
        """``Find_po``: the potentially optimal rectangles (indices into the partition)."""
        nonempty = np.flatnonzero(idx >= 0)
        jj = int(nonempty[0])
        with np.errstate(invalid="ignore"):
            ratio = (val - f_gen + max(self.ep * abs(f_gen), 1e-8)) / diam
        ratio = np.where(idx >= 0, ratio, np.inf)
        if not np.isfinite(ratio).any():  # every value infinite: divide the largest group
            return [int(idx[jj])]
        i_min = int(np.argmin(ratio))
        i_m = i_min - jj
        if not_impr > 5 * d and not_impr % 5 != 0:
            i_m -= (6 * i_m) // 8
        jl = i_m + jj
        groups = nonempty[nonempty <= jl]
        if i_m <= 1:
            return idx[groups].tolist()
        a1, b1 = diam[i_min], val[i_min]
        a2, b2 = diam[jj], val[jj]
        with np.errstate(invalid="ignore"):
            slope = (b2 - b1) / (a2 - a1)
            const = b1 - slope * a1
        vg = val[groups]
        with np.errstate(invalid="ignore"):
            ca = groups[(vg <= slope * diam[groups] + const + 1e-8) & np.isfinite(vg)]
        if ca.size == 0:
            ca = nonempty[np.isfinite(val[nonempty])]
        h = hull_points(diam[ca], val[ca])
        return idx[ca[h]].tolist()
