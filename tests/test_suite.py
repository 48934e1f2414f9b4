"""The 56-instance suite: pinned digests, protocol rules (docs/requirements.md: Suite), cache behaviour.

Each terrain costs about a second to generate, so the default run generates only
terrains 0 (n0 = 1) and 3 (instances 0, 1, 6, 7); the whole suite is a slow test.
Digests are pinned for this platform's floating point (numpy 2.4 / scipy Qhull on x86-64).
"""

from __future__ import annotations

import json
import os
import shutil
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from uavcore import suite
from uavcore.errors import InvalidInstanceError
from uavcore.model.instance import Instance

PINNED = {
    0: "36bd684ff1ecd1fb935069271edc758cb611efaf4ec6344eedbabf225863e2f4",
    1: "b4e17494bf360b3af7569fa39b4143e359c59c47ad89a25c899e92a805e4610c",
    7: "0f13652f1f7a4f7d8962841bc7a5feff721b0c63196d04eb51310f13ace7ddf5",
    54: "f3be9986aad153d1bde30a1039275fad34a922cd5675f79791bac1584c299ac3",
}


@pytest.fixture(scope="module")
def fresh_cache(tmp_path_factory):
    """A cache with instances 0, 1, 7 generated from scratch (terrains 0 and 3)."""
    root = tmp_path_factory.mktemp("uavcache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("UAVCORE_CACHE_DIR", str(root))
        insts = {i: suite.load_instance(i) for i in (0, 1, 7)}
    return root, insts


@pytest.fixture
def cache_env(fresh_cache, monkeypatch):
    root, insts = fresh_cache
    monkeypatch.setenv("UAVCORE_CACHE_DIR", str(root))
    return root, insts


def _copy_terrain0(src_root: Path, dst_root: Path) -> None:
    src = src_root / suite.SUITE_VERSION
    dst = dst_root / suite.SUITE_VERSION
    dst.mkdir(parents=True)
    for name in (suite._terrain_path(0).name, suite._meta_path(0).name, suite._meta_path(1).name):
        shutil.copy(src / name, dst / name)


def _no_generation(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("terrain regenerated although the cache was valid")

    monkeypatch.setattr(suite, "generate_terrain", boom)


def test_pinned_digests(fresh_cache):
    _, insts = fresh_cache
    for i, inst in insts.items():
        assert inst.digest() == PINNED[i], f"instance {i}"
        assert inst.id == f"uav56-v1/{i:02d}"


def check_protocol(inst: Instance, i: int) -> None:
    """The protocol rules (docs/terrain.md) for suite instance ``i``."""
    k = 15 if i % 2 == 0 else 30
    assert inst.n_threats == k
    assert inst.H.shape == (900, 900) and np.isfinite(inst.H).all()
    x, y, z, R = inst.threats.T
    assert ((R >= 60) & (R <= 90)).all() and (R == np.round(R)).all()
    assert ((x >= 1) & (x <= 900) & (y >= 1) & (y <= 900)).all()
    ground = inst.H[y.astype(int) - 1, x.astype(int) - 1]
    assert ((z - ground >= -10.5) & (z - ground <= 30.5)).all()
    assert ((inst.start[:2] >= 18) & (inst.start[:2] <= 171)).all()
    assert ((inst.goal[:2] >= 729) & (inst.goal[:2] <= 882)).all()
    assert inst.start[2] == 150 and inst.goal[2] == 150
    for p in (inst.start, inst.goal):
        d = np.hypot(x - p[0], y - p[1])
        assert (d >= R + inst.drone_size + inst.danger_dist).all()
    assert (inst.zmin, inst.zmax, inst.drone_size, inst.danger_dist, inst.j_pen) == (100, 200, 1, 10, 1e4)
    p = inst.provenance
    assert p["index"] == i and p["terrain"] == i // 2 and p["n_threats"] == k
    assert p["generator_revision"] == suite.GENERATOR_REVISION and p["suite_version"] == suite.SUITE_VERSION
    assert -200 <= p["r0"] <= 400 and 100 <= p["rr"] <= 900
    assert (p["n"], p["mesh_size"], p["h0"]) == (8, 900, 130.0)


def test_protocol_rules(fresh_cache):
    _, insts = fresh_cache
    for i, inst in insts.items():
        check_protocol(inst, i)
    np.testing.assert_array_equal(insts[0].H, insts[1].H)  # terrain-major: 0 and 1 share terrain 0
    assert not np.array_equal(insts[0].threats[:, :2], insts[1].threats[:15, :2])


def test_threat_rules_on_many_draws():
    H = np.zeros((900, 900))
    for seed in range(200):
        g = np.random.default_rng(seed)
        k = (15, 30)[seed % 2]
        threats, start, goal, _ = suite._make_threats(H, k, g)
        inst = Instance(H=H, threats=threats, start=start, goal=goal, provenance={"index": 0})
        x, y, _z, R = inst.threats.T
        assert inst.n_threats == k and ((R >= 60) & (R <= 90)).all()
        assert ((x >= 60) & (x <= 720) & (y >= 60) & (y <= 900)).all()
        assert ((start[:2] >= 18) & (start[:2] <= 171)).all() and ((goal[:2] >= 729) & (goal[:2] <= 882)).all()
        for p in (start, goal):
            assert (np.hypot(x - p[0], y - p[1]) >= R + 11).all()


def test_cached_load_returns_same_digest_without_regenerating(cache_env, monkeypatch):
    _, insts = cache_env
    _no_generation(monkeypatch)
    for i in (0, 1, 7, "uav56-v1/07", "07"):
        inst = suite.load_instance(i)
        j = suite.parse_instance_ref(i)
        assert inst.digest() == insts[j].digest() == PINNED[j]
        np.testing.assert_array_equal(inst.H, insts[j].H)
    pair = suite._load_terrain_instances(0)
    assert pair[0].H is pair[1].H  # one heightmap per terrain


def test_regeneration_is_bit_identical(fresh_cache, tmp_path, monkeypatch):
    _, insts = fresh_cache
    monkeypatch.setenv("UAVCORE_CACHE_DIR", str(tmp_path))
    a = suite.load_instance(1)
    np.testing.assert_array_equal(a.H, insts[1].H)
    np.testing.assert_array_equal(a.threats, insts[1].threats)
    assert a.digest() == PINNED[1]
    files = sorted(p.name for p in (tmp_path / suite.SUITE_VERSION).iterdir())
    assert files == ["instance_01.g2.json", "terrain_00.g2.npy"]  # atomic writes leave no .tmp


def test_stale_revision_is_not_reused(fresh_cache, tmp_path, monkeypatch):
    root, _ = fresh_cache
    monkeypatch.setenv("UAVCORE_CACHE_DIR", str(tmp_path))
    _copy_terrain0(root, tmp_path)
    d = tmp_path / suite.SUITE_VERSION
    # files of an older generator, under their own names, are ignored
    np.save(d / "terrain_00.g1.npy", np.zeros((900, 900)))
    # a current-named JSON that says it comes from another revision is rebuilt
    mp = suite._meta_path(0)
    meta = json.loads(mp.read_text())
    meta["provenance"]["generator_revision"] = suite.GENERATOR_REVISION - 1
    meta["start"] = [20.0, 20.0, 150.0]
    meta["digest"] = None
    mp.write_text(json.dumps(meta))
    _no_generation(monkeypatch)  # the terrain file itself is valid
    inst = suite.load_instance(0)
    assert inst.digest() == PINNED[0]
    assert json.loads(mp.read_text())["provenance"]["generator_revision"] == suite.GENERATOR_REVISION


@pytest.mark.parametrize("damage", ["garbage", "wrong_shape", "edited_values"])
def test_corrupted_terrain_is_regenerated(fresh_cache, tmp_path, monkeypatch, damage):
    root, _ = fresh_cache
    monkeypatch.setenv("UAVCORE_CACHE_DIR", str(tmp_path))
    _copy_terrain0(root, tmp_path)
    tp = suite._terrain_path(0)
    if damage == "garbage":
        tp.write_bytes(b"\x93NUMPY garbage")
    elif damage == "wrong_shape":
        np.save(tp, np.zeros((10, 10)))
    else:  # a valid file with one changed height: only the JSON digest can tell
        H = np.load(tp)
        H[450, 450] += 1.0
        np.save(tp, H)
    inst = suite.load_instance(0)
    assert inst.digest() == PINNED[0]
    again = np.load(tp)
    np.testing.assert_array_equal(again, inst.H)


def test_corrupted_json_is_rebuilt_from_the_terrain(fresh_cache, tmp_path, monkeypatch):
    root, _ = fresh_cache
    monkeypatch.setenv("UAVCORE_CACHE_DIR", str(tmp_path))
    _copy_terrain0(root, tmp_path)
    suite._meta_path(0).write_text("{not json")
    suite._meta_path(1).write_text("[]")
    _no_generation(monkeypatch)
    assert suite.load_instance(0).digest() == PINNED[0]
    assert suite.load_instance(1).digest() == PINNED[1]
    assert json.loads(suite._meta_path(0).read_text())["digest"] == PINNED[0]


def _load_digest(args):
    root, i = args
    os.environ["UAVCORE_CACHE_DIR"] = root
    return suite.load_instance(i).digest()


def test_concurrent_first_use(tmp_path):
    import multiprocessing as mp

    with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as ex:
        got = list(ex.map(_load_digest, [(str(tmp_path), 0), (str(tmp_path), 0)]))
    assert got == [PINNED[0], PINNED[0]]
    assert not list((tmp_path / suite.SUITE_VERSION).glob("*.tmp"))


def test_cache_dir_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("UAVCORE_CACHE_DIR", str(tmp_path / "a"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert suite.cache_dir() == tmp_path / "a" / "uav56-v1"
    monkeypatch.delenv("UAVCORE_CACHE_DIR")
    assert suite.cache_dir() == tmp_path / "x" / "uavcore" / "uav56-v1"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert suite.cache_dir() == tmp_path / "home" / ".cache" / "uavcore" / "uav56-v1"


@pytest.mark.parametrize(("ref", "want"), [(0, 0), (55, 55), ("7", 7), ("07", 7), ("uav56-v1/07", 7),
                                           (" 12 ", 12), (np.int64(3), 3)])
def test_parse_instance_ref(ref, want):
    assert suite.parse_instance_ref(ref) == want
    assert suite.instance_id(want) == f"uav56-v1/{want:02d}"


@pytest.mark.parametrize(("ref", "msg"), [(56, "out of range"), (-1, "out of range"), ("uav99-v9/01", "unknown suite"),
                                          ("abc", "not an index"), (1.5, "must be an int or str"),
                                          (True, "must be an int or str"), ("100", "not an index")])
def test_parse_instance_ref_errors(ref, msg):
    with pytest.raises(InvalidInstanceError, match=msg):
        suite.parse_instance_ref(ref)


def test_seeding_is_independent_per_terrain():
    # any terrain can be generated alone: its parameters depend only on its index
    a = [suite._terrain_params(t)[1:] for t in range(suite.N_TERRAINS)]
    assert len(set(a)) == suite.N_TERRAINS
    assert suite._terrain_params(5)[1:] == a[5]


@pytest.mark.slow
def test_whole_suite(tmp_path, monkeypatch):
    monkeypatch.setenv("UAVCORE_CACHE_DIR", str(tmp_path))
    suite.generate_suite(workers=2)
    insts = suite.load_suite()
    assert len(insts) == suite.N_INSTANCES
    for i, inst in enumerate(insts):
        check_protocol(inst, i)
        if i in PINNED:
            assert inst.digest() == PINNED[i]
    assert len({inst.digest() for inst in insts}) == suite.N_INSTANCES
    rows = suite.suite_table()
    assert [r["id"] for r in rows] == [suite.instance_id(i) for i in range(suite.N_INSTANCES)]
    _no_generation(monkeypatch)
    suite.generate_suite(workers=2)  # everything cached: nothing to do


def test_terrain_points_matches_the_generator():
    from uavcore.terrain.mcclure import grow_cloud

    for t in (0, 3, 7):
        g, r0, rr = suite._terrain_params(t)
        n0 = grow_cloud(1, suite.H0, r0, rr, rng=g).x.size // 4  # same first draw: n0
        assert suite.terrain_points(t) == n0 * 4**suite.TERRAIN_ITERATIONS
    assert suite.terrain_points(7) == 5 * 4**8  # the worst case the benchmark times
