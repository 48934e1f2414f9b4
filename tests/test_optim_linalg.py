"""The optimizers' own linear algebra (:mod:`uavcore.optim.ops.linalg`).

* ``sym_eig`` agrees with LAPACK (``np.linalg.eigh``) to ~1e-12 relative to the matrix norm:
  eigenvalues always, eigenvectors (up to sign) where the eigenvalues are well separated,
  otherwise the reconstruction ``V diag(w) Vᵀ = A`` and ``Vᵀ V = I``; its sign convention and
  that it reads only the lower triangle;
* ``qr`` agrees with ``np.linalg.qr`` (LAPACK's sign convention) to rounding;
* the products and norms equal a plain-Python loop that sums in increasing index order from
  0.0, bit for bit, whatever the memory layout and under 1 or 2 BLAS threads (they call no
  BLAS: the guarantee is that no thread count or BLAS kernel can change a bit);
* the compiled code contains no FMA instruction and calls no library function (libm, BLAS).
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numba as nb
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from threadpoolctl import threadpool_limits

from uavcore.optim.ops import linalg as L

TOL = 1e-12


def _sym(rng: np.random.Generator, n: int) -> np.ndarray:
    M = rng.standard_normal((n, n))
    return (M + M.T) / 2.0


def _spectrum(rng: np.random.Generator, ev: np.ndarray) -> np.ndarray:
    """``Q diag(ev) Qᵀ`` with a random rotation ``Q`` (symmetrised)."""
    n = ev.shape[0]
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = (Q * ev) @ Q.T
    return (A + A.T) / 2.0


def _check_decomposition(A: np.ndarray, w: np.ndarray, V: np.ndarray, tol: float = TOL) -> None:
    n = A.shape[0]
    scale = max(float(np.linalg.norm(A, 2)), 1e-300) if n else 1.0
    w0 = np.linalg.eigh(A)[0]
    assert w.shape == (n,) and V.shape == (n, n) and V.flags.c_contiguous
    assert np.all(np.diff(w) >= 0), "eigenvalues ascending"
    assert np.max(np.abs(w - w0), initial=0.0) <= tol * scale
    assert np.max(np.abs(V @ np.diag(w) @ V.T - A), initial=0.0) <= tol * scale
    assert np.max(np.abs(V.T @ V - np.eye(n)), initial=0.0) <= tol
    for j in range(n):  # the sign convention: the largest entry (the first such) is positive
        k = int(np.argmax(np.abs(V[:, j])))
        assert V[k, j] > 0


def _check_vectors(A: np.ndarray, w: np.ndarray, V: np.ndarray, min_gap: float) -> None:
    """Eigenvectors up to sign, for eigenvalues at least ``min_gap * |A|`` from the others."""
    scale = float(np.linalg.norm(A, 2))
    w0, V0 = np.linalg.eigh(A)
    n = A.shape[0]
    for j in range(n):
        gap = min([abs(w0[j] - w0[i]) for i in range(n) if i != j], default=math.inf)
        if gap < min_gap * scale:
            continue
        # perturbation bound: eigenvector error ~ eps |A| / gap
        tol = max(1e-10, 1e3 * np.finfo(float).eps * scale / gap)
        s = 1.0 if V[:, j] @ V0[:, j] >= 0 else -1.0
        assert np.max(np.abs(V[:, j] - s * V0[:, j])) <= tol, f"eigenvector {j}"


@pytest.mark.parametrize("n", [*range(1, 13), 16, 20, 25, 30, 31, 40, 50, 59, 60])
def test_sym_eig_random(n: int) -> None:
    rng = np.random.default_rng(1000 + n)
    for _ in range(3):
        A = _sym(rng, n)
        w, V = L.sym_eig(A)
        _check_decomposition(A, w, V)
        _check_vectors(A, w, V, min_gap=1e-3)


@pytest.mark.parametrize("n", [2, 5, 10, 30, 60])
def test_sym_eig_ill_conditioned(n: int) -> None:
    """A CMA-ES-like covariance: eigenvalues spanning 1e-12 .. 1e3."""
    rng = np.random.default_rng(n)
    A = _spectrum(rng, np.logspace(-12, 3, n))
    w, V = L.sym_eig(A)
    _check_decomposition(A, w, V)
    assert np.all(w > 0)
    _check_vectors(A, w, V, min_gap=1e-2)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 60), k=st.integers(-1020, -900))
def test_sym_eig_entries_near_underflow(seed: int, n: int, k: int) -> None:
    """A covariance collapsed to ~1e-290 (an ELSHADE-SPACMA run at DV 20, B = 1e5, reached
    one; unscaled, its QL iteration stalled, and others like it end with eigenvectors 1e-4 from
    orthogonal): as accurate, relative to the matrix's norm, as an unscaled matrix's (checked on
    both scaled back up, which is exact)."""
    rng = np.random.default_rng(seed)
    M = _spectrum(rng, np.logspace(-12, 0, n)) * 2.0**k
    w, V = L.sym_eig(M)
    up = 2.0**-k
    _check_decomposition(M * up, w * up, V)


@pytest.mark.parametrize("k", [-1000, -486, 486, 600])
def test_sym_eig_scales_tiny_and_huge_matrices_exactly(k: int) -> None:
    """Outside ``[2^-485, 2^485]`` the largest entry is scaled to ``[0.5, 1)`` by a power of two:
    the eigenvectors are bit for bit those of the matrix scaled so, the eigenvalues theirs times
    ``2^k``."""
    rng = np.random.default_rng(3)
    A = _spectrum(rng, np.logspace(-6, 0, 40))
    A *= 0.75 / np.max(np.abs(np.tril(A)))  # the largest entry 0.75
    w1, V1 = L.sym_eig(A)
    w, V = L.sym_eig(A * 2.0**k)
    assert np.array_equal(V, V1) and np.array_equal(w, w1 * 2.0**k)


def test_sym_eig_diagonal_zero_identity() -> None:
    d = np.array([3.0, -1.0, 2.0, 0.0, -7.5])
    w, V = L.sym_eig(np.diag(d))
    assert np.array_equal(w, np.sort(d))
    assert np.array_equal(np.abs(V), np.eye(5)[:, np.argsort(d)]) and np.all(V >= 0)
    w, V = L.sym_eig(np.zeros((4, 4)))
    assert np.array_equal(w, np.zeros(4)) and np.array_equal(V, np.eye(4))
    w, V = L.sym_eig(np.eye(6) * 2.5)
    assert np.array_equal(w, np.full(6, 2.5)) and np.array_equal(V, np.eye(6))
    w, V = L.sym_eig(np.array([[-4.0]]))
    assert np.array_equal(w, [-4.0]) and np.array_equal(V, [[1.0]])
    w, V = L.sym_eig(np.empty((0, 0)))
    assert w.shape == (0,) and V.shape == (0, 0)


@pytest.mark.parametrize("ev", [[1.0, 1.0, 1.0, 2.0, 2.0, 5.0], [-3.0, -3.0, 0.0, 0.0, 0.0, 4.0, 4.0, 4.0],
                                [1e-12, 1e-12, 1.0, 1e3, 1e3]])
def test_sym_eig_repeated(ev: list[float]) -> None:
    rng = np.random.default_rng(len(ev))
    A = _spectrum(rng, np.array(ev))
    w, V = L.sym_eig(A)
    _check_decomposition(A, w, V)


def test_sym_eig_reads_the_lower_triangle_only() -> None:
    rng = np.random.default_rng(7)
    A = _sym(rng, 9)
    B = np.tril(A) + np.triu(rng.standard_normal((9, 9)) * 1e6, 1)
    w, V = L.sym_eig(A)
    w2, V2 = L.sym_eig(B)
    assert np.array_equal(w, w2) and np.array_equal(V, V2)
    w3, V3 = L.sym_eig(np.asfortranarray(A))  # any layout, the same bits
    assert np.array_equal(w, w3) and np.array_equal(V, V3)


def test_sym_eig_refuses_bad_input() -> None:
    with pytest.raises(ValueError, match="square"):
        L.sym_eig(np.zeros((2, 3)))
    A = np.eye(3)
    A[2, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        L.sym_eig(A)
    A = np.eye(3)
    A[0, 0] = np.inf
    with pytest.raises(ValueError, match="NaN"):
        L.sym_eig(A)


@given(arrays(np.float64, st.tuples(st.integers(1, 9), st.just(9)),
              elements=st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)))
def test_sym_eig_property(M: np.ndarray) -> None:
    n = M.shape[0]
    A = np.tril(M[:, :n]) + np.tril(M[:, :n], -1).T
    w, V = L.sym_eig(A)
    _check_decomposition(A, w, V)


@pytest.mark.parametrize(("m", "n"), [(1, 1), (2, 2), (5, 5), (30, 30), (60, 60), (8, 3), (3, 8)])
def test_qr(m: int, n: int) -> None:
    rng = np.random.default_rng(m * 100 + n)
    A = rng.standard_normal((m, n))
    Q, R = L.qr(A)
    k = min(m, n)
    Q0, R0 = np.linalg.qr(A)
    assert Q.shape == (m, k) and R.shape == (k, n)
    assert np.max(np.abs(Q @ R - A)) <= TOL * max(1.0, float(np.abs(A).max()))
    assert np.max(np.abs(Q.T @ Q - np.eye(k))) <= TOL
    assert np.array_equal(R, np.triu(R))
    assert np.max(np.abs(Q - Q0)) <= 1e-12 and np.max(np.abs(R - R0)) <= 1e-12 * max(1.0, float(np.abs(R0).max()))


@pytest.mark.parametrize("A", [[[0.0, 1.0], [0.0, 2.0], [0.0, 3.0]], [[-2.0, 1.0], [0.0, 2.0], [0.0, 3.0]],
                               [[1.0, 2.0], [3.0, -4.0]], [[0.0, 0.0], [0.0, 0.0]]])
def test_qr_special_columns(A: list) -> None:
    """Zero columns, nothing below the diagonal (no reflection, as LAPACK): numpy's factors."""
    A = np.array(A)
    Q, R = L.qr(A)
    Q0, R0 = np.linalg.qr(A)
    assert np.allclose(Q, Q0, rtol=0, atol=1e-14) and np.allclose(R, R0, rtol=0, atol=1e-14)
    assert np.allclose(Q @ R, A) and np.allclose(Q.T @ Q, np.eye(Q.shape[1]))


# ------------------------------------------------------------------------ products


def _ref_matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Plain Python floats: ``C[i][j] = 0.0 + A[i][0] B[0][j] + A[i][1] B[1][j] + ...``, left to
    right."""
    (m, n), p = A.shape, B.shape[1]
    A, B = A.tolist(), B.tolist()
    C = np.empty((m, p))
    for i in range(m):
        for j in range(p):
            s = 0.0
            for k in range(n):
                s += A[i][k] * B[k][j]
            C[i, j] = s
    return C


def _ref_dot(x: list, y: list) -> float:
    s = 0.0
    for a, b in zip(x, y, strict=True):
        s += a * b
    return s


def _operands(seed: int, m: int, n: int, p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    scale = np.exp(rng.uniform(-20, 20, size=(m, n)))  # wide magnitudes: any reordering shows
    A = rng.standard_normal((m, n)) * scale
    B = rng.standard_normal((n, p))
    return A, B, rng.standard_normal(n), rng.standard_normal(m)


@pytest.mark.parametrize(("m", "n", "p"), [(1, 1, 1), (3, 5, 2), (17, 30, 30), (40, 33, 7), (0, 3, 2), (4, 0, 3)])
@pytest.mark.parametrize("threads", [1, 2])
def test_products_equal_the_fixed_order_loop(m: int, n: int, p: int, threads: int) -> None:
    A, B, x, y = _operands(m + n + p, m, n, p)
    with threadpool_limits(limits=threads):
        got = {
            "matmul": L.matmul(A, B),
            "matmul_tn": L.matmul_tn(np.ascontiguousarray(A.T), B),
            "matmul_nt": L.matmul_nt(A, np.ascontiguousarray(B.T)),
            "matmul_views": L.matmul(np.asfortranarray(A), np.repeat(B, 2, axis=1)[:, ::2]),
            "matvec": L.matvec(A, x),
            "vecmat": L.vecmat(y, A),
            "dot": L.dot(x, x[::-1]),
            "norm2": L.norm2(x),
            "row_norms": L.row_norms(A),
        }
    AB = _ref_matmul(A, B)
    want = {
        "matmul": AB, "matmul_tn": AB, "matmul_nt": AB, "matmul_views": AB,
        "matvec": _ref_matmul(A, x.reshape(n, 1)).reshape(m),
        "vecmat": _ref_matmul(y.reshape(1, m), A).reshape(n),
        "dot": _ref_dot(x.tolist(), x[::-1].tolist()),
        "norm2": math.sqrt(_ref_dot(x.tolist(), x.tolist())),
        "row_norms": np.array([math.sqrt(_ref_dot(r, r)) for r in A.tolist()]).reshape(m),
    }
    for k, v in want.items():
        assert np.array_equal(np.asarray(got[k]), v), k


def test_products_agree_with_numpy() -> None:
    rng = np.random.default_rng(3)
    A, B = rng.standard_normal((12, 9)), rng.standard_normal((9, 5))
    x, y = rng.standard_normal(9), rng.standard_normal(12)
    assert np.allclose(L.matmul(A, B), A @ B, rtol=0, atol=1e-13)
    assert np.allclose(L.matmul_tn(B, B), B.T @ B, rtol=0, atol=1e-13)
    assert np.allclose(L.matmul_nt(B, B), B @ B.T, rtol=0, atol=1e-13)
    assert np.allclose(L.matvec(A, x), A @ x, rtol=0, atol=1e-13)
    assert np.allclose(L.vecmat(y, A), y @ A, rtol=0, atol=1e-13)
    assert math.isclose(L.norm2(x), float(np.linalg.norm(x)), rel_tol=1e-15)


def test_products_refuse_mismatched_shapes() -> None:
    A = np.ones((3, 4))
    for call in (lambda: L.matmul(A, A), lambda: L.matmul_tn(A, np.ones((4, 2))),
                 lambda: L.matmul_nt(A, np.ones((2, 3))), lambda: L.matvec(A, np.ones(3)),
                 lambda: L.vecmat(np.ones(4), A), lambda: L.dot(np.ones(2), np.ones(3))):
        with pytest.raises(ValueError):
            call()


def test_hypot() -> None:
    for a, b in [(3.0, 4.0), (0.0, 0.0), (-5.0, 0.0), (1e300, 1e300), (1e-300, 3e-300), (1.0, 1e-20)]:
        assert math.isclose(L.hypot(a, b), math.hypot(a, b), rel_tol=4e-16)
    assert L.hypot(math.inf, 1.0) == math.inf and L.hypot(-2.0, -math.inf) == math.inf


def test_callable_from_compiled_code() -> None:
    @nb.njit
    def whiten(A, X):
        w, V = L.sym_eig(A)
        Y = L.matmul(X, V)
        return L.matmul_nt(Y / np.sqrt(w).reshape(1, -1), V), L.norm2(w)

    rng = np.random.default_rng(5)
    M = rng.standard_normal((6, 6))
    A = M @ M.T + np.eye(6)
    X = rng.standard_normal((4, 6))
    Y, nw = whiten(A, X)
    w, V = L.sym_eig(A)
    assert np.array_equal(Y, L.matmul_nt(L.matmul(X, V) / np.sqrt(w).reshape(1, -1), V))
    assert nw == L.norm2(w)


_ASM_SCRIPT = r"""
import re, numpy as np
from uavcore.optim.ops import linalg as L
A = np.eye(4); x = np.ones(4)
calls = {L.sym_eig: (A,), L.qr: (A,), L.matmul: (A, A), L.matmul_tn: (A, A), L.matmul_nt: (A, A),
         L.matvec: (A, x), L.vecmat: (x, A), L.dot: (x, x), L.norm2: (x,), L.row_norms: (A,),
         L.hypot: (1.0, 2.0)}
for f, args in calls.items():
    f(*args)
    for sig, asm in f.inspect_asm().items():
        fma = re.findall(r"\bv?f(?:n)?m(?:add|sub)\w*", asm)
        targets = set(re.findall(r"(?:movabsq\s+\$|callq?\s+)([A-Za-z_][\w.@]*)", asm))
        external = sorted(t for t in targets if not re.match(
            r"(NRT_|_?Py|numba_|_ZN|memset|memcpy|memmove|\.L|\.const)", t))
        print(f.__name__, len(fma), ",".join(external) or "-")
"""


def test_compiled_code_has_no_fma_and_no_library_calls(tmp_path: Path) -> None:
    """Compiled afresh (an empty cache: cached code cannot be inspected): no fused
    multiply-add (which rounds once instead of twice, and only on CPUs that have it) and no
    call into libm or BLAS. On a CPU without FMA the first half holds trivially."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", _ASM_SCRIPT], capture_output=True, text=True, check=True,
                         env=env, cwd=Path(__file__).resolve().parents[1])
    rows = [ln.split() for ln in out.stdout.splitlines()]
    assert len(rows) == 11, out.stdout + out.stderr
    bad = [r for r in rows if r[1] != "0" or r[2] != "-"]
    assert not bad, f"FMA instructions or library calls: {bad}"
    assert re.search(r"sym_eig 0 -", out.stdout)
