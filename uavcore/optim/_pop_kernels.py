"""Numba kernels of the population-based optimizers' per-generation steps.

The orchestration (selection, memories, archives, LPSR, evaluation through the
:class:`~uavcore.optim.evaluator.Evaluator`) stays in Python; these kernels fuse the parts that
touch every coordinate of every individual (index draws, mutation, midpoint repair,
crossover, PSO moves), so that the Python overhead per generation does not depend on the
population size. Random numbers come from the run's :class:`numpy.random.Generator`
(Numba draws from the same bit generator and advances its state).

Conventions (as in :mod:`uavcore.optim.common` and the reference codes): index draws are
uniform and redrawn until distinct (``Gen_R`` / ``gnR1R2``); midpoint repair
``(parent + bound) / 2``; binomial crossover takes the mutant where ``U < CR`` or at the
forced ``jrand``.
"""

from __future__ import annotations

import ctypes
import math

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["de_rand1_bin", "current_to_pbest_bin", "shade_parameters", "pso_move", "repair_crossover",
           "generator_handle", "handle_random", "memory_update", "archive_add", "archive_truncate",
           "keep_best", "replace_rows", "lshade_trials_h", "lshade_generation_h", "pso_step_h",
           "cma_update", "spacma_trials_h", "spacma_generation_h", "eade_generation_h"]


@nb.njit(cache=True, inline="always")
def _repair(v, parent, lo, hi):  # noqa: ANN001, ANN202
    if v < lo:
        return 0.5 * (parent + lo)
    if v > hi:
        return 0.5 * (parent + hi)
    return v


@nb.njit(cache=True, inline="always")
def _index(u, n):  # noqa: ANN001, ANN202
    """``floor(u * n)`` as MATLAB's ``floor(rand * n) + 1`` (0-based), guarded against u = 1."""
    return min(int(math.floor(u * n)), n - 1)


@nb.njit(cache=True)
def de_rand1_bin(rng, X, F, CR, lo, hi):  # noqa: ANN001, ANN201
    """DE/rand/1/bin trial vectors: ``r1, r2, r3`` distinct and ``!= i``; ``v = x_r1 + F (x_r2 -
    x_r3)``; midpoint repair against ``x_i``; binomial crossover with ``CR`` -> ``U[NP, D]``.

    The uniforms are drawn in bulk (one ``(NP, D)`` block for the crossover, one ``(NP, 4)``
    block for the indices and ``jrand``); a colliding index is redrawn until distinct.
    """
    NP, D = X.shape
    U = np.empty_like(X)
    Uc = rng.random((NP, D))
    Ui = rng.random((NP, 4))
    for i in range(NP):
        r1 = _index(Ui[i, 0], NP)
        while r1 == i:
            r1 = _index(rng.random(), NP)
        r2 = _index(Ui[i, 1], NP)
        while r2 == i or r2 == r1:
            r2 = _index(rng.random(), NP)
        r3 = _index(Ui[i, 2], NP)
        while r3 == i or r3 == r1 or r3 == r2:
            r3 = _index(rng.random(), NP)
        jr = _index(Ui[i, 3], D)
        for k in range(D):
            if k == jr or Uc[i, k] < CR:
                v = X[r1, k] + F * (X[r2, k] - X[r3, k])
                U[i, k] = _repair(v, X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]
    return U


@nb.njit(cache=True)
def current_to_pbest_bin(rng, X, popAll, order, pnp, F, CR, lo, hi, V, given):  # noqa: ANN001, ANN201, PLR0913
    """current-to-pbest/1 with archive, midpoint repair and binomial crossover -> ``U[NP, D]``.

    Row ``i`` with ``given[i]`` uses the supplied mutant ``V[i]`` instead (e.g. a CMA-ES
    sample in LSHADE-SPACMA); it is repaired and crossed over the same way. Otherwise
    ``v = x_i + F_i (x_pbest - x_i + x_r1 - a_r2)`` with ``r1 != i`` from P, ``r2 != i, r1``
    from P ∪ A (``popAll``), and pbest uniform among the ``pnp`` best (``order``).
    Uniforms are drawn in bulk as in :func:`de_rand1_bin`.
    """
    U = np.empty_like(X)
    _current_to_pbest_into(rng, X, X.shape[0], popAll, popAll.shape[0], popAll[popAll.shape[0]:], order, pnp, F, CR, lo, hi, V,
                           given, U)
    return U


@nb.njit(cache=True)
def _current_to_pbest_into(rng, X, NP, Q1, n1, Q2, order, pnp, F, CR, lo, hi, V, given, U):  # noqa: ANN001, ANN202, PLR0913
    """:func:`current_to_pbest_bin` on ``X[:NP]`` into ``U[:NP]``, with P ∪ A given as two
    buffers without concatenating them: row ``r`` of P ∪ A is ``Q1[r]`` for ``r < n1``, else
    ``Q2[r - n1]``; its size is ``n1 + len(Q2)`` (pass a ``Q2[:nA]`` view)."""
    D = X.shape[1]
    NA = n1 + Q2.shape[0]
    v = np.empty(D)
    Uc = rng.random((NP, D))
    Ui = rng.random((NP, 4))
    for i in range(NP):
        if given[i]:
            for k in range(D):
                v[k] = V[i, k]
        else:
            r1 = _index(Ui[i, 0], NP)
            while r1 == i:
                r1 = _index(rng.random(), NP)
            r2 = _index(Ui[i, 1], NA)
            while r2 == i or r2 == r1:
                r2 = _index(rng.random(), NA)
            pb = order[_index(Ui[i, 2], pnp)]
            Fi = F[i]
            if r2 < n1:
                for k in range(D):
                    v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - Q1[r2, k])
            else:
                for k in range(D):
                    v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - Q2[r2 - n1, k])
        jr = _index(Ui[i, 3], D)
        cr = CR[i]
        for k in range(D):
            if k == jr or Uc[i, k] < cr:
                U[i, k] = _repair(v[k], X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]


@nb.njit(cache=True)
def repair_crossover(rng, X, V, CR, lo, hi):  # noqa: ANN001, ANN201
    """Midpoint repair of mutants ``V`` against ``X`` and binomial crossover with per-row ``CR``."""
    NP, D = X.shape
    U = np.empty_like(X)
    Uc = rng.random((NP, D))
    Uj = rng.random(NP)
    for i in range(NP):
        jr = _index(Uj[i], D)
        for k in range(D):
            if k == jr or Uc[i, k] < CR[i]:
                U[i, k] = _repair(V[i, k], X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]
    return U


@nb.njit(cache=True)
def shade_parameters(rng, M_F, M_CR, NP, f_uniform_lo, f_uniform_hi):  # noqa: ANN001, ANN201
    """SHADE parameters for ``NP`` individuals from the memories.

    Per individual: a uniform slot ``s``; ``CR ~ N(M_CR[s], 0.1)`` clipped to [0, 1] (0 when
    ``M_CR[s] == -1``); ``F ~ Cauchy(M_F[s], 0.1)`` resampled while ``<= 0`` and truncated at
    1 - or, when ``f_uniform_hi > f_uniform_lo``, ``F ~ U(f_uniform_lo, f_uniform_hi)``
    (ELSHADE-SPACMA's first half). Returns ``(slots, F, CR)``.
    """
    H = M_F.shape[0]
    slots = np.empty(NP, dtype=np.int64)
    F = np.empty(NP)
    CR = np.empty(NP)
    Us = rng.random(NP)
    Zc = rng.standard_normal(NP)
    Uf = rng.random(NP)
    for i in range(NP):
        s = _index(Us[i], H)
        slots[i] = s
        mcr = M_CR[s]
        if mcr == -1.0:
            CR[i] = 0.0
        else:
            CR[i] = min(max(mcr + 0.1 * Zc[i], 0.0), 1.0)
        if f_uniform_hi > f_uniform_lo:
            F[i] = f_uniform_lo + (f_uniform_hi - f_uniform_lo) * Uf[i]
        else:
            fi = M_F[s] + 0.1 * math.tan(math.pi * (Uf[i] - 0.5))
            while fi <= 0.0:
                fi = M_F[s] + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
            F[i] = min(fi, 1.0)
    return slots, F, CR


@nb.njit(cache=True)
def pso_move(rng, pos, vel, pbest, gbest, w, c1, c2, vmax, lo, hi, reset_fraction):  # noqa: ANN001, ANN201, PLR0913
    """One synchronous inertia-PSO move in place (Kůdela ``alg_PSO.m``): ``v = w v + c1 U
    (pbest - x) + c2 U' (gbest - x)`` clamped to ``±vmax``; ``x += v``; a coordinate below
    ``lo`` is reset to ``lo + reset_fraction * range * U``, above ``hi`` to ``hi -
    reset_fraction * range * U``."""
    NP, D = pos.shape
    R1 = rng.random((NP, D))
    R2 = rng.random((NP, D))
    for i in range(NP):
        for k in range(D):
            vk = (w * vel[i, k] + c1 * R1[i, k] * (pbest[i, k] - pos[i, k])
                  + c2 * R2[i, k] * (gbest[k] - pos[i, k]))
            vk = min(max(vk, -vmax[k]), vmax[k])
            vel[i, k] = vk
            x = pos[i, k] + vk
            if x < lo[k]:
                x = lo[k] + reset_fraction * (hi[k] - lo[k]) * rng.random()
            elif x > hi[k]:
                x = hi[k] - reset_fraction * (hi[k] - lo[k]) * rng.random()
            pos[i, k] = x


# --------------------------------------------------------------------------- Generator handle
# Passing a numpy.random.Generator to a Numba function costs ~10 µs per call (the unboxing goes
# through the bit generator's ``ctypes`` interface in Python each time), as much as a whole
# generation of the cost kernel at population 100. :func:`generator_handle` reads that interface
# once per run into a small ``uint64`` array; :func:`_handle_generator` turns it back into a Numba
# ``Generator`` value inside compiled code. Draws then come from - and advance - the run's own bit
# generator, exactly as ``rng.random()`` / ``rng.standard_normal()`` would in Python.

_GENERATOR_T = nb.types.NumPyRandomGeneratorType("generator")
_BITGEN_T = nb.types.NumPyRandomBitGeneratorType("bit_generator")


def generator_handle(rng: np.random.Generator) -> np.ndarray:
    """A cheap-to-pass handle on ``rng``'s bit generator for the ``*_h`` kernels.

    The handle holds raw addresses (state, ``next_uint64/uint32/double``): it is valid only
    while ``rng`` is alive and must not be stored beyond the run that owns ``rng``.

    Args:
        rng: the run's generator.

    Returns:
        ``uint64[6]``: state address, state pointer, the three ``next_*`` function pointers
        and the bit generator pointer (the fields Numba's own unboxing reads).

    Raises:
        TypeError: ``rng`` is not a :class:`numpy.random.Generator`.
    """
    if not isinstance(rng, np.random.Generator):
        msg = f"generator_handle needs a numpy.random.Generator, got {type(rng).__name__}"
        raise TypeError(msg)
    ct = rng.bit_generator.ctypes

    def addr(fn: object) -> int:
        return int(ctypes.cast(fn, ctypes.c_void_p).value or 0)

    return np.array([ct.state_address, ct.state.value, addr(ct.next_uint64), addr(ct.next_uint32),
                     addr(ct.next_double), ct.bit_generator.value], dtype=np.uint64)


@intrinsic
def _handle_generator(typingctx, handle):  # noqa: ANN001, ANN202, ARG001
    """Numba ``Generator`` value from a :func:`generator_handle` array (no Python object)."""
    if not (isinstance(handle, nb.types.Array) and handle.dtype == nb.types.uint64 and handle.ndim == 1):
        return None
    sig = _GENERATOR_T(handle)

    def codegen(context, builder, sig, args):  # noqa: ANN001, ANN202
        arr = context.make_array(sig.args[0])(context, builder, args[0])
        uintp = context.get_value_type(nb.types.uintp)

        def load(i):  # noqa: ANN001, ANN202
            v = builder.load(builder.gep(arr.data, [ir.Constant(ir.IntType(64), i)]))
            return v if v.type == uintp else builder.trunc(v, uintp)

        bg = cgutils.create_struct_proxy(_BITGEN_T)(context, builder)
        bg.parent = cgutils.get_null_value(bg.parent.type)
        bg.state_address = load(0)
        bg.state = load(1)
        bg.fnptr_next_uint64 = load(2)
        bg.fnptr_next_uint32 = load(3)
        bg.fnptr_next_double = load(4)
        bg.bit_generator = load(5)
        gen = cgutils.create_struct_proxy(_GENERATOR_T)(context, builder)
        gen.bit_generator = bg._getvalue()
        gen.meminfo = cgutils.get_null_value(gen.meminfo.type)  # borrowed: no reference held
        gen.parent = cgutils.get_null_value(gen.parent.type)
        return gen._getvalue()

    return sig, codegen


@nb.njit(cache=True)
def handle_random(h, n):  # noqa: ANN001, ANN201
    """``n`` uniforms drawn through a handle (equal to ``rng.random(n)``; for tests)."""
    rng = _handle_generator(h)
    return rng.random(n)


# --------------------------------------------------------------------------- SHADE bookkeeping
@nb.njit(cache=True)
def _lehmer(v, w, n):  # noqa: ANN001, ANN202
    """:func:`uavcore.optim.common.weighted_lehmer_mean` of ``v[:n]`` with weights ``w[:n]``."""
    any_inf = False
    for i in range(n):
        if math.isinf(w[i]):
            any_inf = True
    s = 0.0
    for i in range(n):
        s += (1.0 if math.isinf(w[i]) else 0.0) if any_inf else w[i]
    num = 0.0
    den = 0.0
    for i in range(n):
        if not (s > 0.0):
            wi = 1.0 / n
        elif any_inf:
            wi = (1.0 if math.isinf(w[i]) else 0.0) / s
        else:
            wi = w[i] / s
        den += wi * v[i]
        num += wi * v[i] * v[i]
    return 0.0 if den == 0.0 else num / den


@nb.njit(cache=True)
def memory_update(M_F, M_CR, k, S_F, S_CR, W, n):  # noqa: ANN001, ANN201
    """In-place :meth:`uavcore.optim.common.SuccessMemory.update` (L-SHADE defaults: weighted
    Lehmer means, terminal ``M_CR = -1``, all slots cycled) with the first ``n`` successes.

    Returns the next slot (``k`` unchanged when ``n == 0``).
    """
    if n == 0:
        return k
    M_F[k] = _lehmer(S_F, W, n)
    mx = S_CR[0]
    for i in range(1, n):
        mx = max(mx, S_CR[i])
    if M_CR[k] == -1.0 or mx == 0.0:
        M_CR[k] = -1.0
    else:
        M_CR[k] = _lehmer(S_CR, W, n)
    return (k + 1) % M_F.shape[0]


@nb.njit(cache=True, inline="always")
def _row_hash(x):  # noqa: ANN001, ANN202
    b = x.view(np.uint64)
    hsh = np.uint64(0)
    for j in range(b.shape[0]):
        m = (np.uint64(j + 1) * np.uint64(0x9E3779B97F4A7C15)) | np.uint64(1)
        hsh += b[j] * m
    return hsh


@nb.njit(cache=True)
def archive_truncate(rng, A, hA, nA, cap):  # noqa: ANN001, ANN201
    """Drop ``nA - cap`` uniformly chosen rows of the archive ``A[:nA]`` (order kept) -> new size.

    The kept rows are a uniform random subset, as ``sort(permutation(nA)[:cap])`` in
    :meth:`uavcore.optim.common.Archive.resize` (a partial Fisher-Yates over the removals).
    """
    if nA <= cap:
        return nA
    cap = max(cap, 0)
    n_rm = nA - cap
    idx = np.arange(nA)
    for t in range(n_rm):
        j = t + _index(rng.random(), nA - t)
        idx[t], idx[j] = idx[j], idx[t]
    drop = np.zeros(nA, dtype=np.bool_)
    for t in range(n_rm):
        drop[idx[t]] = True
    m = 0
    for i in range(nA):
        if not drop[i]:
            if m != i:
                A[m] = A[i]
                hA[m] = hA[i]
            m += 1
    return m


@nb.njit(cache=True)
def archive_add(rng, A, hA, nA, cap, X, sel, nsel):  # noqa: ANN001, ANN201, PLR0913
    """Append rows ``X[sel[:nsel]]`` to the archive ``A[:nA]`` (hashes ``hA``), skipping exact
    (bitwise) duplicates of rows already there or added before, then truncate at random to
    ``cap`` -> new size. Same semantics as :meth:`uavcore.optim.common.Archive.add`.

    ``A`` needs room for ``nA + nsel`` rows before the truncation.
    """
    D = A.shape[1]
    tsize = 1
    while tsize < 2 * (nA + nsel) + 2:
        tsize *= 2
    table = np.zeros(tsize, dtype=np.int64)  # row index + 1; 0 = empty
    mask = np.uint64(tsize - 1)
    for r in range(nA):
        s = hA[r] & mask
        while table[s] != 0:
            s = (s + np.uint64(1)) & mask
        table[s] = r + 1
    for q in range(nsel):
        x = X[sel[q]]
        hx = _row_hash(x)
        s = hx & mask
        dup = False
        while table[s] != 0:
            r = table[s] - 1
            if hA[r] == hx:
                same = True
                for j in range(D):
                    if A[r, j] != x[j] or (A[r, j] == 0.0 and math.copysign(1.0, A[r, j]) != math.copysign(1.0, x[j])):
                        same = False
                        break
                if same:
                    dup = True
                    break
            s = (s + np.uint64(1)) & mask
        if dup:
            continue
        A[nA] = x
        hA[nA] = hx
        table[s] = nA + 1
        nA += 1
    return archive_truncate(rng, A, hA, nA, cap)


@nb.njit(cache=True)
def keep_best(X, f, NP, new_np):  # noqa: ANN001, ANN201
    """Population reduction in place: keep the ``new_np`` best of ``X[:NP], f[:NP]`` (stable
    ranking, ties by index) in their original order -> ``new_np``."""
    if new_np >= NP:
        return NP
    order = np.argsort(f[:NP], kind="mergesort")
    keep = np.sort(order[:new_np])
    for j in range(new_np):
        i = keep[j]
        if i != j:
            X[j] = X[i]
            f[j] = f[i]
    return new_np


# --------------------------------------------------------------------------- L-SHADE generation
@nb.njit(cache=True)
def _lshade_trials(rng, X, f, NP, A, nA, M_F, M_CR, pnp, lo, hi, U, F, CR):  # noqa: ANN001, ANN202, PLR0913
    _, Fv, CRv = shade_parameters(rng, M_F, M_CR, NP, 0.0, 0.0)
    order = np.argsort(f[:NP], kind="mergesort")
    _current_to_pbest_into(rng, X, NP, X, NP, A[:nA], order, pnp, Fv, CRv, lo, hi, X, np.zeros(NP, dtype=np.bool_), U)
    F[:NP] = Fv
    CR[:NP] = CRv


@nb.njit(cache=True)
def lshade_trials_h(h, X, f, st, A, M_F, M_CR, pnp, lo, hi, U, F, CR):  # noqa: ANN001, ANN201, PLR0913
    """L-SHADE trial vectors of the current population into ``U[:NP]`` (``F``, ``CR`` too).

    ``st = [NP, nA, k, cap]`` (population size, archive size, memory slot, archive capacity);
    parameters from the memories (:func:`shade_parameters`), then current-to-pbest/1 over
    P ∪ A with midpoint repair and binomial crossover (:func:`current_to_pbest_bin`).
    """
    rng = _handle_generator(h)
    _lshade_trials(rng, X, f, st[0], A, st[1], M_F, M_CR, pnp, lo, hi, U, F, CR)


@nb.njit(cache=True)
def lshade_generation_h(h, X, f, U, fu, F, CR, st, A, hA, M_F, M_CR, lo, hi,  # noqa: ANN001, ANN201, PLR0913
                        ties_replace, new_np, new_cap, pnp, make_trials):
    """Everything of one L-SHADE generation after the evaluation of ``U[:NP]`` (costs ``fu``),
    then the next generation's trials - one compiled call per generation.

    In order: successes ``fu < f``; their parents go to the archive (duplicates dropped,
    random truncation to the capacity); the memory slot is updated from the successful
    ``F, CR`` weighted by ``|f - fu|``; replacement (``fu < f``, or ``fu <= f`` and finite
    when ``ties_replace``); population reduction to ``new_np`` (the best, order kept) and
    archive capacity ``new_cap``; then, when ``make_trials``, :func:`lshade_trials_h` with
    p-best size ``pnp``. State ``st = [NP, nA, k, cap]`` is updated in place.
    """
    rng = _handle_generator(h)
    NP, nA, k, cap = st[0], st[1], st[2], st[3]
    sel = np.empty(NP, dtype=np.int64)
    S_F = np.empty(NP)
    S_CR = np.empty(NP)
    W = np.empty(NP)
    ns = 0
    for i in range(NP):
        if fu[i] < f[i]:
            sel[ns] = i
            S_F[ns] = F[i]
            S_CR[ns] = CR[i]
            W[ns] = abs(f[i] - fu[i])
            ns += 1
    if cap > 0 and ns > 0:
        nA = archive_add(rng, A, hA, nA, cap, X, sel, ns)
    k = memory_update(M_F, M_CR, k, S_F, S_CR, W, ns)
    for i in range(NP):
        if fu[i] < f[i] or (ties_replace and fu[i] <= f[i] and math.isfinite(fu[i])):
            X[i] = U[i]
            f[i] = fu[i]
    if new_np < NP or new_cap != cap:
        NP = keep_best(X, f, NP, new_np)
        cap = new_cap
        nA = archive_truncate(rng, A, hA, nA, cap)
    st[0], st[1], st[2], st[3] = NP, nA, k, cap
    if make_trials:
        _lshade_trials(rng, X, f, NP, A, nA, M_F, M_CR, pnp, lo, hi, U, F, CR)


# --------------------------------------------------------------------------- PSO generation
@nb.njit(cache=True)
def pso_step_h(h, pos, vel, pbest, pbestval, gbest, e, w, c1, c2, vmax, lo, hi, reset_fraction):  # noqa: ANN001, ANN201, PLR0913
    """Personal/global bests from the costs ``e`` of ``pos``, then one :func:`pso_move`.

    pbest moves to the new position unless it is strictly better (``~(pbestval < e)``);
    gbest is the first best pbest (synchronous). With ``e == pbestval`` and ``pbest == pos``
    (the first call) the best update changes nothing.
    """
    NP, D = pos.shape
    for i in range(NP):
        if not (pbestval[i] < e[i]):
            pbestval[i] = e[i]
            for k in range(D):
                pbest[i, k] = pos[i, k]
    b = 0
    for i in range(1, NP):
        if pbestval[i] < pbestval[b]:
            b = i
    for k in range(D):
        gbest[k] = pbest[b, k]
    pso_move(_handle_generator(h), pos, vel, pbest, gbest, w, c1, c2, vmax, lo, hi, reset_fraction)


# --------------------------------------------------------------------------- ELSHADE-SPACMA
@nb.njit(cache=True)
def cma_update(X_sorted, lam, counteval, mean, pc, ps, C, B, Dv, invsqrtC, cm, consts):  # noqa: ANN001, ANN201, PLR0913
    """In-place :meth:`uavcore.optim.common.CMAState.update` with ``hsig_rule="legacy"``, after
    ``set_population_size(lam)``: ``μ = ⌊λ/2⌋`` log weights from ``X_sorted`` (best first).

    ``cm = [sigma, counteval, eigeneval]`` (updated); ``consts = [cc, cs, c1, cmu, damps,
    chiN]`` (the learning rates fixed at construction). Returns ``ok`` (False when the new
    covariance is not finite / positive definite; the eigensystem is then left unchanged).
    """
    N = mean.shape[0]
    cc, cs, c1, cmu, damps, chiN = consts[0], consts[1], consts[2], consts[3], consts[4], consts[5]
    mu_real = lam / 2.0
    mu = int(math.floor(mu_real))
    w = np.empty(mu)
    for i in range(mu):
        w[i] = math.log(mu_real + 0.5) - math.log(i + 1.0)
    w /= w.sum()
    mueff = w.sum() ** 2 / np.sum(w * w)
    sigma = cm[0]
    cm[1] = counteval
    xold = mean.copy()
    for j in range(N):
        s = 0.0
        for i in range(mu):
            s += w[i] * X_sorted[i, j]
        mean[j] = s
    y = (mean - xold) / sigma
    a = math.sqrt(cs * (2.0 - cs) * mueff)
    ps[:] = (1.0 - cs) * ps + a * (invsqrtC @ y)
    den2 = max(1.0 - (1.0 - cs) ** (2.0 * counteval / lam), 1e-300)
    hsig = 1.0 if np.sum(ps * ps) / den2 / N < 2.0 + 4.0 / (N + 1.0) else 0.0
    pc[:] = (1.0 - cc) * pc + hsig * math.sqrt(cc * (2.0 - cc) * mueff) * y
    art = np.empty((mu, N))
    for i in range(mu):
        for j in range(N):
            art[i, j] = (X_sorted[i, j] - xold[j]) / sigma
    wart = art * w.reshape(mu, 1)
    rank_mu = wart.T @ art
    old = (1.0 - c1 - cmu) + c1 * (1.0 - hsig) * cc * (2.0 - cc)
    for i in range(N):
        for j in range(N):
            C[i, j] = old * C[i, j] + c1 * pc[i] * pc[j] + cmu * rank_mu[i, j]
    sigma *= math.exp((cs / damps) * (math.sqrt(np.sum(ps * ps)) / chiN - 1.0))
    cm[0] = sigma
    ok = True
    if counteval - cm[2] > lam / (c1 + cmu) / N / 10.0:
        cm[2] = counteval
        Cs = np.empty((N, N))
        finite = math.isfinite(sigma)
        for i in range(N):
            for j in range(N):
                Cs[i, j] = C[i, j] if j >= i else C[j, i]
                if not math.isfinite(Cs[i, j]):
                    finite = False
        if not finite:
            return False
        ev, Bn = np.linalg.eigh(Cs)
        for i in range(N):
            if not (ev[i] > 0.0):
                return False
        C[:] = Cs
        B[:] = Bn
        for i in range(N):
            Dv[i] = math.sqrt(ev[i])
        invsqrtC[:] = (Bn / Dv.reshape(1, N)) @ Bn.T
    return ok


@nb.njit(cache=True)
def _spacma_trials(rng, X, f, NP, A, nA, M_F, M_CR, fcp, hybrid, f_hi, pnp, mean, sigma, B, Dv,  # noqa: ANN001, ANN202, PLR0913
                   lo, hi, U, F, CR, class1):
    D = X.shape[1]
    slots, Fv, CRv = shade_parameters(rng, M_F, M_CR, NP, 0.45, f_hi)
    if hybrid:
        uc = rng.random(NP)
        for i in range(NP):
            class1[i] = fcp[slots[i]] >= uc[i]
    else:
        class1[:NP] = True
    order = np.argsort(f[:NP], kind="mergesort")
    V = np.zeros((NP, D))
    given = np.zeros(NP, dtype=np.bool_)
    n2 = 0
    for i in range(NP):
        if not class1[i]:
            given[i] = True
            n2 += 1
    if n2:
        Z = rng.standard_normal((n2, D)) * Dv.reshape(1, D)
        S = Z @ B.T
        q = 0
        for i in range(NP):
            if given[i]:
                for j in range(D):
                    V[i, j] = mean[j] + sigma * S[q, j]
                q += 1
    _current_to_pbest_into(rng, X, NP, X, NP, A[:nA], order, pnp, Fv, CRv, lo, hi, V, given, U)
    F[:NP] = Fv
    CR[:NP] = CRv


@nb.njit(cache=True)
def _eade_trials(rng, X, f, NP, M_F, M_CR, f_hi, lo, hi, U, F, CR):  # noqa: ANN001, ANN202, PLR0913
    D = X.shape[1]
    _, sf, CRv = shade_parameters(rng, M_F, M_CR, NP, 0.45, f_hi)
    Fe = rng.random(NP)
    order = np.argsort(f[:NP], kind="mergesort")
    T = int(math.ceil(NP / 10))
    nmid = NP - 2 * T
    ib = rng.integers(0, T, NP)
    iw = rng.integers(0, T, NP)
    im = rng.integers(0, nmid, NP)
    V = np.empty((NP, D))
    for i in range(NP):
        rb, rw, rm = order[ib[i]], order[NP - T + iw[i]], order[T + im[i]]
        for j in range(D):
            V[i, j] = X[rm, j] + Fe[i] * (X[rb, j] - X[rw, j])
    P = np.empty((NP, D))
    P[:] = X[:NP]
    U[:NP] = repair_crossover(rng, P, V, CRv, lo, hi)
    F[:NP] = sf
    CR[:NP] = CRv


@nb.njit(cache=True, inline="always")
def replace_rows(X, f, U, fu, sel, m):  # noqa: ANN001, ANN201
    """Survivor replacement: rows ``sel[:m]`` of ``X``/``f`` take the children ``U``/``fu``."""
    for q in range(m):
        i = sel[q]
        X[i] = U[i]
        f[i] = fu[i]


@nb.njit(cache=True)
def _spacma_select(rng, X, f, U, fu, F, CR, NP, A, hA, nA, cap, M_F, M_CR, k, fcp, lr, class1, use_fcp):  # noqa: ANN001, ANN202, PLR0913
    """ELSHADE-SPACMA selection (``fu <= f`` and finite: ties succeed), archive, memory (and the
    FCP update when ``use_fcp``) -> ``(nA, k)``."""
    sel = np.empty(NP, dtype=np.int64)
    S_F = np.empty(NP)
    S_CR = np.empty(NP)
    W = np.empty(NP)
    ns = 0
    d1 = 0.0
    d2 = 0.0
    for i in range(NP):
        if fu[i] <= f[i] and math.isfinite(fu[i]):
            sel[ns] = i
            S_F[ns] = F[i]
            S_CR[ns] = CR[i]
            W[ns] = abs(f[i] - fu[i])
            if class1[i]:
                d1 += W[ns]
            else:
                d2 += W[ns]
            ns += 1
    if cap > 0 and ns > 0:
        nA = archive_add(rng, A, hA, nA, cap, X, sel, ns)
    if ns > 0:
        k_old = k
        k = memory_update(M_F, M_CR, k, S_F, S_CR, W, ns)
        if use_fcp and d1 + d2 > 0:
            fcp[k_old] = min(max(fcp[k_old] * lr + (1.0 - lr) * d1 / (d1 + d2), 0.2), 0.8)
    replace_rows(X, f, U, fu, sel, ns)
    return nA, k


@nb.njit(cache=True)
def spacma_trials_h(h, X, f, st, A, M_F, M_CR, fcp, f_hi, pnp, mean, cm, B, Dv, lo, hi, U, F, CR, class1):  # noqa: ANN001, ANN201, PLR0913
    """LSHADE-SPACMA trials of ELSHADE-SPACMA into ``U[:NP]`` (``F``, ``CR``, ``class1`` too).

    ``st = [NP, nA, k, cap, hybrid]``. Parameters with ``F ~ U(0.45, f_hi)`` when ``f_hi >
    0.45`` (first half of the budget), else Cauchy; individual ``i`` is class 1 with
    probability ``fcp[slot]`` while hybrid, else a CMA sample ``mean + sigma B (Dv ∘ z)``
    (``sigma = cm[0]``) taken as its mutant; then :func:`current_to_pbest_bin`.
    """
    rng = _handle_generator(h)
    _spacma_trials(rng, X, f, st[0], A, st[1], M_F, M_CR, fcp, st[4] != 0, f_hi, pnp, mean, cm[0], B, Dv,
                   lo, hi, U, F, CR, class1)


@nb.njit(cache=True)
def spacma_generation_h(h, X, f, U, fu, F, CR, class1, st, A, hA, M_F, M_CR, fcp, lr, counteval,  # noqa: ANN001, ANN201, PLR0913
                        mean, pc, ps, C, B, Dv, invsqrtC, cm, consts, f_hi, lo, hi, make_trials):
    """After the evaluation of an LSHADE-SPACMA step: selection, archive, memory, FCP, then (while
    hybrid) the CMA update from the sorted population with ``counteval`` (hybridisation is
    switched off when it fails, ``st[4] = 0``); then, when ``make_trials``, the EADE trials
    (``F ~ U(0, 1)``, parameters sampled with ``f_hi`` as in :func:`spacma_trials_h`, the
    sampled scale factors go to ``F``)."""
    rng = _handle_generator(h)
    NP, nA, k, cap, hybrid = st[0], st[1], st[2], st[3], st[4] != 0
    nA, k = _spacma_select(rng, X, f, U, fu, F, CR, NP, A, hA, nA, cap, M_F, M_CR, k, fcp, lr, class1, hybrid)
    if hybrid:
        order = np.argsort(f[:NP], kind="mergesort")
        Xs = np.empty((NP, X.shape[1]))
        for i in range(NP):
            Xs[i] = X[order[i]]
        hybrid = cma_update(Xs, NP, counteval, mean, pc, ps, C, B, Dv, invsqrtC, cm, consts)
    st[1], st[2], st[4] = nA, k, 1 if hybrid else 0
    if make_trials:
        _eade_trials(rng, X, f, NP, M_F, M_CR, f_hi, lo, hi, U, F, CR)
        class1[:NP] = True


@nb.njit(cache=True)
def eade_generation_h(h, X, f, U, fu, F, CR, class1, st, A, hA, M_F, M_CR, fcp, new_np, new_cap,  # noqa: ANN001, ANN201, PLR0913
                      f_hi, pnp, mean, cm, B, Dv, lo, hi, make_trials):
    """After the evaluation of an EADE step: selection, archive, memory (no FCP update); the
    population reduction to ``new_np`` with archive capacity ``new_cap``; then, when
    ``make_trials``, the next LSHADE-SPACMA trials (:func:`spacma_trials_h`)."""
    rng = _handle_generator(h)
    NP, nA, k, cap = st[0], st[1], st[2], st[3]
    nA, k = _spacma_select(rng, X, f, U, fu, F, CR, NP, A, hA, nA, cap, M_F, M_CR, k, fcp, 0.0, class1, False)
    if new_np < NP or new_cap != cap:
        NP = keep_best(X, f, NP, new_np)
        cap = new_cap
        nA = archive_truncate(rng, A, hA, nA, cap)
    st[0], st[1], st[2], st[3] = NP, nA, k, cap
    if make_trials:
        _spacma_trials(rng, X, f, NP, A, nA, M_F, M_CR, fcp, st[4] != 0, f_hi, pnp, mean, cm[0], B, Dv,
                       lo, hi, U, F, CR, class1)
