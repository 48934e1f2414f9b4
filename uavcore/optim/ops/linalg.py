"""Linear algebra of the optimizers with results that do not depend on the machine: a
symmetric eigensolver, a QR factorisation, matrix and vector products and the 2-norm.

numpy's ``@`` / ``np.dot`` / ``np.linalg.norm`` of a vector go to BLAS and ``np.linalg.eigh``
/ ``np.linalg.qr`` (also inside Numba, where they call scipy's LAPACK) to LAPACK. Which
kernel OpenBLAS runs depends on the CPU and on the number of threads, and each kernel sums
in its own order (blocked, in SIMD lanes, with FMA), so the last bits of a product, and
through it an optimizer's whole trajectory, differ from machine to machine. The kernels
here use only ``+ - * /``, ``sqrt``, ``abs`` and comparisons, in an order fixed by the code:

* every sum over an inner index runs over that index in increasing order, starting from
  ``0.0`` (``s = 0.0; s += a[0] b[0]; s += a[1] b[1]; ...``); this fixed order is the
  point of the module, not an implementation detail: results equal, bit for bit, the plain
  Python loop written that way;
* compiled with Numba without ``fastmath`` (no reassociation, no FMA contraction) and without
  ``parallel`` (no split reductions), so the compiler may vectorise across independent
  outputs but never reorders a sum;
* no call into libm (the eigensolver's hypotenuse is :func:`hypot`, written here).

IEEE 754 rounds each of these operations exactly, so the results are the same on every
x86-64 CPU, under any BLAS and any thread count. All are Numba dispatchers: callable from
other ``njit`` kernels and from plain Python alike. Arrays are float64; products and norms
take arrays of any memory layout (contiguous or not).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["dot", "hypot", "matmul", "matmul_nt", "matmul_tn", "matvec", "norm2", "qr", "row_norms",
           "sym_eig", "vecmat"]

_EPS = 2.220446049250313e-16
"""``2^-52``, the spacing of doubles at 1."""
_RMIN = 2.0**-485
"""LAPACK's ``rmin = sqrt(safmin / eps)`` (``dsyev``), rounded to a power of two: below it, squares
and products of entries come near the underflow threshold."""
_RMAX = 2.0**485
"""``1 / _RMIN``, the overflow side."""
_MAX_POW2 = 2.0**1023
"""The largest power of two a double holds (a scale factor for subnormal entries)."""
_MAX_QL_ITERATIONS = 64
"""Implicit QL iterations allowed per eigenvalue (a few suffice; more means a non-finite input)."""


# --------------------------------------------------------------------------- products


@nb.njit(cache=True)
def dot(x, y):
    """Inner product ``sum_k x[k] y[k]`` of two vectors, summed in increasing ``k`` from 0.0.

    Raises:
        ValueError: the lengths differ.
    """
    n = x.shape[0]
    if y.shape[0] != n:
        raise ValueError("dot: the vectors have different lengths")
    s = 0.0
    for k in range(n):
        s += x[k] * y[k]
    return s


@nb.njit(cache=True)
def norm2(x):
    """Euclidean norm ``sqrt(sum_k x[k]^2)`` of a vector: the squares summed in increasing
    ``k`` from 0.0, then one ``sqrt`` (no scaling: inputs whose squares overflow or underflow
    are not expected)."""
    s = 0.0
    for k in range(x.shape[0]):
        s += x[k] * x[k]
    return math.sqrt(s)


@nb.njit(cache=True)
def row_norms(X):
    """:func:`norm2` of every row of ``X[m, n]`` -> ``[m]`` (``np.linalg.norm(X, axis=1)``
    with the fixed summation order)."""
    m, n = X.shape
    out = np.empty(m)
    for i in range(m):
        s = 0.0
        for k in range(n):
            s += X[i, k] * X[i, k]
        out[i] = math.sqrt(s)
    return out


@nb.njit(cache=True)
def matvec(A, x):
    """``A @ x`` for ``A[m, n]``, ``x[n]`` -> ``[m]``: ``y[i] = sum_k A[i, k] x[k]``, summed in
    increasing ``k`` from 0.0.

    Raises:
        ValueError: the inner dimensions differ.
    """
    m, n = A.shape
    if x.shape[0] != n:
        raise ValueError("matvec: A has a different number of columns than x has entries")
    y = np.empty(m)
    for i in range(m):
        s = 0.0
        for k in range(n):
            s += A[i, k] * x[k]
        y[i] = s
    return y


@nb.njit(cache=True)
def vecmat(x, A):
    """``x @ A`` for ``x[m]``, ``A[m, n]`` -> ``[n]``: ``y[j] = sum_k x[k] A[k, j]``, summed in
    increasing ``k`` from 0.0 (e.g. recombination weights times the selected rows).

    Raises:
        ValueError: the inner dimensions differ.
    """
    m, n = A.shape
    if x.shape[0] != m:
        raise ValueError("vecmat: x has a different number of entries than A has rows")
    y = np.zeros(n)
    for k in range(m):
        xk = x[k]
        for j in range(n):
            y[j] += xk * A[k, j]
    return y


@nb.njit(cache=True)
def matmul(A, B):
    """``A @ B`` for ``A[m, n]``, ``B[n, p]`` -> ``[m, p]``: ``C[i, j] = sum_k A[i, k] B[k, j]``,
    summed in increasing ``k`` from 0.0.

    Raises:
        ValueError: the inner dimensions differ.
    """
    m, n = A.shape
    if B.shape[0] != n:
        raise ValueError("matmul: A has a different number of columns than B has rows")
    p = B.shape[1]
    C = np.zeros((m, p))
    for i in range(m):
        for k in range(n):  # k outside j: the same per-element order, rows of B read in turn
            a = A[i, k]
            for j in range(p):
                C[i, j] += a * B[k, j]
    return C


@nb.njit(cache=True)
def matmul_tn(A, B):
    """``A.T @ B`` for ``A[n, m]``, ``B[n, p]`` -> ``[m, p]``: ``C[i, j] = sum_k A[k, i] B[k, j]``,
    summed in increasing ``k`` from 0.0 (e.g. the rank-μ update ``(w ∘ Y)ᵀ Y``).

    Raises:
        ValueError: ``A`` and ``B`` have different numbers of rows.
    """
    n, m = A.shape
    if B.shape[0] != n:
        raise ValueError("matmul_tn: A and B have different numbers of rows")
    p = B.shape[1]
    C = np.zeros((m, p))
    for k in range(n):
        for i in range(m):
            a = A[k, i]
            for j in range(p):
                C[i, j] += a * B[k, j]
    return C


@nb.njit(cache=True)
def matmul_nt(A, B):
    """``A @ B.T`` for ``A[m, n]``, ``B[p, n]`` -> ``[m, p]``: ``C[i, j] = sum_k A[i, k] B[j, k]``,
    summed in increasing ``k`` from 0.0 (e.g. samples ``Z Bᵀ`` in an eigenbasis ``B``).

    Raises:
        ValueError: ``A`` and ``B`` have different numbers of columns.
    """
    m, n = A.shape
    if B.shape[1] != n:
        raise ValueError("matmul_nt: A and B have different numbers of columns")
    p = B.shape[0]
    C = np.empty((m, p))
    for i in range(m):
        for j in range(p):
            s = 0.0
            for k in range(n):
                s += A[i, k] * B[j, k]
            C[i, j] = s
    return C


# --------------------------------------------------------------------------- scalars


@nb.njit(cache=True)
def hypot(a, b):
    """``sqrt(a² + b²)`` without overflow or underflow: ``m sqrt(1 + (s/m)²)`` with ``m =
    max(|a|, |b|)``, ``s = min(|a|, |b|)`` (0 when both are 0, inf when the larger is inf).
    Only IEEE-exact operations, unlike libm's ``hypot``, whose last bit is the library's
    choice."""
    x = abs(a)
    y = abs(b)
    if x < y:
        x, y = y, x
    if x == 0.0 or x == math.inf:
        return x
    r = y / x
    return x * math.sqrt(1.0 + r * r)


# --------------------------------------------------------------------------- eigensolver


@nb.njit(cache=True)
def _tridiagonalise(W, d, off):
    """Householder reduction of the symmetric ``W[n, n]`` (overwritten) to a tridiagonal ``T =
    Qᵀ W Q``: writes its diagonal ``d`` and superdiagonal ``off[i] = T[i, i+1]`` (``off[n-1] =
    0``) and returns ``Qᵀ``.

    Step ``i = n-1, ..., 2`` reflects coordinates ``0..i-1`` so that row ``i`` keeps only
    ``T[i, i-1]``: with ``x = W[i, :i] / scale`` (``scale = sum |W[i, :i]|``, so no square
    over- or underflows), ``g = -sign(x[i-1]) |x|`` (no cancellation in ``x[i-1] - g``),
    ``u = x - g e_{i-1}``, ``h = |u|²/2``, the reflector ``P = I - u uᵀ / h`` and ``W <- P W P
    = W - q uᵀ - u qᵀ`` on the leading block, ``p = W u / h``, ``q = p - (uᵀ p / 2h) u``.
    """
    n = W.shape[0]
    U = np.zeros((n, n))  # U[i, :i]: the vector u of step i
    H = np.zeros(n)  # its h; 0: step i reflected nothing
    p = np.empty(n)
    for i in range(n - 1, 1, -1):
        d[i] = W[i, i]
        scale = 0.0
        for k in range(i):
            scale += abs(W[i, k])
        if scale == 0.0:
            off[i - 1] = 0.0
            continue
        sig = 0.0
        for k in range(i):
            u = W[i, k] / scale
            U[i, k] = u
            sig += u * u
        f = U[i, i - 1]
        g = math.sqrt(sig)
        if f >= 0.0:
            g = -g
        off[i - 1] = scale * g
        h = sig - f * g
        U[i, i - 1] = f - g
        H[i] = h
        up = 0.0
        for j in range(i):
            s = 0.0
            for k in range(i):
                s += W[j, k] * U[i, k]
            p[j] = s / h
            up += U[i, j] * p[j]
        kk = up / (h + h)
        for j in range(i):
            p[j] -= kk * U[i, j]
        for j in range(i):
            pj = p[j]
            uj = U[i, j]
            for k in range(i):
                W[j, k] -= pj * U[i, k] + uj * p[k]
    if n > 1:
        d[1] = W[1, 1]
        off[0] = W[1, 0]
    d[0] = W[0, 0]
    off[n - 1] = 0.0
    # Qᵀ = P_2 P_3 ... P_{n-1}, built as ((I P_2) P_3) ...: P_i changes columns 0..i-1, and
    # only rows 0..i-1 of the product so far differ from the identity there
    Qt = np.eye(n)
    for i in range(2, n):
        h = H[i]
        if h == 0.0:
            continue
        for r in range(i):
            s = 0.0
            for k in range(i):
                s += Qt[r, k] * U[i, k]
            s /= h
            for k in range(i):
                Qt[r, k] -= s * U[i, k]
    return Qt


@nb.njit(cache=True)
def _implicit_ql(d, off, Zt):
    """Eigenvalues of the symmetric tridiagonal matrix (diagonal ``d``, superdiagonal ``off``,
    both overwritten; ``d`` gets the eigenvalues, unsorted) by QL iterations with an implicit
    Wilkinson shift; each plane rotation ``(i, i+1)`` is applied to rows ``i, i+1`` of ``Zt``
    (so rows of ``Qᵀ`` become the eigenvectors of ``Q T Qᵀ``).

    ``off[m]`` counts as zero once ``|off[m]| <= 2^-52 (|d[m]| + |d[m+1]|)``; the block
    ``lo..m`` is then iterated until ``off[lo]`` is negligible and ``d[lo]`` is an eigenvalue.
    Returns False when an eigenvalue takes more than ``_MAX_QL_ITERATIONS``, True otherwise.
    """
    n = d.shape[0]
    for lo in range(n):
        it = 0
        while True:
            m = lo
            while m < n - 1:
                if abs(off[m]) <= _EPS * (abs(d[m]) + abs(d[m + 1])):
                    break
                m += 1
            if m == lo:
                break
            it += 1
            if it > _MAX_QL_ITERATIONS:
                return False
            # shift: the eigenvalue of the leading 2x2 block nearer to d[lo]
            g = (d[lo + 1] - d[lo]) / (2.0 * off[lo])
            r = hypot(g, 1.0)
            g = d[m] - d[lo] + off[lo] / (g + (r if g >= 0.0 else -r))
            s = 1.0
            c = 1.0
            p = 0.0
            split = False
            for i in range(m - 1, lo - 1, -1):
                f = s * off[i]
                b = c * off[i]
                r = hypot(f, g)
                off[i + 1] = r
                if r == 0.0:  # the rotation underflowed: the matrix splits at i + 1
                    d[i + 1] -= p
                    off[m] = 0.0
                    split = True
                    break
                s = f / r
                c = g / r
                g = d[i + 1] - p
                r = (d[i] - g) * s + 2.0 * c * b
                p = s * r
                d[i + 1] = g + p
                g = c * r - b
                for k in range(n):
                    t = Zt[i + 1, k]
                    Zt[i + 1, k] = s * Zt[i, k] + c * t
                    Zt[i, k] = c * Zt[i, k] - s * t
            if split:
                continue
            d[lo] -= p
            off[lo] = g
            off[m] = 0.0
    return True


@nb.njit(cache=True)
def _lower_scaled(A, scale):
    """The symmetric matrix of ``A``'s lower triangle times ``scale`` (a new array)."""
    n = A.shape[0]
    W = np.empty((n, n))
    for i in range(n):
        for j in range(i + 1):
            v = A[i, j] * scale
            W[i, j] = v
            W[j, i] = v
    return W


@nb.njit(cache=True)
def sym_eig(A):
    """Eigendecomposition ``A = V diag(w) Vᵀ`` of a real symmetric matrix, written out here
    (in place of ``np.linalg.eigh``): Householder tridiagonalisation, then implicit QL
    iterations with Wilkinson shifts, with the transformations accumulated (the method of
    EISPACK's ``tred2`` / ``tql2``).

    Only the lower triangle (``A[i, j]``, ``j <= i``, the diagonal included) is read; the
    strict upper triangle is ignored (as ``np.linalg.eigh``'s default ``UPLO="L"``).

    Args:
        A: ``[n, n]`` float64 (``n >= 0``).

    Returns:
        ``(w, V)``: the eigenvalues ``w[n]`` in ascending order (ties keep the order the
        iteration found them in) and the orthonormal eigenvectors as the columns of
        ``V[n, n]`` (C-contiguous), ``A V[:, j] = w[j] V[:, j]``. Sign convention: in each
        column the entry of largest absolute value (the first such in index order) is
        positive. Eigenvectors of a repeated eigenvalue are an orthonormal basis of its
        eigenspace, not unique.

    Raises:
        ValueError: ``A`` is not square, the lower triangle holds a NaN or an infinity, or
            the iteration does not converge (which finite input does not make it do: a matrix
            with entries near the underflow or overflow threshold is decomposed scaled).
    """
    n = A.shape[0]
    if A.shape[1] != n:
        raise ValueError("sym_eig: the matrix is not square")
    amax = 0.0
    for i in range(n):
        for j in range(i + 1):
            v = A[i, j]
            if not math.isfinite(v):
                raise ValueError("sym_eig: the matrix holds a NaN or an infinity")
            amax = max(amax, abs(v))
    d = np.empty(n)
    off = np.empty(n)
    if n == 0:
        return d, np.empty((0, 0))
    # as LAPACK's dsyev: a matrix whose largest entry is outside [2^-485, 2^485] is decomposed
    # scaled, here by the power of two that brings that entry to [0.5, 1) (exact), and its
    # eigenvalues are scaled back. Unscaled, entries near the underflow threshold (a collapsed
    # CMA covariance, ~1e-290) make the rotations work in subnormal numbers: the iteration
    # stalls, or ends with eigenvectors far from orthogonal (1e-4 measured)
    scale = 1.0
    if 0.0 < amax < _RMIN:
        while amax * scale < 0.5 and scale < _MAX_POW2:
            scale *= 2.0
    elif amax > _RMAX:
        while amax * scale >= 1.0:
            scale *= 0.5
    Zt = _tridiagonalise(_lower_scaled(A, scale), d, off)
    if not _implicit_ql(d, off, Zt):
        raise ValueError("sym_eig: the QL iteration did not converge")
    if scale != 1.0:
        for i in range(n):
            d[i] /= scale
    order = np.arange(n)
    for j in range(1, n):  # insertion sort, stable: ties keep the iteration's order
        q = order[j]
        i = j - 1
        while i >= 0 and d[order[i]] > d[q]:
            order[i + 1] = order[i]
            i -= 1
        order[i + 1] = q
    w = np.empty(n)
    V = np.empty((n, n))
    for j in range(n):
        r = order[j]
        w[j] = d[r]
        big = 0
        for k in range(1, n):
            if abs(Zt[r, k]) > abs(Zt[r, big]):
                big = k
        sign = -1.0 if Zt[r, big] < 0.0 else 1.0
        for k in range(n):
            V[k, j] = sign * Zt[r, k]
    return w, V


# --------------------------------------------------------------------------- QR


@nb.njit(cache=True)
def qr(A):
    """Reduced QR factorisation ``A = Q R`` by Householder reflections, written out here (in
    place of ``np.linalg.qr``).

    Sign convention, LAPACK's (``dgeqrf``, which ``np.linalg.qr`` calls), so that ``Q`` and ``R``
    equal numpy's up to rounding: column ``j``'s reflector maps ``x = R[j:, j]`` to ``β e_1``
    with ``β = -sign(x_0) |x|`` (``sign(0) = +1``; ``|x|`` scaled by ``max |x_k|``), and there is
    no reflection when ``x`` has nothing below its first entry (then ``R[j, j] = x_0``, of
    either sign: e.g. the last column of a square matrix).

    Args:
        A: ``[m, n]`` float64.

    Returns:
        ``(Q, R)``: ``Q[m, k]`` with orthonormal columns and the upper-triangular ``R[k,
        n]``, ``k = min(m, n)`` (numpy's ``mode="reduced"``).
    """
    m, n = A.shape
    kk = min(m, n)
    R = np.empty((m, n))
    for i in range(m):
        for j in range(n):
            R[i, j] = A[i, j]
    Vs = np.zeros((kk, m))  # Vs[j, j:]: the reflector vector of column j
    Hs = np.zeros(kk)  # its h = |v|² / 2; 0: no reflection
    for j in range(kk):
        below = 0.0
        for i in range(j + 1, m):
            below = max(below, abs(R[i, j]))
        if below == 0.0:
            continue
        big = max(below, abs(R[j, j]))
        s = 0.0
        for i in range(j, m):
            t = R[i, j] / big
            s += t * t
        nrm = big * math.sqrt(s)
        alpha = R[j, j]
        beta = -nrm if alpha >= 0.0 else nrm
        Vs[j, j] = alpha - beta
        for i in range(j + 1, m):
            Vs[j, i] = R[i, j]
        h = 0.0
        for i in range(j, m):
            h += Vs[j, i] * Vs[j, i]
        h *= 0.5
        Hs[j] = h
        for c in range(j + 1, n):
            t = 0.0
            for i in range(j, m):
                t += Vs[j, i] * R[i, c]
            t /= h
            for i in range(j, m):
                R[i, c] -= t * Vs[j, i]
        R[j, j] = beta
        for i in range(j + 1, m):
            R[i, j] = 0.0
    # Q = H_0 H_1 ... H_{k-1} [I; 0], applied from the last reflector back
    Q = np.zeros((m, kk))
    for j in range(kk):
        Q[j, j] = 1.0
    for j in range(kk - 1, -1, -1):
        h = Hs[j]
        if h == 0.0:
            continue
        for c in range(kk):
            t = 0.0
            for i in range(j, m):
                t += Vs[j, i] * Q[i, c]
            t /= h
            for i in range(j, m):
                Q[i, c] -= t * Vs[j, i]
    Rk = np.empty((kk, n))
    for i in range(kk):
        for c in range(n):
            Rk[i, c] = R[i, c] if c >= i else 0.0
    return Q, Rk
