"""Numba's on-disk cache of the compiled kernels, kept in step with all of the sources.

Numba stamps a cached kernel with a hash of *its own* source file only. A kernel compiles the
functions it calls into itself, so when one of them changes in another module (``sym_eig`` in
``optim/ops/linalg.py``, called by ELSHADE-SPACMA's generation step in
``optim/algorithms/elshade_spacma.py``), the caller's cache entry still matches its unchanged
file and the next process loads the old machine code without recompiling: after an update, a
run would silently compute with code that is no longer in the repository.

:func:`install` (called by ``import uavcore``, before any kernel is defined) puts locators in
front of Numba's own: the same cache folders, but for a source file of a watched package
(``uavcore``), the stamp also holds a digest of every Python source of that package. Any change
to the package's sources then makes every one of its cached kernels stale, and each is
compiled again once. Files outside the watched packages keep Numba's own stamp, so other
libraries' caches behave as before. A process that still runs older code writes entries
stamped with the older digest, which newer processes do not load.

A ``NUMBA_CACHE_LOCATOR_CLASSES`` set by the user takes precedence (Numba reads it first), and
then this protection is off (:func:`install` warns).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from numba.core import caching

PACKAGE = Path(__file__).resolve().parent
"""The ``uavcore`` package folder."""

_watched: dict[str, str | None] = {str(PACKAGE): None}
"""Watched package folders (absolute, resolved) and their sources' digests (computed on first use)."""


def sources_digest(root: str | os.PathLike[str]) -> str:
    """SHA-256 over every ``*.py`` file under ``root``: each relative path and its bytes, in
    sorted path order (``__pycache__`` folders hold none)."""
    root = Path(root)
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def watch(root: str | os.PathLike[str]) -> None:
    """Also stamp the kernels of the package folder ``root`` with its sources' digest (for
    kernels defined after this call)."""
    _watched.setdefault(str(Path(root).resolve()), None)


def _package_digest(py_file: str) -> str | None:
    """The digest of the watched package that holds ``py_file``, or None if none does."""
    path = os.path.realpath(py_file)
    for root in _watched:
        if path.startswith(root + os.sep):
            digest = _watched[root]
            if digest is None:
                digest = _watched[root] = sources_digest(root)
            return digest
    return None


class _PackageStamp:
    """Mixin for Numba's locators: a watched package's digest beside the file's own stamp."""

    _py_file: str

    def get_source_stamp(self) -> Any:
        own = super().get_source_stamp()  # type: ignore[misc]
        digest = _package_digest(self._py_file)
        return own if digest is None else (own, digest)


class UserProvidedKernelCache(_PackageStamp, caching.UserProvidedCacheLocator):
    """``$NUMBA_CACHE_DIR``, when set."""


class InTreeKernelCache(_PackageStamp, caching.InTreeCacheLocator):
    """``__pycache__`` beside the sources, when writable."""


class UserWideKernelCache(_PackageStamp, caching.UserWideCacheLocator):
    """The user's cache folder (``~/.cache/numba``)."""


LOCATORS = [UserProvidedKernelCache, InTreeKernelCache, UserWideKernelCache]
"""Tried in Numba's own order (user-provided folder, in-tree, user-wide), then Numba's others."""


def install() -> None:
    """Put :data:`LOCATORS` in front of Numba's locators for every kernel defined from now on
    (idempotent)."""
    from numba.core import config

    if config.CACHE_LOCATOR_CLASSES:
        import warnings

        warnings.warn("NUMBA_CACHE_LOCATOR_CLASSES is set, so Numba uses those locators and uavcore's kernel "
                      "cache stamps are off: a cached kernel is not compiled again when a function it calls "
                      "changes in another module (uavcore/_kernel_cache.py)", RuntimeWarning, stacklevel=2)
    impl = caching.CacheImpl
    current = list(impl._locator_classes)
    if current[:len(LOCATORS)] == LOCATORS:
        return
    impl._locator_classes = LOCATORS + [c for c in current if c not in LOCATORS]


def is_installed() -> bool:
    """Whether :func:`install` is in effect (and no user-set locator list overrides it)."""
    from numba.core import config

    return not config.CACHE_LOCATOR_CLASSES and caching.CacheImpl._locator_classes[:len(LOCATORS)] == LOCATORS
