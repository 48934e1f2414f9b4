"""Evaluation-capped scipy local searches (the stand-ins for MATLAB's ``fmincon``).

BIRMIN's local phase and EBOwithCMAR's LS2 call ``fmincon`` in the reference code and add
its ``output.funcCount`` (finite-difference calls included) to the evaluation count.
scipy's ``trust-constr`` and ``SLSQP`` have no evaluation cap and report ``nfev`` without
the finite-difference calls when a numerical gradient is used, so :func:`capped_local_search`
wraps the objective itself:

* every call goes through :meth:`uavcore.optim.evaluator.Evaluator.scalar`, i.e. it is counted
  in the run's ``nfev`` and raises :class:`~uavcore.optim.evaluator.BudgetExhausted` once the
  run's budget (or another stop criterion) is spent;
* a per-search cap ``max_evals`` (``fmincon``'s ``MaxFunctionEvaluations``) is enforced by
  the wrapper, which stops scipy by raising a private exception;
* the best point seen by the wrapper is returned, whichever way the search ended (scipy
  gives no result when it is interrupted);
* the gradient is estimated by finite differences as ``fmincon`` does: forward (step
  ``sqrt(eps)·max(|x_i|, 1)``, stepping backwards at an upper bound; ``D`` evaluations) or
  central (``FiniteDifferenceType = 'central'``: step ``eps^(1/3)·max(|x_i|, 1)``, one-sided
  where a central step would leave the box, as fmincon does when it honours bounds; up to
  ``2·D`` evaluations). The perturbed points are evaluated as one batch through the
  evaluator (``batch_gradient=True``, the default: same count, much less overhead); with
  ``batch_gradient=False`` scipy's own point-by-point ``2-point`` / ``3-point`` scheme is
  used instead.

Points are clipped into the box before evaluation (both methods may step a hair outside
while estimating derivatives); non-finite costs are handed to scipy as ``1e300`` (a
finite stand-in, since both methods fail on ``inf``), while the evaluator records the
true value.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from uavcore.errors import InvalidOptionError
from uavcore.optim.evaluator import BudgetExhausted, Evaluator
from uavcore.optim.jit import JIT

__all__ = ["FD_TYPES", "LOCAL_METHODS", "LS_BACKENDS", "LocalResult", "capped_local_search", "compiled_local_search",
           "local_search", "projected_gradient"]

LOCAL_METHODS = ("trust-constr", "SLSQP")
"""The bounded scipy methods supported by :func:`capped_local_search`."""

FD_TYPES = ("forward", "central")
"""Finite-difference schemes of :func:`capped_local_search` (fmincon's ``FiniteDifferenceType``)."""

_BIG = 1e300


class _CapReached(Exception):
    """Raised inside the wrapped objective when the per-search cap is reached."""


@dataclass(frozen=True)
class LocalResult:
    """Outcome of one capped local search.

    Attributes:
        x: best point evaluated by the search (``x0`` if nothing was evaluated).
        f: its cost (``inf`` if nothing was evaluated).
        nfev: evaluations used by this search, finite-difference calls included.
        stopped: why the search ended: ``"converged"`` (first-order optimal: the projected
            gradient's max-norm ``<= tol·max(1, ||g(x0)||_inf)`` at the end, see
            :func:`projected_gradient`), ``"stalled"`` (the change of ``f`` or the step fell
            below its tolerance while the projected gradient did not), ``"line_search"`` (no
            acceptable step), ``"max_iter"`` (``max_iter`` iterations), ``"failed"`` (scipy
            ended for another reason), ``"cap"`` (``max_evals`` reached) or ``"budget"`` (the
            run's budget / stop criteria ended it).
    """

    x: np.ndarray
    f: float
    nfev: int
    stopped: str


def projected_gradient(x: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """The max-norm of the projected gradient: ``max |g_i|`` over the coordinates not held at a
    bound (``x_i`` at ``lower_i`` with ``g_i > 0`` or at ``upper_i`` with ``g_i < 0``; "at" within
    the compiled search's snapping tolerance, ``1e-12·max(1, |bound|)``), 0 if every one is held."""
    from uavcore.optim.local_kernels import BOUND_TOL

    pg = 0.0
    for xi, gi, lo, hi in zip(x.tolist(), g.tolist(), lower.tolist(), upper.tolist(), strict=True):
        at_lo = xi <= lo + BOUND_TOL * max(1.0, abs(lo))
        at_hi = xi >= hi - BOUND_TOL * max(1.0, abs(hi))
        if (at_lo and gi > 0.0) or (at_hi and gi < 0.0):
            continue
        pg = max(pg, abs(gi))
    return pg


def _check_fd_and_cap(fd: str, max_evals: int) -> None:
    """The checks both backends make: a known finite-difference type and a positive cap."""
    if fd not in FD_TYPES:
        msg = f"finite-difference type must be one of {FD_TYPES}, got {fd!r}"
        raise InvalidOptionError(msg)
    if max_evals < 1:
        msg = f"max_evals must be >= 1, got {max_evals}"
        raise InvalidOptionError(msg)


def capped_local_search(ev: Evaluator, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, *,
                        method: str = "trust-constr", max_evals: int = 3000, max_iter: int = 1000,
                        tol: float = 1e-6, step_tol: float = 1e-10,
                        fd: str = "forward", batch_gradient: bool = True,
                        relative_tol: bool = True) -> LocalResult:
    """Run a bounded scipy local search from ``x0`` with every evaluation counted by ``ev``.

    Args:
        ev: the run's evaluator (all calls go through :meth:`Evaluator.scalar`).
        x0: start point (clipped into the box).
        lower, upper: box bounds.
        method: ``"trust-constr"`` (interior-point-like; BIRMIN's ``fmincon`` default) or
            ``"SLSQP"`` (EBOwithCMAR's ``fmincon`` SQP).
        max_evals: per-search cap on evaluations (finite differences included).
        max_iter: scipy iteration limit (``MaxIterations``).
        tol: optimality / function tolerance (``OptimalityTolerance``; SLSQP ``ftol``).
        step_tol: step tolerance (``StepTolerance``; trust-constr ``xtol``).
        fd: ``"forward"`` (fmincon's default) or ``"central"`` finite differences.
        batch_gradient: evaluate the forward-difference points as one batch (see above).
        relative_tol: scale the optimality tolerance by ``max(1, ||grad f(x0)||_inf)``, as
            ``fmincon`` measures first-order optimality relative to the start (needs
            ``batch_gradient``; the start gradient is reused by scipy, not re-evaluated),
            and the step tolerance by ``1 + ||x0||`` (fmincon's relative ``StepTolerance``;
            trust-constr's ``xtol`` is absolute).

    Returns:
        A :class:`LocalResult`; the run's best point is tracked by ``ev`` as usual.

    Raises:
        InvalidOptionError: unknown ``method`` or ``fd``, or non-positive ``max_evals``.
    """
    if method not in LOCAL_METHODS:
        msg = f"local search method must be one of {LOCAL_METHODS}, got {method!r}"
        raise InvalidOptionError(msg)
    _check_fd_and_cap(fd, max_evals)
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    x_start = np.clip(np.asarray(x0, dtype=np.float64), lo, hi)
    state = {"n": 0, "f": math.inf, "x": x_start.copy()}

    def fun(x: np.ndarray) -> float:
        if state["n"] >= max_evals:
            raise _CapReached
        xc = np.clip(np.asarray(x, dtype=np.float64), lo, hi)
        f = ev.scalar(xc)  # raises BudgetExhausted when the run must stop
        state["n"] += 1
        if f < state["f"]:
            state["f"] = f
            state["x"] = xc.copy()
        return f if math.isfinite(f) else _BIG

    sqrt_eps = math.sqrt(np.finfo(np.float64).eps)
    cbrt_eps = float(np.finfo(np.float64).eps) ** (1.0 / 3.0)
    last: dict[str, object] = {"x": None, "f": math.nan}

    def fun_cached(x: np.ndarray) -> float:
        f = fun(x)
        last["x"] = np.array(x, dtype=np.float64)
        last["f"] = f
        return f

    jcache: dict[str, object] = {"x": None, "g": None}

    def jac(x: np.ndarray) -> np.ndarray:
        x = np.clip(np.asarray(x, dtype=np.float64), lo, hi)
        jx = jcache["x"]
        if isinstance(jx, np.ndarray) and np.array_equal(jx, x):
            return np.array(jcache["g"])
        g = _jac(x)
        jcache["x"], jcache["g"] = x.copy(), g.copy()
        return g

    def _jac(x: np.ndarray) -> np.ndarray:
        lx = last["x"]
        f0 = last["f"] if isinstance(lx, np.ndarray) and np.array_equal(lx, x) else fun_cached(x)
        dim = x.size
        diag = np.arange(dim)
        # a step per coordinate (forward, or backward where it would leave the box) and, for
        # central differences, a second point x - h e_i where both fit in the box
        h = (cbrt_eps if fd == "central" else sqrt_eps) * np.maximum(np.abs(x), 1.0)
        step = np.where(x + h <= hi, h, -h)
        cols = np.flatnonzero((x + h <= hi) & (x - h >= lo)) if fd == "central" else np.empty(0, dtype=np.int64)
        n_pts = dim + cols.size
        if state["n"] + n_pts > max_evals:
            raise _CapReached
        X = np.repeat(x[None, :], n_pts, axis=0)
        X[diag, diag] += step
        X[dim + np.arange(cols.size), cols] -= h[cols]
        n0 = ev.nfev
        fx = ev(X)
        used = ev.nfev - n0
        state["n"] += used
        i = int(np.argmin(fx))
        if fx[i] < state["f"]:
            state["f"] = float(fx[i])
            state["x"] = X[i].copy()
        if used < n_pts:  # truncated by the budget (or another stop criterion)
            raise BudgetExhausted
        fx = np.where(np.isfinite(fx), fx, _BIG)
        g = (fx[:dim] - float(f0)) / step  # type: ignore[arg-type]
        g[cols] = (fx[cols] - fx[dim:]) / (2.0 * h[cols])
        return g

    scipy_fd = "3-point" if fd == "central" else "2-point"
    try:
        gtol, xtol = tol, step_tol
        if relative_tol:
            nx = 0.0
            for v in x_start.tolist():  # (a fixed-order sum: the same bits on every machine)
                nx += v * v
            xtol = step_tol * (1.0 + math.sqrt(nx))
            if batch_gradient:
                gtol = tol * max(1.0, float(np.max(np.abs(jac(x_start)))))
        from scipy.optimize import Bounds, minimize  # here: importing scipy.optimize takes 0.3-1 s

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if method == "trust-constr":
                res = minimize(fun_cached if batch_gradient else fun, x_start, method="trust-constr",
                               jac=jac if batch_gradient else scipy_fd, bounds=Bounds(lo, hi),
                               options={"maxiter": max_iter, "gtol": gtol, "xtol": xtol, "verbose": 0})
            else:
                res = minimize(fun_cached if batch_gradient else fun, x_start, method="SLSQP",
                               jac=jac if batch_gradient else scipy_fd, bounds=list(zip(lo, hi)),
                               options={"maxiter": max_iter, "ftol": tol})
        stopped = _scipy_verdict(method, int(res.status), np.clip(np.asarray(res.x, dtype=np.float64), lo, hi),
                                 jcache, lo, hi, gtol)
    except _CapReached:
        stopped = "cap"
    except BudgetExhausted:
        stopped = "budget"
    return LocalResult(x=state["x"], f=float(state["f"]), nfev=int(state["n"]), stopped=stopped)


def _scipy_verdict(method: str, status: int, x: np.ndarray, jcache: dict[str, object], lo: np.ndarray,
                   hi: np.ndarray, gtol: float) -> str:
    """The ``stopped`` string of a scipy search that finished, from its status.

    trust-constr's own success (status 1) is a first-order test on its Lagrangian (the bounds
    enter as barrier terms, so its final point lies inside the box near an active bound): it
    is kept. SLSQP's success (status 0) is a test on the change of ``f`` or the step, not on
    the gradient: it is ``"converged"`` only when the projected gradient at scipy's final
    point (when its gradient was evaluated there, ``batch_gradient``) is ``<= gtol``, else
    ``"stalled"``.
    """
    if method == "trust-constr":
        return {1: "converged", 2: "stalled", 0: "max_iter"}.get(status, "failed")
    if status == 0:
        jx = jcache["x"]
        if isinstance(jx, np.ndarray) and np.array_equal(jx, x):
            g = np.asarray(jcache["g"], dtype=np.float64)
            return "converged" if projected_gradient(x, g, lo, hi) <= gtol else "stalled"
        return "converged"
    return {9: "max_iter", 8: "line_search"}.get(status, "failed")


LS_BACKENDS = ("compiled", "scipy")
"""Local-search backends: the compiled projected quasi-Newton search of
:mod:`uavcore.optim.local_kernels` (default) or the scipy stand-in above (test oracle)."""


def compiled_local_search(ev: Evaluator, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, *,
                          max_evals: int = 3000, max_iter: int = 1000, tol: float = 1e-6,
                          step_tol: float = 1e-10, fd: str = "forward", relative_tol: bool = True,
                          use_numba: bool = True, method: str | None = None) -> LocalResult:
    """Bounded projected-BFGS local search from ``x0`` with every evaluation counted by ``ev``.

    Same semantics as :func:`capped_local_search` (per-search cap ``max_evals``, finite
    differences as one batch with the same steps and one-sided rules, points clipped into
    the box, the best point returned, ``tol`` / ``step_tol`` relative as there), with one
    method for both scipy methods (``method`` is accepted and ignored): the projected
    quasi-Newton search of :mod:`uavcore.optim.local_kernels`. Converged (``"converged"``)
    only on the projected gradient (``<= tol·max(1, ||g(x0)||_inf)``); it also stops, with its
    own ``stopped``, on an absolute change of ``f`` ``<= tol`` (SLSQP's ``ftol``) or a step
    ``<= step_tol·(1 + ||x0||)`` that persists after a restart (``"stalled"``), on a failed
    line search (``"line_search"``), after ``max_iter`` iterations (``"max_iter"``), on the cap
    (``"cap"``) or on the run's stop criteria (``"budget"``).

    On a problem with a compiled objective (``compiled_objective()``; a :class:`uavcore.Problem`:
    the cost kernel) the whole search runs compiled on it (the gradient batch through its
    serial batch kernel) and its points are handed to the
    evaluator afterwards (:meth:`Evaluator.tell_external`: counted, best and history
    updated exactly as if evaluated one by one); the time of the compiled call is counted as
    kernel time, as for NM. The wall-time limit and ``should_stop`` are checked before the
    search, a target at every evaluation. Other problems run the same code as Python
    through the evaluator.

    Raises:
        InvalidOptionError: unknown ``fd`` or non-positive ``max_evals``.
    """
    from uavcore.optim import local_kernels as lk
    from uavcore.optim._scalar import scalar_objective

    del method
    _check_fd_and_cap(fd, max_evals)
    lo = np.ascontiguousarray(lower, dtype=np.float64)
    hi = np.ascontiguousarray(upper, dtype=np.float64)
    x_start = np.clip(np.asarray(x0, dtype=np.float64), lo, hi)
    if ev.done:
        return LocalResult(x=x_start, f=math.inf, nfev=0, stopped="budget")
    cap = min(int(max_evals), ev.remaining)
    target = -math.inf if ev.target is None else float(ev.target)
    obj = scalar_objective(ev.problem, ev, use_numba)
    central = fd == "central"
    d = x_start.size
    if obj.compiled is not None:
        run = lk.bounded_qn_compiled(obj.compiled)
        Xrec, frec = np.empty((cap, d)), np.empty(cap)
        t, j = time.perf_counter(), JIT.seconds
        cnt, _, status, bx, bf = run(obj.args, x_start, lo, hi, central, int(max_iter), float(tol), float(tol),
                                     float(step_tol), bool(relative_tol), cap, target, Xrec, frec, True)
        ev.add_kernel_time(t, j)
        ev.tell_external(Xrec[:cnt], frec[:cnt])
    else:
        n0 = ev.nfev

        def one(x: np.ndarray, args: object) -> float:
            if ev.done:
                raise BudgetExhausted
            return float(ev(x[None, :])[0])

        def batch(X: np.ndarray, args: object, out: np.ndarray) -> None:
            if ev.done:
                raise BudgetExhausted
            out[:] = ev(X)

        empty = np.empty((0, d))
        try:
            cnt, _, status, bx, bf = lk.bounded_qn_py(one, batch, None, x_start, lo, hi, central, int(max_iter),
                                                      float(tol), float(tol), float(step_tol), bool(relative_tol),
                                                      cap, target, empty, np.empty(0), False)
        except BudgetExhausted:
            # the run stopped (time limit, cancellation) inside the search: the evaluator
            # already holds the best point
            nf = ev.nfev - n0
            return LocalResult(x=ev.best_x.copy() if ev.best_x is not None else x_start, f=float(ev.best_f),
                               nfev=nf, stopped="budget")
    if status == lk.ST_OUT:
        stopped = "budget" if cap < max_evals else "cap"
    elif status == lk.ST_TARGET:
        stopped = "budget"
    else:
        stopped = {lk.ST_CONVERGED: "converged", lk.ST_STALLED: "stalled", lk.ST_LINE_SEARCH: "line_search",
                   lk.ST_MAX_ITER: "max_iter"}[status]
    return LocalResult(x=np.asarray(bx, dtype=np.float64), f=float(bf), nfev=int(cnt), stopped=stopped)


def local_search(ev: Evaluator, x0: np.ndarray, lower: np.ndarray, upper: np.ndarray, *,
                 backend: str = "compiled", **kw: object) -> LocalResult:
    """Dispatch to :func:`compiled_local_search` (``backend="compiled"``) or
    :func:`capped_local_search` (``"scipy"``) with the same keyword arguments.

    Raises:
        InvalidOptionError: unknown ``backend``.
    """
    if backend == "compiled":
        return compiled_local_search(ev, x0, lower, upper, **kw)  # type: ignore[arg-type]
    if backend == "scipy":
        return capped_local_search(ev, x0, lower, upper, **kw)  # type: ignore[arg-type]
    msg = f"local-search backend must be one of {LS_BACKENDS}, got {backend!r}"
    raise InvalidOptionError(msg)
