"""Optimizer results must not depend on the machine: a scan of the result-bearing source.

The optimizers (``uavcore/optim``), the problem's set-up (``uavcore/model/problem.py``), the
terrain generator (``uavcore/terrain``) and :mod:`uavcore.fpmath` are parsed (not imported)
and every use of a construct whose last bits depend on the CPU, the BLAS/LAPACK build or the
thread count fails this test:

* BLAS/LAPACK: ``np.linalg.*``, ``scipy.linalg``, the ``@`` operator, ``np.dot`` and ``.dot(``,
  ``np.matmul``, ``np.inner``, ``np.vdot``, ``np.tensordot``, ``np.einsum``, ``np.cov``,
  ``np.corrcoef``, ... (inside Numba too: Numba sends them to scipy's BLAS/LAPACK). Use
  :mod:`uavcore.optim.ops.linalg` (``sym_eig``, ``qr``, ``matvec``, ``vecmat``, ``matmul``,
  ``matmul_tn``, ``matmul_nt``, ``dot``, ``norm2``, ``row_norms``);
* numpy's transcendental ufuncs in Python code (``np.exp``, ``np.log``, ``np.sin``, ``np.cos``,
  ``np.tan``, ``np.tanh``, ``np.power``, ``np.arctan2``, ...; on AVX-512 CPUs numpy runs its own
  SIMD versions) and ``**`` with an exponent other than a literal ``-1, 0, 0.5, 1, 2`` (numpy
  computes those exactly; any other exponent of an array is ``np.power``). Use
  :mod:`uavcore.fpmath` for arrays, ``math.pow`` / ``math.exp`` ... for Python scalars. Inside
  Numba-compiled functions they are fine (Numba calls libm);
* sorts without a stable kind in Python code: ``np.sort``, ``np.argsort``, ``.sort()``,
  ``.argsort()`` need ``kind="stable"`` (numpy's default quicksort is CPU-dispatched and
  orders ties differently on AVX-512); ``np.partition`` / ``np.argpartition`` always (what
  lands beside the k-th element is the implementation's choice). Numba's own sorts are fine;
* ``fastmath=`` (other than ``fastmath=False``), ``parallel=True`` and ``prange`` anywhere
  (reassociated or split reductions).

Reading a failure: each line is ``path:line:col in function: form -- hint``, e.g. ::

    uavcore/optim/algorithms/foo.py:88:8 in Foo._run: np.linalg.eigh -- LAPACK: use
    uavcore.optim.ops.linalg

Replace the call as the hint says. If the call cannot change results (a scalar
operation, an integer computation, a value only logged), add it to :data:`ALLOWED` below with
the reason, and have the entry reviewed: the list is meant to stay a handful of lines.
``docs/optimizers.md`` ("Machine-independent results") explains the rules.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("uavcore/optim", "uavcore/model/problem.py", "uavcore/terrain", "uavcore/fpmath.py")
"""Files and folders (``*.py`` below them) whose code bears the optimizers' results."""

ALLOWED: dict[tuple[str, str, str], str] = {
    ("uavcore/terrain/mcclure.py", "grow_cloud", "**"):
        "Python ints and floats only (0.75**k, 0.5**k, (m + 1)**n with the loop counter k): CPython's "
        "float power is libm's pow, the int power is exact; no array is raised to a power",
    ("uavcore/optim/local.py", "capped_local_search", "**"):
        "a Python float constant, eps ** (1/3), by libm's pow",
}
"""Reviewed exceptions, ``(path, function, form) -> why it cannot change results``."""

_BLAS = {"dot", "vdot", "inner", "matmul", "matvec", "vecmat", "vecdot", "tensordot", "einsum", "einsum_path",
         "cov", "corrcoef", "convolve", "correlate", "polyfit"}
_TRANSCENDENTAL = {"exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "logaddexp", "logaddexp2", "sin",
                   "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh", "arcsinh",
                   "arccosh", "arctanh", "power", "float_power", "cbrt", "sinc", "angle", "logspace",
                   "geomspace"}
_SORTS = {"sort", "argsort"}
_PARTITIONS = {"partition", "argpartition"}
_JIT = {"numba.njit", "numba.jit", "numba.vectorize", "numba.guvectorize", "numba.cfunc", "numba.stencil",
        "numba.generated_jit"}
_EXACT_EXPONENTS = {-1, 0, 0.5, 1, 2}
_HINT = {
    "blas": "BLAS/LAPACK: use uavcore.optim.ops.linalg",
    "ufunc": "numpy's SIMD transcendental: use uavcore.fpmath (arrays) or math.* (scalars)",
    "pow": "** may be np.power: use uavcore.fpmath.power (arrays) or math.pow (scalars)",
    "sort": 'default quicksort is CPU-dispatched: pass kind="stable"',
    "partition": "the order beside the k-th element is the implementation's: use a stable sort",
    "fastmath": "fastmath reassociates and contracts: remove it",
    "parallel": "parallel reductions split sums by thread: remove it",
}


@dataclass(frozen=True)
class Finding:
    """One forbidden use: where, in which function, the form (``np.linalg.eigh``, ``@``, ...)
    and the kind of rule it breaks (a key of ``_HINT``)."""

    path: str
    line: int
    col: int
    function: str
    form: str
    rule: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col} in {self.function}: {self.form} -- {_HINT[self.rule]}"


def _is_const(node: ast.expr) -> bool:
    """A constant expression: numeric literals combined by arithmetic."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, (int, float)) and not isinstance(node.value, bool)
    if isinstance(node, ast.UnaryOp):
        return _is_const(node.operand)
    if isinstance(node, ast.BinOp):
        return _is_const(node.left) and _is_const(node.right)
    return False


def _literal(node: ast.expr) -> object:
    try:
        return ast.literal_eval(node)
    except ValueError:
        return None


class _Scanner(ast.NodeVisitor):
    """Collects :class:`Finding` objects for one module (see the module docstring)."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.aliases: dict[str, str] = {}  # local name -> qualified name (np -> numpy, eigh -> numpy.linalg.eigh)
        self.stack: list[str] = []
        self.compiled = 0  # depth of Numba-compiled functions around the node
        self.found: list[Finding] = []

    # ------------------------------------------------------------------ names
    def qualname(self, node: ast.expr) -> str | None:
        """The dotted, alias-resolved name of ``node`` (``np.linalg.eigh`` -> ``numpy.linalg.eigh``)."""
        parts: list[str] = []
        while isinstance(node, ast.Attribute):
            parts.append(node.attr)
            node = node.value
        if not isinstance(node, ast.Name):
            return None
        parts.append(self.aliases.get(node.id, node.id))
        return ".".join(reversed(parts))

    def add(self, node: ast.AST, form: str, rule: str) -> None:
        fn = ".".join(self.stack) or "<module>"
        self.found.append(Finding(self.path, node.lineno, node.col_offset, fn, form, rule))

    # ------------------------------------------------------------------ imports
    def visit_Import(self, node: ast.Import) -> None:
        for a in node.names:
            if a.asname:
                self.aliases[a.asname] = a.name
            self.check_module(node, a.name)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        mod = node.module or ""
        for a in node.names:
            full = f"{mod}.{a.name}"
            self.aliases[a.asname or a.name] = full
            self.check_module(node, full)

    def check_module(self, node: ast.AST, full: str) -> None:
        if full.startswith(("numpy.linalg", "scipy.linalg")) or full in ("numpy.linalg", "scipy.linalg"):
            self.add(node, full.replace("numpy", "np"), "blas")
        elif full == "numba.prange":
            self.add(node, "prange", "parallel")

    # ------------------------------------------------------------------ scopes
    def _jit_decorated(self, node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
        for d in node.decorator_list:
            target = d.func if isinstance(d, ast.Call) else d
            if self.qualname(target) in _JIT:
                return True
        return False

    def visit_FunctionDef(self, node: ast.FunctionDef | ast.AsyncFunctionDef) -> None:
        for d in node.decorator_list:
            self.visit(d)
        jit = self._jit_decorated(node)
        self.stack.append(node.name)
        self.compiled += jit
        for stmt in node.body:
            self.visit(stmt)
        self.compiled -= jit
        self.stack.pop()

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_ClassDef(self, node: ast.ClassDef) -> None:
        self.stack.append(node.name)
        self.generic_visit(node)
        self.stack.pop()

    # ------------------------------------------------------------------ forms
    def visit_BinOp(self, node: ast.BinOp) -> None:
        if isinstance(node.op, ast.MatMult):
            self.add(node, "@", "blas")
        elif isinstance(node.op, ast.Pow) and not self.compiled:
            exponent = _literal(node.right) if _is_const(node.right) else None
            if not (exponent in _EXACT_EXPONENTS or (_is_const(node.left) and _is_const(node.right))):
                self.add(node, "**", "pow")
        self.generic_visit(node)

    def visit_AugAssign(self, node: ast.AugAssign) -> None:
        if isinstance(node.op, ast.MatMult):
            self.add(node, "@=", "blas")
        elif isinstance(node.op, ast.Pow) and not self.compiled:
            exponent = _literal(node.value) if _is_const(node.value) else None
            if exponent not in _EXACT_EXPONENTS:
                self.add(node, "**=", "pow")
        self.generic_visit(node)

    def visit_Attribute(self, node: ast.Attribute) -> None:
        q = self.qualname(node)
        if q is not None and q.startswith(("numpy.linalg.", "scipy.linalg.")):
            self.add(node, q.replace("numpy.", "np.", 1), "blas")
            return  # one finding per chain
        if q == "numba.prange":
            self.add(node, "prange", "parallel")
            return
        self.generic_visit(node)

    def visit_Name(self, node: ast.Name) -> None:
        q = self.aliases.get(node.id)
        if q == "numba.prange" or node.id == "prange":
            self.add(node, "prange", "parallel")

    def visit_Call(self, node: ast.Call) -> None:
        q = self.qualname(node.func)
        kw = {k.arg: k.value for k in node.keywords if k.arg}
        short = q.split(".")[-1] if q else None
        numpy_fn = q is not None and q.startswith("numpy.") and q.count(".") == 1
        if "fastmath" in kw and _literal(kw["fastmath"]) is not False:
            self.add(node, "fastmath=", "fastmath")
        if "parallel" in kw and _literal(kw["parallel"]) is not False:
            self.add(node, "parallel=True", "parallel")
        if numpy_fn and short in _BLAS:
            self.add(node, f"np.{short}", "blas")
        elif isinstance(node.func, ast.Attribute) and node.func.attr == "dot" and not numpy_fn:
            self.add(node, ".dot(", "blas")
        if not self.compiled:
            stable = isinstance(kw.get("kind"), ast.Constant) and kw["kind"].value in ("stable", "mergesort")
            if numpy_fn and short in _TRANSCENDENTAL:
                self.add(node, f"np.{short}", "ufunc")
            elif numpy_fn and short in _SORTS and not stable:
                self.add(node, f"np.{short}", "sort")
            elif numpy_fn and short in _PARTITIONS:
                self.add(node, f"np.{short}", "partition")
            elif isinstance(node.func, ast.Attribute) and not numpy_fn:
                attr = node.func.attr
                receiver = node.func.value
                own_method = isinstance(receiver, ast.Name) and receiver.id in ("self", "cls")
                if attr in _SORTS and not stable and not own_method:
                    self.add(node, f".{attr}()", "sort")
                elif attr in _PARTITIONS and not own_method:
                    self.add(node, f".{attr}()", "partition")
        self.generic_visit(node)


def scan_source(source: str, path: str = "<snippet>") -> list[Finding]:
    """The findings of one module's source (the allow-list not applied)."""
    s = _Scanner(path)
    s.visit(ast.parse(source, filename=path))
    return s.found


def _files() -> list[Path]:
    out: list[Path] = []
    for rel in SCANNED:
        p = ROOT / rel
        out.extend(sorted(p.rglob("*.py")) if p.is_dir() else [p])
    return out


def scan_tree() -> tuple[list[Finding], set[tuple[str, str, str]]]:
    """All findings outside :data:`ALLOWED`, and the allow-list entries that matched."""
    bad: list[Finding] = []
    used: set[tuple[str, str, str]] = set()
    for p in _files():
        rel = p.relative_to(ROOT).as_posix()
        for f in scan_source(p.read_text(encoding="utf-8"), rel):
            key = (f.path, f.function, f.form)
            if key in ALLOWED:
                used.add(key)
            else:
                bad.append(f)
    return bad, used


def test_result_bearing_code_is_machine_independent() -> None:
    bad, _ = scan_tree()
    assert not bad, "machine-dependent constructs (see tests/test_machine_independence.py):\n" + "\n".join(
        map(str, bad))


def test_allow_list_is_small_and_current() -> None:
    _, used = scan_tree()
    assert len(ALLOWED) <= 5, "the allow-list is meant to stay a handful of reviewed entries"
    assert set(ALLOWED) == used, f"allow-list entries that match nothing any more: {set(ALLOWED) - used}"
    assert all(len(why) > 20 for why in ALLOWED.values()), "every entry says why"


FLAGGED = [
    ("import numpy as np\ndef f(A):\n    return np.linalg.eigh(A)\n", "np.linalg.eigh"),
    ("import numpy\ndef f(A):\n    return numpy.linalg.qr(A)\n", "np.linalg.qr"),
    ("from numpy.linalg import eigh\n", "np.linalg.eigh"),
    ("import numpy.linalg as la\n", "np.linalg"),
    ("import scipy.linalg\n", "scipy.linalg"),
    ("from scipy import linalg\n", "scipy.linalg"),
    ("def f(A, B):\n    return A @ B\n", "@"),
    ("def f(A, B):\n    A @= B\n", "@="),
    ("import numpy as np\ndef f(a, b):\n    return np.dot(a, b)\n", "np.dot"),
    ("def f(a, b):\n    return a.dot(b)\n", ".dot("),
    ("import numpy as np\ndef f(a, b):\n    return np.matmul(a, b)\n", "np.matmul"),
    ("import numpy as np\ndef f(a, b):\n    return np.inner(a, b)\n", "np.inner"),
    ("import numpy as np\ndef f(a, b):\n    return np.vdot(a, b)\n", "np.vdot"),
    ("import numpy as np\ndef f(a, b):\n    return np.tensordot(a, b, 1)\n", "np.tensordot"),
    ("import numpy as np\ndef f(a, b):\n    return np.einsum('ij,jk', a, b)\n", "np.einsum"),
    ("import numpy as np\ndef f(X):\n    return np.cov(X)\n", "np.cov"),
    ("import numpy as np\ndef f(X):\n    return np.corrcoef(X)\n", "np.corrcoef"),
    ("import numba as nb\nimport numpy as np\n@nb.njit\ndef f(a, b):\n    return np.dot(a, b)\n", "np.dot"),
    ("import numba as nb\nimport numpy as np\n@nb.njit(cache=True)\ndef f(A):\n    return np.linalg.eigh(A)\n",
     "np.linalg.eigh"),
    *[(f"import numpy as np\ndef f(x):\n    return np.{u}(x)\n", f"np.{u}")
      for u in ("exp", "log", "sin", "cos", "tan", "tanh", "power", "arctan2", "log1p", "expm1")],
    ("from numpy import exp\ndef f(x):\n    return exp(x)\n", "np.exp"),
    ("def f(x, y):\n    return x ** y\n", "**"),
    ("import numpy as np\ndef f(n):\n    return 10.0 ** np.arange(n)\n", "**"),
    ("def f(x):\n    return x ** 3\n", "**"),
    ("def f(x):\n    x **= 1.5\n", "**="),
    ("import numba as nb\n@nb.njit(fastmath=True)\ndef f(x):\n    return x\n", "fastmath="),
    ("import numba as nb\n@nb.njit(fastmath={'nnan'})\ndef f(x):\n    return x\n", "fastmath="),
    ("import numba as nb\n@nb.njit(parallel=True)\ndef f(x):\n    return x\n", "parallel=True"),
    ("from numba import prange\n", "prange"),
    ("import numba as nb\n@nb.njit\ndef f(n):\n    for i in nb.prange(n):\n        pass\n", "prange"),
    ("import numpy as np\ndef f(x):\n    return np.argsort(x)\n", "np.argsort"),
    ("import numpy as np\ndef f(x):\n    return np.argsort(x, kind='quicksort')\n", "np.argsort"),
    ("import numpy as np\ndef f(x):\n    return np.sort(x)\n", "np.sort"),
    ("def f(x):\n    return x.argsort()\n", ".argsort()"),
    ("def f(x):\n    x.sort()\n", ".sort()"),
    ("import numpy as np\ndef f(x):\n    return np.argpartition(x, 3)\n", "np.argpartition"),
    ("import numpy as np\ndef f(x):\n    return np.partition(x, 3)\n", "np.partition"),
    ("def f(x):\n    return x.partition(3)\n", ".partition()"),
]


@pytest.mark.parametrize(("source", "form"), FLAGGED, ids=[f"{i}:{form}" for i, (_, form) in enumerate(FLAGGED)])
def test_scanner_flags(source: str, form: str) -> None:
    assert form in [f.form for f in scan_source(source)]


PASSED = [
    "import numpy as np\ndef f(x):\n    return np.argsort(x, kind='stable')\n",
    "import numpy as np\ndef f(x):\n    return np.sort(x, kind='mergesort')\n",
    "def f(x):\n    return x.argsort(kind='stable')\n",
    "import math\ndef f(x, y):\n    return math.pow(x, y) + math.exp(x) + math.tan(y)\n",
    "def f(x):\n    return x ** 2 + x ** 0.5 + x ** -1\n",
    "C = 2.0 ** (1.0 / 3.0) + 2 ** 63\n",
    "import numpy as np\ndef f(x):\n    return np.sqrt(x) + np.sum(x * x) + np.mean(x)\n",
    "import numba as nb\nimport numpy as np\n@nb.njit(cache=True)\ndef f(x, y):\n    x.sort()\n"
    "    return np.exp(x) + x ** y + np.argsort(x)\n",
    "import numba as nb\n@nb.njit(cache=True, fastmath=False, parallel=False)\ndef f(x):\n    return x\n",
    "class A:\n    def partition(self):\n        return 1\n    def run(self):\n        return self.partition()\n",
    "from uavcore.optim.ops.linalg import matmul_nt, sym_eig\ndef f(A, B):\n    return sym_eig(matmul_nt(A, B))\n",
]


@pytest.mark.parametrize("source", PASSED)
def test_scanner_passes(source: str) -> None:
    assert scan_source(source) == []


def test_svml_is_off_after_importing_uavcore() -> None:
    """Intel SVML (vectorised libm replacements with other last bits) is off once uavcore is
    imported; run in a fresh interpreter, where uavcore is imported before numba."""
    import subprocess
    import sys

    code = ("import os, uavcore, numba; "
            "print(os.environ['NUMBA_DISABLE_INTEL_SVML'], int(numba.config.DISABLE_INTEL_SVML), "
            "int(numba.config.USING_SVML))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.split() == ["1", "1", "0"]
    import numba

    import uavcore  # noqa: F401

    assert numba.config.USING_SVML is False
