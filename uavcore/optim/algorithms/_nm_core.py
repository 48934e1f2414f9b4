"""The fminsearch clone (Lagarias et al. 1998, MATLAB ``fminsearch``) used by :mod:`.nm`.

Written once, as plain Python calling the module-level name ``_objective(x, args)``
(unbound here; see :mod:`uavcore.optim._scalar`):

* :func:`fminsearch_compiled` is that code compiled (and cached) by Numba on a problem's
  :class:`~uavcore.optim.problems.CompiledObjective` (one specialisation per objective);
* :func:`fminsearch` runs the *same code object* as ordinary Python with ``_objective``
  rebound to any Python callable (generic problems, the scipy comparison test).
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from uavcore.optim._scalar import rebind, specialise
from uavcore.optim._scalar import unbound_objective as _objective
from uavcore.optim.problems import CompiledObjective

__all__ = ["fminsearch", "fminsearch_compiled"]

_EPS = 2.220446049250313e-16


@nb.njit(cache=True)
def _eps_of(v):
    """MATLAB ``eps(v)``: the spacing of doubles at ``|v|``."""
    a = abs(v)
    if a == 0.0 or not math.isfinite(a):
        return 4.9406564584124654e-324 if a == 0.0 else math.inf
    e = math.floor(math.log2(a))
    return 2.0 ** (e - 52)


@nb.njit(cache=True, inline="always")
def _seen(yc, fy, cnt, best_f, best_x, Xrec, frec, record):
    """Book-keeping of one evaluated (clamped) point: record it, count it, keep the best."""
    if record:
        Xrec[cnt] = yc
        frec[cnt] = fy
    if fy < best_f:
        return cnt + 1, fy, yc
    return cnt + 1, best_f, best_x


def _fminsearch(args, x0, lo, hi, tolx, tolf, maxfev, maxiter, cap, target, Xrec, frec, record):
    """Nelder–Mead as in MATLAB ``fminsearch`` on ``_objective(clip(x, lo, hi), args)``.

    Initial simplex: ``x0`` plus 5 % of each coordinate (0.00025 for a zero coordinate);
    coefficients 1 / 2 / 0.5 / 0.5; stable sorts; stop when ``max|f1 - fi| <=
    max(tolf, 10 eps(f1))`` and ``max||vi - v1||_inf <= max(tolx, 10 eps(max v1))``, or
    after ``maxfev`` evaluations / ``maxiter`` iterations (checked per iteration as in
    MATLAB). Never evaluates more than ``cap`` points (hard budget), and stops as soon as
    a value ``<= target`` is seen. The objective sees ``x`` clamped into the box.

    Returns:
        ``(n_evals, n_iter, best_x (clamped), best_f)``; when ``record`` the clamped points
        and their values are written to ``Xrec[:n_evals]``, ``frec[:n_evals]``.
    """
    n = x0.shape[0]
    v = np.empty((n + 1, n))
    fv = np.empty(n + 1)
    cnt = 0
    best_f = math.inf
    best_x = np.minimum(np.maximum(x0, lo), hi)
    stop = False
    # ---- initial simplex
    for j in range(n + 1):
        y = x0.copy()
        if j > 0:
            if y[j - 1] != 0.0:
                y[j - 1] = 1.05 * y[j - 1]
            else:
                y[j - 1] = 0.00025
        v[j] = y
        if cnt >= cap:
            stop = True
            fv[j] = math.inf
            continue
        yc = np.minimum(np.maximum(y, lo), hi)
        fy = _objective(yc, args)
        cnt, best_f, best_x = _seen(yc, fy, cnt, best_f, best_x, Xrec, frec, record)
        fv[j] = fy
        if fy <= target:
            stop = True
    if stop:
        return cnt, 0, best_x, best_f
    order = np.argsort(fv, kind="mergesort")
    fv = fv[order]
    v = v[order]
    itercount = 1
    xbar = np.empty(n)
    while cnt < maxfev and itercount < maxiter:
        fmax = 0.0
        for j in range(1, n + 1):
            if fv[j] != fv[0]:  # (equal infinities differ by 0, not NaN)
                fmax = max(fmax, abs(fv[0] - fv[j]))
        xmax = 0.0
        for j in range(1, n + 1):
            for k in range(n):
                xmax = max(xmax, abs(v[j, k] - v[0, k]))
        if fmax <= max(tolf, 10.0 * _eps_of(fv[0])) and xmax <= max(tolx, 10.0 * _eps_of(np.max(v[0]))):
            break
        for k in range(n):
            s = 0.0
            for j in range(n):
                s += v[j, k]
            xbar[k] = s / n
        # one iteration; each evaluation checks the hard cap first
        xr = 2.0 * xbar - v[n]
        if cnt >= cap:
            break
        xrc = np.minimum(np.maximum(xr, lo), hi)
        fxr = _objective(xrc, args)
        cnt, best_f, best_x = _seen(xrc, fxr, cnt, best_f, best_x, Xrec, frec, record)
        if fxr <= target:
            break
        shrink = False
        if fxr < fv[0]:
            xe = 3.0 * xbar - 2.0 * v[n]
            if cnt >= cap:
                break
            xec = np.minimum(np.maximum(xe, lo), hi)
            fxe = _objective(xec, args)
            cnt, best_f, best_x = _seen(xec, fxe, cnt, best_f, best_x, Xrec, frec, record)
            if fxe <= target:
                break
            if fxe < fxr:
                v[n] = xe
                fv[n] = fxe
            else:
                v[n] = xr
                fv[n] = fxr
        elif fxr < fv[n - 1]:
            v[n] = xr
            fv[n] = fxr
        else:
            if fxr < fv[n]:
                xc = 1.5 * xbar - 0.5 * v[n]  # outside contraction
            else:
                xc = 0.5 * xbar + 0.5 * v[n]  # inside contraction
            if cnt >= cap:
                break
            xcc = np.minimum(np.maximum(xc, lo), hi)
            fxc = _objective(xcc, args)
            cnt, best_f, best_x = _seen(xcc, fxc, cnt, best_f, best_x, Xrec, frec, record)
            if fxc <= target:
                break
            if fxr < fv[n]:
                accept = fxc <= fxr
            else:
                accept = fxc < fv[n]
            if accept:
                v[n] = xc
                fv[n] = fxc
            else:
                shrink = True
        if shrink:
            for j in range(1, n + 1):
                v[j] = v[0] + 0.5 * (v[j] - v[0])
                if cnt >= cap:
                    stop = True
                    break
                yc = np.minimum(np.maximum(v[j], lo), hi)
                fy = _objective(yc, args)
                cnt, best_f, best_x = _seen(yc, fy, cnt, best_f, best_x, Xrec, frec, record)
                fv[j] = fy
                if fy <= target:
                    stop = True
                    break
            if stop:
                break
        order = np.argsort(fv, kind="mergesort")
        fv = fv[order]
        v = v[order]
        itercount += 1
    return cnt, itercount, best_x.copy(), best_f


def fminsearch_compiled(objective: CompiledObjective) -> Any:
    """``fminsearch`` compiled on ``objective``: call it as ``(objective.args, x0, lo, hi, ...)``
    with the arguments of ``_fminsearch``."""
    return specialise(_fminsearch, objective)


def fminsearch(fun, args, x0, lo, hi, tolx, tolf, maxfev, maxiter, cap, target, Xrec, frec, record):
    """The same fminsearch code run as Python with the objective ``fun(x, args)``.

    Arguments and result as in the compiled version (see ``_fminsearch``).
    """
    # plain Python book-keeping too
    run = rebind(_fminsearch, {"_objective": fun, "_seen": _seen.py_func}, "fminsearch_py")
    return run(args, x0, lo, hi, tolx, tolf, maxfev, maxiter, cap, target, Xrec, frec, record)
