"""The 56-instance suite (docs/requirements.md: Suite): 28 McClure terrains x {15, 30} threats.

Instances follow the study's protocol (Shehadeh & Kůdela; MetaBox's ``createmodel`` port
with its off-by-one and start-only check fixed) but are **not** byte-identical to the
study's ``Model56.mat``, which cannot be regenerated without MATLAB's random streams.

**Where the terrain parameters come from.** Every terrain draws ``r0 ~ U[-200, 400]`` and
``rr ~ U[100, 900]`` (:data:`R0_RANGE`, :data:`RR_RANGE`): MetaBox's *custom* generation mode.
The study did not draw its terrains that way: its 28 terrains were hand-picked from 5 000
parameter combinations (the paper shows ``rr = ±60`` among its examples, outside this range).
The suite keeps MetaBox's ranges; it is a suite of the study's kind, not the study's terrains.

Ordering is terrain-major: instance ``i`` uses terrain ``i // 2``; even ``i`` has 15
threats, odd ``i`` has 30. Ids are ``"uav56-v1/07"``.

Seeding: one master seed; ``SeedSequence(MASTER_SEED).spawn(28)[t]`` is terrain ``t``'s
seed and its three children seed (terrain parameters + terrain), the 15-threat layout
and the 30-threat layout, so any instance can be generated alone and in any order.

Cache: ``$UAVCORE_CACHE_DIR`` or ``$XDG_CACHE_HOME/uavcore`` (default ``~/.cache/uavcore``),
subfolder ``uav56-v1``: ``terrain_TT.gR.npy`` (float64) and ``instance_II.gR.json`` where ``R``
is :data:`GENERATOR_REVISION`. The revision is bumped whenever the generated content
changes (terrain algorithm, draw order, threat rules), so caches written by an older
generator are regenerated, never silently reused; the JSON also records the revision
and the instance digest, and a digest mismatch (corrupted or edited terrain or JSON)
regenerates both files. Files are written atomically (temporary file + ``os.replace``),
so concurrent first uses are safe.
"""

from __future__ import annotations

import json
import math
import os
import re
import threading
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.errors import InvalidInstanceError
from uavcore.model.instance import Instance
from uavcore.rng import as_generator
from uavcore.terrain.mcclure import generate_terrain

__all__ = [
    "DEFAULT_INSTANCE",
    "GENERATOR_REVISION",
    "MASTER_SEED",
    "N_INSTANCES",
    "N_TERRAINS",
    "SUITE_VERSION",
    "cache_dir",
    "generate_suite",
    "instance_id",
    "load_instance",
    "load_suite",
    "parse_instance_ref",
    "suite_table",
    "terrain_points",
]

SUITE_VERSION = "uav56-v1"
GENERATOR_REVISION = 2
"""Revision of the generated content; 1 was the naive-interpolation skeleton (its
heightmaps differ from revision 2's in the last bits). Part of every cache file name."""
N_TERRAINS = 28
N_INSTANCES = 56
MASTER_SEED = 2501_14503  # the study's arXiv number
MAP_SIZE = 900
TERRAIN_ITERATIONS = 8
H0 = 130.0
R0_RANGE = (-200.0, 400.0)
RR_RANGE = (100.0, 900.0)
THREATS = (15, 30)
START_Z = 150.0
DEFAULT_INSTANCE = f"{SUITE_VERSION}/00"
_MAX_ENDPOINT_TRIES = 1000


def cache_dir() -> Path:
    """The suite's cache folder (created on demand)."""
    root = os.environ.get("UAVCORE_CACHE_DIR")
    if root:
        base = Path(root)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "uavcore"
    return base / SUITE_VERSION


def instance_id(i: int) -> str:
    """Stable id of instance ``i``: ``"uav56-v1/07"``."""
    return f"{SUITE_VERSION}/{i:02d}"


def parse_instance_ref(ref: int | str) -> int:
    """Index 0..55 from an int, ``"7"``, ``"07"`` or ``"uav56-v1/07"``."""
    if isinstance(ref, (int, np.integer)) and not isinstance(ref, bool):
        i = int(ref)
    elif isinstance(ref, str):
        m = re.fullmatch(r"(?:(?P<suite>[\w.-]+)/)?(?P<idx>\d{1,2})", ref.strip())
        if not m:
            msg = f"instance reference {ref!r} is not an index 0..55 or an id like '{SUITE_VERSION}/07'"
            raise InvalidInstanceError(msg)
        if m.group("suite") and m.group("suite") != SUITE_VERSION:
            msg = f"unknown suite {m.group('suite')!r} in {ref!r}; this library provides {SUITE_VERSION!r}"
            raise InvalidInstanceError(msg)
        i = int(m.group("idx"))
    else:
        msg = f"instance reference must be an int or str, got {type(ref).__name__}"
        raise InvalidInstanceError(msg)
    if not 0 <= i < N_INSTANCES:
        msg = f"instance index {i} out of range 0..{N_INSTANCES - 1}"
        raise InvalidInstanceError(msg)
    return i


def _terrain_seeds(t: int) -> list[np.random.SeedSequence]:
    return np.random.SeedSequence(MASTER_SEED).spawn(N_TERRAINS)[t].spawn(3)


def _terrain_params(t: int) -> tuple[np.random.Generator, float, float]:
    g = as_generator(_terrain_seeds(t)[0])
    r0 = float(g.uniform(*R0_RANGE))
    rr = float(g.uniform(*RR_RANGE))
    return g, r0, rr


def terrain_points(t: int) -> int:
    """Number of cloud points of terrain ``t`` (``n0 * 4^8``; its cost is proportional)."""
    g, _, _ = _terrain_params(t)
    return int(g.integers(1, 6)) * 4**TERRAIN_ITERATIONS  # the generator's first draw: n0 = randi(5)


def _mround(v: np.ndarray | float) -> np.ndarray:
    return np.floor(np.asarray(v) + 0.5)


def _make_threats(H: np.ndarray, k: int, g: np.random.Generator, drone: float = 1.0,
                  danger: float = 10.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Threats and endpoints per the study's ``CreateModel`` (MetaBox port, fixed).

    Returns ``(threats[K, 4], start[3], goal[3], redraws)``; start **and** goal must be at
    least ``R + D + S`` from every threat centre (the reference checks only the start).
    """
    M = H.shape[0]
    for redraw in range(100):
        U = g.random((k, 4))
        R = _mround(M / 15 + U[:, 3] * M / 30)
        x = _mround(np.minimum(R, 0.1 * M) + U[:, 0] * 0.7 * M)
        y = _mround(np.minimum(R, 0.1 * M) + U[:, 1] * 0.9 * M)
        z = _mround(H[y.astype(int) - 1, x.astype(int) - 1] - 10 + U[:, 2] * 40)
        threats = np.column_stack([x, y, z, R])
        for _ in range(_MAX_ENDPOINT_TRIES):
            xs = _mround((0.02 + 0.17 * g.random()) * M)
            xe = _mround((0.98 - 0.17 * g.random()) * M)
            ys = _mround((0.02 + 0.17 * g.random()) * M)
            ye = _mround((0.98 - 0.17 * g.random()) * M)
            ok = True
            for px, py in ((xs, ys), (xe, ye)):
                d = np.hypot(threats[:, 0] - px, threats[:, 1] - py)
                if np.any(d < threats[:, 3] + drone + danger):
                    ok = False
                    break
            if ok:
                return threats, np.array([xs, ys, START_Z]), np.array([xe, ye, START_Z]), redraw
    msg = "could not place start and goal outside every danger zone"
    raise RuntimeError(msg)


def _terrain_path(t: int) -> Path:
    return cache_dir() / f"terrain_{t:02d}.g{GENERATOR_REVISION}.npy"


def _meta_path(i: int) -> Path:
    return cache_dir() / f"instance_{i:02d}.g{GENERATOR_REVISION}.json"


def _atomic_write_bytes(path: Path, write: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _terrain_prov(t: int, r0: float, rr: float) -> dict[str, Any]:
    return {"suite_version": SUITE_VERSION, "generator_revision": GENERATOR_REVISION, "terrain": t,
            "generator": "mcclure", "n": TERRAIN_ITERATIONS, "mesh_size": MAP_SIZE, "h0": H0,
            "r0": r0, "rr": rr, "master_seed": MASTER_SEED}


def _terrain(t: int, regenerate: bool = False) -> tuple[np.ndarray, dict[str, Any]]:
    """Terrain ``t`` from the cache, generating (and caching) it if missing or unreadable."""
    g, r0, rr = _terrain_params(t)
    prov = _terrain_prov(t, r0, rr)
    path = _terrain_path(t)
    if not regenerate and path.exists():
        try:
            H = np.load(path, allow_pickle=False)
            if H.shape == (MAP_SIZE, MAP_SIZE) and H.dtype == np.float64:
                return H, prov
        except (OSError, ValueError, EOFError):
            pass  # corrupted cache entry: regenerate
    H = generate_terrain(TERRAIN_ITERATIONS, MAP_SIZE, H0, r0, rr, rng=g)
    _atomic_write_bytes(path, lambda fh: np.save(fh, H))
    return H, prov


def _build_instance(i: int, H: np.ndarray, terrain_prov: dict[str, Any]) -> Instance:
    t, which = divmod(i, 2)
    k = THREATS[which]
    g = as_generator(_terrain_seeds(t)[1 + which])
    threats, start, goal, redraws = _make_threats(H, k, g)
    prov = dict(terrain_prov, index=i, n_threats=k, threat_redraws=redraws)
    return Instance(H=H, threats=threats, start=start, goal=goal, id=instance_id(i), provenance=prov)


def _cached_instance(i: int, H: np.ndarray) -> tuple[Instance | None, bool]:
    """Instance ``i`` from its cached JSON.

    Returns:
        ``(instance, suspect_terrain)``: ``(None, False)`` when the JSON is missing,
        unreadable or from another generator revision (rebuild it); ``(None, True)`` when it
        is a current JSON whose digest does not match ``H`` (the terrain file is suspect).
    """
    mp = _meta_path(i)
    try:
        meta = json.loads(mp.read_text())
    except (OSError, ValueError):
        return None, False
    if (not isinstance(meta, dict) or not isinstance(meta.get("provenance"), dict)
            or meta["provenance"].get("generator_revision") != GENERATOR_REVISION or "digest" not in meta):
        return None, False
    try:
        return Instance.from_metadata(H, meta), False  # verifies the digest (heightmap included)
    except InvalidInstanceError as exc:
        return None, "digest mismatch" in str(exc)
    except (ValueError, KeyError, TypeError):
        return None, False


def _load_terrain_instances(t: int, which: tuple[int, ...] = (0, 1)) -> list[Instance]:
    """The instances ``2t + w`` for ``w`` in ``which``, sharing one read-only heightmap."""
    H, prov = _terrain(t)
    for attempt in range(2):
        result: list[Instance] = []
        built: list[bool] = []
        suspect = False
        for w in which:
            inst, bad_terrain = _cached_instance(2 * t + w, H)
            built.append(inst is None)
            suspect = suspect or bad_terrain
            if inst is None:
                inst = _build_instance(2 * t + w, H, prov)
            result.append(inst)
            H = inst.H  # share the instance's immutable copy (hashed once)
        if not suspect or attempt:
            break
        # A current JSON does not match the heightmap: the terrain file may be corrupted, so
        # regenerate it and rebuild (a JSON that still fails is then rewritten).
        H, prov = _terrain(t, regenerate=True)
    for w, inst, new in zip(which, result, built):
        if new:
            data = json.dumps(inst.metadata()).encode()
            _atomic_write_bytes(_meta_path(2 * t + w), lambda fh, data=data: fh.write(data))
    return result


def load_instance(ref: int | str) -> Instance:
    """Instance ``ref`` (0..55 or ``"uav56-v1/07"``), generated on first use and cached.

    Args:
        ref: index, ``"07"`` or ``"uav56-v1/07"``.

    Returns:
        The validated instance (its digest verified against the cache).

    Raises:
        InvalidInstanceError: ``ref`` is not a valid reference.

    Example:
        >>> inst = load_instance("uav56-v1/07")
        >>> inst.n_threats
        30
    """
    i = parse_instance_ref(ref)
    return _load_terrain_instances(i // 2, (i % 2,))[0]


def _warm_terrain(t: int) -> int:
    _load_terrain_instances(t)
    return t


def generate_suite(workers: int | None = None, progress: bool = False) -> None:
    """Generate the missing cache entries of the 56 instances, in parallel over terrains.

    Args:
        workers: processes (default: one per core, at most one per missing terrain);
            ``1`` generates in this process.
        progress: show a tqdm bar.

    A terrain counts as present when its heightmap and both JSON files of the current
    :data:`GENERATOR_REVISION` exist; their content is verified when they are loaded.
    """
    todo = [t for t in range(N_TERRAINS)
            if not (_terrain_path(t).exists() and _meta_path(2 * t).exists() and _meta_path(2 * t + 1).exists())]
    if not todo:
        return
    workers = workers or min(len(todo), os.cpu_count() or 1)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc="terrains", unit="terrain")
    if workers <= 1:
        for t in todo:
            _warm_terrain(t)
            if bar:
                bar.update()
    else:
        todo.sort(key=lambda t: -terrain_points(t))  # largest first: balanced workers
        from uavcore.pools import process_pool

        # spawned, not forked: a caller may already run threads (Numba's pool, a ROS executor)
        with process_pool(workers) as ex:
            for fut in as_completed([ex.submit(_warm_terrain, t) for t in todo]):
                fut.result()
                if bar:
                    bar.update()
    if bar:
        bar.close()


def load_suite(workers: int | None = None, progress: bool = False) -> list[Instance]:
    """All 56 instances in index order (generating missing ones first, in parallel).

    The two instances of a terrain share one read-only heightmap array.
    """
    generate_suite(workers=workers, progress=progress)
    return [inst for t in range(N_TERRAINS) for inst in _load_terrain_instances(t)]


def suite_table() -> list[dict[str, Any]]:
    """One row per instance for listings (uses the cache; generates what is missing)."""
    rows = []
    for i, inst in enumerate(load_suite()):
        p = inst.provenance
        rows.append({
            "id": inst.id, "terrain": i // 2, "threats": inst.n_threats,
            "r0": round(p.get("r0", math.nan), 2), "rr": round(p.get("rr", math.nan), 2),
            "H_min": round(float(inst.H.min()), 1), "H_max": round(float(inst.H.max()), 1),
            "start": inst.start[:2].tolist(), "goal": inst.goal[:2].tolist(),
        })
    return rows
