"""A compiled bounded local search: projected quasi-Newton (BFGS) in a box, in Numba.

This is the default local search of BIRMIN and EBOwithCMAR (the stand-in for MATLAB's
``fmincon`` on a box-constrained problem). It replaces the scipy path of
:func:`uavcore.optim.local.capped_local_search` (kept as the test oracle), whose cost was
almost all Python: scipy's solver loop and one evaluator call per point.

Written once, as plain Python calling two module-level names, ``_objective(x, args)``
(one point) and ``_objective_batch(X, args, out)`` (rows of ``X`` into ``out``), unbound
here, like :mod:`uavcore.optim.algorithms._nm_core` (see :mod:`uavcore.optim._scalar`):

* :func:`bounded_qn_compiled` is that code compiled (and cached) on a problem's
  :class:`~uavcore.optim.problems.CompiledObjective` (its scalar and serial batch kernels;
  one specialisation per objective);
* :func:`bounded_qn_py` runs the *same code object* as Python with both names rebound to
  any callables (generic problems; they evaluate through the run's evaluator).

Iterates lie in the box with every coordinate either exactly on a bound or more than
``BOUND_TOL·max(1, |bound|)`` (1e-12 relative) inside it: the start point and every
line-search point are clipped and a coordinate that close to a bound is put onto it (a
coordinate a few ulps inside a bound is "on" it, and held there by the active set, rather
than a free coordinate that blocks every step).

The method (one iteration):

1. free set: the coordinates not held at a bound by the gradient (``x_i = lo_i`` with
   ``g_i > 0`` or ``x_i = hi_i`` with ``g_i < 0`` are fixed);
2. **convergence test**, the only one: stop with ``"converged"`` when the projected
   gradient's max-norm (``max |g_i|`` over the free set) is ``<= gtol``;
3. direction ``d = τ p`` with ``B_FF p_F = -g_F`` (Cholesky of the free block of the dense
   BFGS Hessian approximation ``B``, ``B = I`` at the start as in SLSQP; ``p = 0`` on the
   fixed coordinates); a free coordinate on a bound that ``p`` would take out of the box
   (the gradient pushes it in, the coupling in ``B`` out) is held on its bound for this
   step and ``p`` solved again without it; ``τ <= 1`` is the longest step along ``p``
   inside the box: the blocking coordinate lands exactly on its bound and is fixed at the
   next iteration if the gradient keeps pushing it out (an active-set method, which adds
   bounds one at a time instead of projecting a long step onto a corner). If ``B_FF`` is
   not positive definite or ``d`` is not a descent direction, ``B`` is reset to a scaled
   identity ``σ I`` (``σ`` its largest diagonal entry) and ``d`` is the projected-gradient
   step ``P(x - g/σ) - x``, ``P`` the projection onto the box (a *restart*);
4. backtracking line search on the segment ``x + t d`` (inside the box) from ``t = 1``,
   Armijo ``f(y) <= f + 1e-4 g·(y - x)``, safeguarded quadratic interpolation (factor in
   [0.1, 0.5]), at most 40 trials, a trial step ``<= xtol`` ends it (except the full step
   onto a blocking bound, never too small); when it finds no step along the quasi-Newton
   direction it is retried once as a restart, and when that fails too the search stops
   (``ST_LINE_SEARCH``);
5. new gradient at the accepted point; damped BFGS update of ``B`` (Powell's damping, as
   in SLSQP);
6. stop after ``max_iter`` iterations (``ST_MAX_ITER``). A small step, ``|f_old - f_new| <=
   ftol`` (absolute, SLSQP's ``ftol``) or ``||s|| <= xtol``, with the projected gradient
   still ``> gtol`` triggers a restart; a small step right after a restart stops the search
   (``ST_STALLED``). A step that put a coordinate onto a bound is never small (the active
   set grew: the next iteration works on the new free set).

So ``ST_CONVERGED`` always means a projected gradient ``<= gtol`` at the final iterate
(the gradient being the finite-difference estimate the search uses; the point returned is
the best one evaluated, the final iterate or one of its finite-difference neighbours); a
search that stops for any other reason says which.

The gradient is estimated by finite differences exactly as the scipy path documents:
forward (step ``sqrt(eps)·max(|x_i|, 1)``, backwards where it would leave the box, ``D``
new points) or central (step ``eps^(1/3)·max(|x_i|, 1)``, one-sided where a central pair
would leave the box, up to ``2·D`` new points), the perturbed points evaluated as ONE batch;
non-finite costs enter the algorithm as ``1e300`` (the recorded value stays the true one).
The value at the current point is reused, never re-evaluated.

Evaluations: never more than ``cap`` (the hard limit: the per-search cap ``max_evals``
and the run's remaining budget); a gradient batch that does not fit is not started. Every
evaluated point (clipped into the box) and its cost are written to ``Xrec`` / ``frec``
when ``record``, in evaluation order, for the evaluator to account for afterwards. A value
``<= target`` ends the search at once.

Status codes returned (``ST_*``): 0 converged (the projected-gradient test), 1 out of
evaluations (``cap``), 2 target reached, 3 stalled (a small step after a restart), 4 line
search failed (after a restart), 5 ``max_iter`` iterations.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numba as nb
import numpy as np

from uavcore.optim._scalar import rebind, specialise
from uavcore.optim._scalar import unbound_objective as _objective
from uavcore.optim._scalar import unbound_objective_batch as _objective_batch
from uavcore.optim.problems import CompiledObjective

__all__ = ["BOUND_TOL", "ST_CONVERGED", "ST_LINE_SEARCH", "ST_MAX_ITER", "ST_OUT", "ST_STALLED", "ST_TARGET",
           "bounded_qn_compiled", "bounded_qn_py"]

ST_CONVERGED = 0
"""The projected gradient's max-norm is ``<= gtol`` (the only convergence verdict)."""
ST_OUT = 1
"""Out of evaluations: the next evaluation (or gradient batch) would exceed ``cap``."""
ST_TARGET = 2
"""A value ``<= target`` was evaluated."""
ST_STALLED = 3
"""``|f_old - f| <= ftol`` or ``||s|| <= xtol`` on a restart step, the projected gradient still ``> gtol``."""
ST_LINE_SEARCH = 4
"""No acceptable step, along the quasi-Newton direction nor along the projected gradient."""
ST_MAX_ITER = 5
"""``max_iter`` iterations, the projected gradient still ``> gtol``."""

_BIG = 1e300
BOUND_TOL = 1e-12
"""A coordinate within ``BOUND_TOL·max(1, |bound|)`` of a bound is put onto it (and held there)."""
_C1 = 1e-4  # Armijo constant (SLSQP uses 0.1, which stopped far too early here)
_SQRT_EPS = math.sqrt(2.220446049250313e-16)
_CBRT_EPS = 2.220446049250313e-16 ** (1.0 / 3.0)


@nb.njit(cache=True)
def _fin(v):
    """The value the algorithm works with: non-finite costs become ``1e300``."""
    return v if math.isfinite(v) else _BIG


@nb.njit(cache=True)
def _chol_solve(B, free, g, d):
    """Solve ``B_FF d_F = -g_F`` by Cholesky; ``d`` is 0 elsewhere. False if not positive definite."""
    m = free.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        s = B[free[j], free[j]]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not (s > 0.0) or not math.isfinite(s):
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, m):
            t = B[free[i], free[j]]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    z = np.empty(m)
    for i in range(m):
        t = -g[free[i]]
        for k in range(i):
            t -= L[i, k] * z[k]
        z[i] = t / L[i, i]
    for i in range(m - 1, -1, -1):
        t = z[i]
        for k in range(i + 1, m):
            t -= L[k, i] * z[k]
        z[i] = t / L[i, i]
    d[:] = 0.0
    for i in range(m):
        d[free[i]] = z[i]
    return True


@nb.njit(cache=True)
def _snap(v, lo, hi):
    """``v`` clipped into ``[lo, hi]``, and put onto a bound it lies within ``BOUND_TOL`` of."""
    if v <= lo + BOUND_TOL * max(1.0, abs(lo)):
        return lo
    if v >= hi - BOUND_TOL * max(1.0, abs(hi)):
        return hi
    return v


@nb.njit(cache=True)
def _reset(B):
    """Reset ``B`` to ``sc·I``, ``sc`` its largest diagonal entry (1 if that is not positive); returns ``sc``."""
    n = B.shape[0]
    sc = 0.0
    for i in range(n):
        sc = max(sc, B[i, i])
    if not (sc > 0.0) or not math.isfinite(sc):
        sc = 1.0
    for i in range(n):
        for k in range(n):
            B[i, k] = sc if i == k else 0.0
    return sc


def _bounded_qn(args, x0, lo, hi, central, max_iter, ftol, gtol_rel, step_tol, relative_tol, cap, target,
                Xrec, frec, record):
    """Bounded active-set BFGS on ``_objective(clip(x, lo, hi), args)`` (see the module docstring).

    Args:
        central: central (True) or forward (False) differences.
        max_iter: iteration cap; ftol: absolute function-change tolerance;
        gtol_rel: optimality tolerance (times ``max(1, ||g(x0)||_inf)`` when ``relative_tol``);
        step_tol: step tolerance (times ``1 + ||x0||`` when ``relative_tol``);
        cap: most evaluations; target: stop at a value ``<= target``.

    Returns:
        ``(n_evals, n_iter, status, best_x, best_f)``, ``status`` one of the ``ST_*`` codes.
    """
    n = x0.shape[0]
    x = np.empty(n)
    for i in range(n):
        x[i] = _snap(x0[i], lo[i], hi[i])
    cnt = 0
    best_f = math.inf
    best_x = x.copy()
    status = ST_CONVERGED
    hit = False
    if cap < 1:
        return 0, 0, ST_OUT, best_x, best_f
    # ---------------------------------------------------------------- start point
    fx = _objective(x, args)
    if math.isnan(fx):
        fx = math.inf
    if record:
        Xrec[0] = x
        frec[0] = fx
    cnt = 1
    best_f = fx
    if fx <= target:
        return cnt, 0, ST_TARGET, best_x, best_f
    f = _fin(fx)
    step_h = _CBRT_EPS if central else _SQRT_EPS
    Xg = np.empty((2 * n, n))
    fg = np.empty(2 * n)
    hstep = np.empty(n)
    pair = np.empty(n, dtype=np.int64)
    g = np.empty(n)
    g_new = np.empty(n)
    B = np.eye(n)
    x_new = np.empty(n)
    d = np.empty(n)
    s = np.empty(n)
    yv = np.empty(n)
    Bs = np.empty(n)
    free = np.empty(n, dtype=np.int64)
    work = np.empty(n, dtype=np.int64)
    gtol = gtol_rel
    xtol = step_tol
    if relative_tol:
        nx = 0.0
        for i in range(n):
            nx += x[i] * x[i]
        xtol = step_tol * (1.0 + math.sqrt(nx))
    it = 0
    first = True
    grew = False  # the last step put a coordinate onto a bound (the active set grew)
    fresh = False  # the last step was a restart: the projected-gradient step with B reset
    xg = x  # the point whose gradient is wanted
    f_at = f
    while True:
        # ---- gradient at xg (value f_at known): one batch of n or up to 2n rows
        npair = 0
        for i in range(n):
            h = step_h * max(abs(xg[i]), 1.0)
            if xg[i] + h <= hi[i]:
                hstep[i] = h
                if central and xg[i] - h >= lo[i]:
                    pair[npair] = i
                    npair += 1
            else:
                hstep[i] = -h
        npts = n + npair
        if cnt + npts > cap:
            status = ST_OUT
            break
        for r in range(npts):
            for k in range(n):
                Xg[r, k] = xg[k]
        for i in range(n):
            Xg[i, i] += hstep[i]
        for j in range(npair):
            i = pair[j]
            Xg[n + j, i] -= hstep[i]
        _objective_batch(Xg[:npts], args, fg[:npts])
        hit = False
        for r in range(npts):
            v = fg[r]
            if math.isnan(v):
                v = math.inf
                fg[r] = v
            if record:
                Xrec[cnt] = Xg[r]
                frec[cnt] = v
            cnt += 1
            if v < best_f:
                best_f = v
                best_x = Xg[r].copy()
            if v <= target:
                hit = True
                break
        if hit:
            status = ST_TARGET
            break
        gg = g if first else g_new
        for i in range(n):
            gg[i] = (_fin(fg[i]) - f_at) / hstep[i]
        for j in range(npair):
            i = pair[j]
            gg[i] = (_fin(fg[i]) - _fin(fg[n + j])) / (2.0 * hstep[i])
        small = False
        if first:
            if relative_tol:
                gmax = 0.0
                for i in range(n):
                    gmax = max(gmax, abs(g[i]))
                gtol = gtol_rel * max(1.0, gmax)
        else:
            # ---- damped BFGS update with s = x_new - x, y = g_new - g; then move to x_new
            sy = 0.0
            yy = 0.0
            for i in range(n):
                yv[i] = g_new[i] - g[i]
                sy += s[i] * yv[i]
                yy += yv[i] * yv[i]
            sBs = 0.0
            for i in range(n):
                t = 0.0
                for k in range(n):
                    t += B[i, k] * s[k]
                Bs[i] = t
                sBs += s[i] * t
            if sBs > 0.0 and math.isfinite(sBs) and math.isfinite(sy):
                theta = 1.0
                if sy < 0.2 * sBs:
                    theta = 0.8 * sBs / (sBs - sy)
                sr = 0.0
                for i in range(n):
                    yv[i] = theta * yv[i] + (1.0 - theta) * Bs[i]
                    sr += s[i] * yv[i]
                if sr > 0.0 and math.isfinite(sr):
                    for i in range(n):
                        for k in range(n):
                            B[i, k] += yv[i] * yv[k] / sr - Bs[i] * Bs[k] / sBs
            for i in range(n):
                x[i] = x_new[i]
                g[i] = g_new[i]
            f_old = f
            f = f_at
            it += 1
            if not grew:  # (a step that added a bound is never "too small")
                ns = 0.0
                for i in range(n):
                    ns += s[i] * s[i]
                small = abs(f_old - f) <= ftol or math.sqrt(ns) <= xtol
        # ---- projected gradient, free set: the only test that reports convergence
        pg = 0.0
        m = 0
        for i in range(n):
            if (x[i] <= lo[i] and g[i] > 0.0) or (x[i] >= hi[i] and g[i] < 0.0):
                continue
            free[m] = i
            m += 1
            pg = max(pg, abs(g[i]))
        if pg <= gtol:
            status = ST_CONVERGED
            break
        if it >= max_iter:
            status = ST_MAX_ITER
            break
        # a small change with a projected gradient that is not small: restart once (B reset,
        # the projected-gradient step); a small change right after a restart ends the search
        if small and fresh:
            status = ST_STALLED
            break
        restart = small
        # ---- direction and line search; a failed line search is retried once as a restart
        accepted = False
        out = False
        f_try = math.inf
        while True:
            ok = False
            gd = 0.0
            ib = -1
            bnd = 0.0
            if not restart:
                # the quasi-Newton step on the free set; a free coordinate on a bound that the
                # step would take out of the box is held on it and the step solved again
                for j in range(m):
                    work[j] = free[j]
                mw = m
                ok = _chol_solve(B, work[:mw], g, d)
                while ok:
                    m2 = 0
                    for j in range(mw):
                        i = work[j]
                        if (d[i] > 0.0 and x[i] >= hi[i]) or (d[i] < 0.0 and x[i] <= lo[i]):
                            continue
                        work[m2] = i
                        m2 += 1
                    if m2 == mw:
                        break
                    mw = m2
                    ok = m2 > 0 and _chol_solve(B, work[:mw], g, d)
                if ok:
                    # the longest step along p that stays in the box (at most the full step);
                    # the blocking coordinate ib lands exactly on its bound bnd
                    tmax = 1.0
                    for i in range(n):
                        if d[i] > 0.0 and x[i] + tmax * d[i] > hi[i]:
                            tmax = (hi[i] - x[i]) / d[i]
                            ib = i
                            bnd = hi[i]
                        elif d[i] < 0.0 and x[i] + tmax * d[i] < lo[i]:
                            tmax = (lo[i] - x[i]) / d[i]
                            ib = i
                            bnd = lo[i]
                    for i in range(n):
                        d[i] = tmax * d[i]
                    for i in range(n):
                        gd += g[i] * d[i]
            if not ok or not (gd < 0.0) or not math.isfinite(gd):
                # reset B to a scaled identity: the projected-gradient step
                restart = True
                ib = -1
                sc = _reset(B)
                d[:] = 0.0
                gd = 0.0
                for j in range(m):
                    i = free[j]
                    d[i] = min(max(x[i] - g[i] / sc, lo[i]), hi[i]) - x[i]
                    gd += g[i] * d[i]
                if not (gd < 0.0):
                    break
            # ---- backtracking line search on the segment x + t d (inside the box) from t = 1
            t = 1.0
            for _ in range(40):
                gs = 0.0
                ns = 0.0
                for i in range(n):
                    x_new[i] = _snap(x[i] + t * d[i], lo[i], hi[i])
                if ib >= 0 and t == 1.0:
                    x_new[ib] = bnd
                for i in range(n):
                    s[i] = x_new[i] - x[i]
                    gs += g[i] * s[i]
                    ns += s[i] * s[i]
                if ns == 0.0 or (math.sqrt(ns) <= xtol and not (ib >= 0 and t == 1.0)):
                    break
                if cnt >= cap:
                    out = True
                    break
                fv = _objective(x_new, args)
                if math.isnan(fv):
                    fv = math.inf
                if record:
                    Xrec[cnt] = x_new
                    frec[cnt] = fv
                cnt += 1
                if fv < best_f:
                    best_f = fv
                    best_x = x_new.copy()
                if fv <= target:
                    hit = True
                    break
                f_try = _fin(fv)
                if f_try <= f + _C1 * gs:
                    accepted = True
                    break
                # safeguarded quadratic interpolation of phi(t) = f(P(x + t d))
                den = 2.0 * (f_try - f - gs)
                r = 0.5
                if den > 0.0 and gs < 0.0:
                    r = min(0.5, max(0.1, -gs / den))
                t *= r
            if accepted or hit or out or restart:
                break
            restart = True
        if hit:
            status = ST_TARGET
            break
        if out:
            status = ST_OUT
            break
        if not accepted:
            status = ST_LINE_SEARCH
            break
        grew = False
        for i in range(n):
            if (x_new[i] == lo[i] and x[i] != lo[i]) or (x_new[i] == hi[i] and x[i] != hi[i]):
                grew = True
        fresh = restart
        first = False
        xg = x_new
        f_at = f_try
    return cnt, it, status, best_x.copy(), best_f


def bounded_qn_compiled(objective: CompiledObjective) -> Any:
    """The search compiled on ``objective``: call it as ``(objective.args, x0, lo, hi, ...)``
    with the arguments of ``_bounded_qn``."""
    return specialise(_bounded_qn, objective)


def bounded_qn_py(objective: Callable[..., float], objective_batch: Callable[..., None], args: Any, x0: np.ndarray,
                  lo: np.ndarray, hi: np.ndarray, central: bool, max_iter: int, ftol: float, gtol: float,
                  step_tol: float, relative_tol: bool, cap: int, target: float, Xrec: np.ndarray,
                  frec: np.ndarray, record: bool) -> tuple[int, int, int, np.ndarray, float]:
    """The same search run as Python with ``objective(x, args)`` and ``objective_batch(X, args, out)``.

    Arguments and result as in the compiled version (see ``_bounded_qn``).
    """
    run = rebind(_bounded_qn, {"_objective": objective, "_objective_batch": objective_batch,
                               "_fin": _fin.py_func, "_chol_solve": _chol_solve.py_func,
                               "_snap": _snap.py_func, "_reset": _reset.py_func}, "bounded_qn_py")
    return run(args, x0, lo, hi, central, max_iter, ftol, gtol, step_tol, relative_tol, cap, target,
               Xrec, frec, record)
