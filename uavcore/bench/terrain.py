"""Terrain and suite timings (targets: docs/requirements.md): fast McClure vs the naive reference, suite cold/cached.

:func:`bench_terrain` returns numbers and prints nothing; ``uav-bench bench`` formats them.
"""

from __future__ import annotations

import os
import platform
import tempfile
import time
from typing import Any

import numpy as np

__all__ = ["WORST_CASE_TERRAIN", "bench_terrain"]

#: Suite terrain whose cloud has the most points (n0 = 5, 327 680 points; the first such).
WORST_CASE_TERRAIN = 7


def bench_terrain(terrain: int = WORST_CASE_TERRAIN, reference: bool = True, suite: bool = True,
                  workers: int = 2, repeats: int = 1) -> dict[str, Any]:
    """Time terrain generation and the suite cache.

    Args:
        terrain: suite terrain index to time (default: the worst case, n0 = 5).
        reference: also time the naive reference (``method="reference"``, ~10 s or more) on
            the same terrain and report the speed-up and the largest relative difference.
        suite: also time the whole suite cold (``workers`` processes, into a temporary
            cache) and the cached load of all 56 instances.
        workers: processes for the cold suite.
        repeats: runs of the fast generator (the best wall time is reported).

    Returns:
        A flat dict: ``terrain``, ``n0``, ``points``, ``fast_s`` / ``fast_cpu_s`` (one 900 x 900
        terrain, JIT already compiled), and, as requested, ``reference_s``, ``speedup``,
        ``max_rel_diff``, ``suite_cold_s``, ``suite_workers``, ``suite_cached_s``
        (``load_suite()`` of all 56 from the cache), plus ``cpu_count`` and ``machine``.
        Wall times on a loaded machine are noisy: compare ratios from one call.
    """
    from uavcore import suite as S
    from uavcore.terrain.mcclure import TerrainMethod, generate_terrain

    generate_terrain(3, 16, rng=0)  # compile / load the Numba kernels outside the timings
    points = S.terrain_points(terrain)
    out: dict[str, Any] = {"terrain": terrain, "n0": points // 4**S.TERRAIN_ITERATIONS, "points": points,
                           "cpu_count": os.cpu_count(), "machine": platform.machine()}

    def run(method: TerrainMethod) -> tuple[np.ndarray, float, float]:
        g, r0, rr = S._terrain_params(terrain)
        w, c = time.perf_counter(), time.process_time()
        H = generate_terrain(S.TERRAIN_ITERATIONS, S.MAP_SIZE, S.H0, r0, rr, rng=g, method=method)
        return H, time.perf_counter() - w, time.process_time() - c

    best = None
    for _ in range(max(1, repeats)):
        H, wall, cpu = run("fast")
        if best is None or wall < best[1]:
            best = (H, wall, cpu)
    assert best is not None
    H_fast, out["fast_s"], out["fast_cpu_s"] = best
    if reference:
        H_ref, out["reference_s"], out["reference_cpu_s"] = run("reference")
        out["speedup"] = out["reference_s"] / out["fast_s"]
        out["max_rel_diff"] = float(np.max(np.abs(H_fast - H_ref)) / np.max(np.abs(H_ref)))
    if suite:
        old = os.environ.get("UAVCORE_CACHE_DIR")
        with tempfile.TemporaryDirectory(prefix="uavcore-bench-") as tmp:
            os.environ["UAVCORE_CACHE_DIR"] = tmp
            try:
                w = time.perf_counter()
                S.generate_suite(workers=workers)
                out["suite_cold_s"] = time.perf_counter() - w
                out["suite_workers"] = workers
                w = time.perf_counter()
                insts = S.load_suite()
                out["suite_cached_s"] = time.perf_counter() - w
                out["suite_instances"] = len(insts)
            finally:
                if old is None:
                    os.environ.pop("UAVCORE_CACHE_DIR", None)
                else:
                    os.environ["UAVCORE_CACHE_DIR"] = old
    return out
