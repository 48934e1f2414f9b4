"""The kernel cache follows every source of a watched package (uavcore/_kernel_cache.py).

Numba stamps a cached kernel with its own file only. The end-to-end test builds a two-module
package in a temporary folder (``caller.py``'s kernel calls ``callee.py``'s function), runs it,
changes only ``callee.py`` and runs it again in a new process, with a cache folder of its own:
watched, the second process computes with the new callee; not watched (Numba alone), it loads
the old machine code from the cache, which shows that the test can tell the two apart.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from uavcore import _kernel_cache

CALLER = """
import numba as nb
from pkg.callee import g


@nb.njit(cache=True)
def f(x):
    return g(x) + 1.0
"""

CALLEE = """
import numba as nb


@nb.njit(cache=True)
def g(x):
    return x * {factor}
"""

RUN = """
import sys
import uavcore  # installs the locators
from uavcore import _kernel_cache
if sys.argv[2] == "watch":
    _kernel_cache.watch(sys.argv[1] + "/pkg")
sys.path.insert(0, sys.argv[1])
from pkg.caller import f
print(f(10.0))
"""


def _run(root: Path, cache: Path, mode: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    r = subprocess.run([sys.executable, "-c", RUN, str(root), mode], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return float(r.stdout.split()[-1])


@pytest.mark.parametrize("mode", ["watch", "numba-alone"])
def test_a_changed_callee_is_compiled_again(tmp_path: Path, mode: str) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "callee.py").write_text(CALLEE.format(factor=2.0))
    cache = tmp_path / "cache"
    assert _run(tmp_path, cache, mode) == 21.0
    assert _run(tmp_path, cache, mode) == 21.0  # loaded from the cache
    (pkg / "callee.py").write_text(CALLEE.format(factor=3.0))  # only the callee changes
    if mode == "watch":
        assert _run(tmp_path, cache, mode) == 31.0
    else:  # Numba's own stamp: the caller's file is unchanged, its cached code still has g = 2x
        assert _run(tmp_path, cache, mode) == 21.0


def test_uavcore_kernels_carry_the_package_digest() -> None:
    from uavcore.model import _kernels
    from uavcore.optim.ops import linalg

    assert _kernel_cache.is_installed()
    digest = _kernel_cache.sources_digest(_kernel_cache.PACKAGE)
    for kernel in (linalg.sym_eig, _kernels.cost_batch_serial):
        locator = kernel._cache._impl.locator
        assert isinstance(locator, tuple(_kernel_cache.LOCATORS)), type(locator)
        _own, stamped = locator.get_source_stamp()
        assert stamped == digest


def test_sources_digest_follows_every_source(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "a.py").write_text("A = 1\n")
    (tmp_path / "sub/b.py").write_text("B = 2\n")
    (tmp_path / "notes.txt").write_text("not a source")
    d0 = _kernel_cache.sources_digest(tmp_path)
    (tmp_path / "notes.txt").write_text("still not a source")
    assert _kernel_cache.sources_digest(tmp_path) == d0
    os.utime(tmp_path / "a.py", (0, 0))  # a touched file is the same source
    assert _kernel_cache.sources_digest(tmp_path) == d0
    (tmp_path / "sub/b.py").write_text("B = 3\n")
    d1 = _kernel_cache.sources_digest(tmp_path)
    assert d1 != d0
    (tmp_path / "sub/b.py").rename(tmp_path / "b.py")  # the same bytes elsewhere: another package
    assert _kernel_cache.sources_digest(tmp_path) != d1


def test_install_is_idempotent() -> None:
    from numba.core import caching

    before = list(caching.CacheImpl._locator_classes)
    _kernel_cache.install()
    assert caching.CacheImpl._locator_classes == before
    assert before[:3] == _kernel_cache.LOCATORS and caching.InTreeCacheLocator in before


def test_a_user_set_locator_list_is_named() -> None:
    env = dict(os.environ, NUMBA_CACHE_LOCATOR_CLASSES="InTreeCacheLocator")
    r = subprocess.run([sys.executable, "-W", "always", "-c",
                        "import uavcore; from uavcore import _kernel_cache; print(_kernel_cache.is_installed())"],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[-1] == "False"
    assert "NUMBA_CACHE_LOCATOR_CLASSES is set" in r.stderr and "stamps are off" in r.stderr, r.stderr
