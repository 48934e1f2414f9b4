"""Instance validation (each rule names its field), save/load, digests, custom instances."""

from __future__ import annotations

import json
import math
import re
import zipfile

import numpy as np
import pytest

from uavcore.errors import InvalidInstanceError
from uavcore.model.instance import FORMAT_VERSION, Instance


def _H(rows: int = 100, cols: int = 120) -> np.ndarray:
    y, x = np.mgrid[0:rows, 0:cols]
    return 50.0 + 10.0 * np.sin(x / 9.0) * np.cos(y / 7.0)


def _kw(**over):
    kw = {"H": _H(), "threats": [[60.0, 50.0, 40.0, 20.0], [30.0, 80.0, 0.0, 10.0]],
          "start": [5.0, 5.0, 150.0], "goal": [115.0, 95.0, 150.0]}
    kw.update(over)
    return kw


def test_valid_instance_basics():
    inst = Instance(**_kw())
    assert (inst.rows, inst.cols, inst.n_threats) == (100, 120, 2)
    assert inst.limits == (1.0, 120.0, 1.0, 100.0)
    assert np.isinf(inst.threat_heights).all()
    for arr in (inst.H, inst.threats, inst.start, inst.goal, inst.threat_heights):
        assert not arr.flags.writeable
    # MATLAB rounding (halves away from zero), 1-based, clipped to the map
    assert inst.terrain_at(2.5, 1.0) == inst.H[0, 2]
    assert inst.terrain_at(-10.0, 1e9) == inst.H[99, 0]


def test_instance_copies_writable_input():
    H = _H()
    inst = Instance(**_kw(H=H))
    H[0, 0] = 1e9
    assert inst.H[0, 0] != 1e9


def _bad(field: str, **over):
    with pytest.raises(InvalidInstanceError, match=re.escape(field)):
        Instance(**_kw(**over))


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_heights(value):
    H = _H()
    H[3, 7] = value
    with pytest.raises(InvalidInstanceError, match=r"H \(heightmap\).*non-finite.*row 3, col 7"):
        Instance(**_kw(H=H))


def test_threat_centre_off_the_map_is_legal_and_kept(tmp_path):
    # centre 5 cells left of the map, R = 35: the cylinder reaches 30 cells into the map
    inst = Instance(**_kw(threats=[[-5.0, 50.0, 0.0, 35.0], [60.0, 101.0, 0.0, 5.0], [-100.0, 50.0, 0.0, 20.0]]))
    assert inst.n_threats == 3
    # the third one (distance 101 to the map >= R + D + S = 31) cannot influence any path
    assert inst.unreachable_threats() == [2]
    back = Instance.load(inst.save(tmp_path / "offmap.npz"))  # the same rule for instance files
    assert back.threats.tolist() == inst.threats.tolist() and back.digest() == inst.digest()
    _bad("start (5.0, 50.0) lies inside threats[0]", threats=[[-5.0, 50.0, 0.0, 35.0]], start=[5.0, 50.0, 150.0])


def test_heightmap_shape():
    _bad("H (heightmap) must have shape", H=np.zeros(10))
    _bad("H (heightmap) must be at least 2x2", H=np.zeros((1, 5)))
    _bad("H (heightmap) must be numeric", H=[["a", "b"], ["c", "d"]])


def test_threat_rules():
    _bad("threats must have shape", threats=[[1.0, 2.0]])
    _bad("threats must have shape", threats=[[1.0, 2.0, 3.0, 4.0, 5.0]])
    _bad("threats[1] has a non-positive radius", threats=[[60, 50, 0, 20], [30, 80, 0, 0]])
    _bad("threats[0] has a non-positive radius", threats=[[60, 50, 0, -5]])
    _bad("threats[0] has a non-finite value", threats=[[60, 50, np.nan, 5]])
    _bad("threat_heights must have shape", threat_heights=[1.0])
    _bad("threat_heights must be positive", threat_heights=[1.0, 0.0])
    inst = Instance(**_kw(threats=[]))
    assert inst.threats.shape == (0, 4)


@pytest.mark.parametrize("name", ["start", "goal"])
def test_endpoint_rules(name):
    _bad(f"{name} must have shape", **{name: [1.0, 2.0]})
    _bad(f"{name} (0.5, 5.0) is outside the map", **{name: [0.5, 5.0, 150.0]})
    _bad(f"{name} (5.0, 100.5) is outside the map", **{name: [5.0, 100.5, 150.0]})
    _bad(f"{name} must be finite", **{name: [5.0, np.nan, 150.0]})
    _bad(f"{name} altitude z=-1.0 is below the terrain", **{name: [5.0, 5.0, -1.0]})
    # inside threats[0]'s collision radius R + drone_size = 21 (but outside R = 20)
    _bad(f"{name} (80.5, 50.0) lies inside threats[0]", **{name: [80.5, 50.0, 150.0]})


def test_endpoint_in_danger_zone_but_outside_collision_is_allowed():
    inst = Instance(**_kw(start=[60.0 + 25.0, 50.0, 150.0]))  # R + D = 21 < 25 < R + D + S = 31
    assert inst.start[0] == 85.0


def test_start_goal_coincide():
    _bad("start and goal coincide", goal=[5.0, 5.0, 120.0])


@pytest.mark.parametrize(("over", "field"), [
    ({"zmin": 200.0, "zmax": 100.0}, "zmin < zmax"),
    ({"zmin": -1.0}, "zmin=-1.0"),
    ({"zmin": 150.0, "zmax": 150.0}, "zmin < zmax"),
    ({"zmax": np.inf}, "zmax must be finite"),
    ({"zmin": "low"}, "zmin must be a real number"),
    ({"drone_size": 0.0}, "drone_size must be positive"),
    ({"drone_size": np.nan}, "drone_size must be finite"),
    ({"danger_dist": -1.0}, "danger_dist must be non-negative"),
    ({"j_pen": 0.0}, "j_pen must be positive"),
    ({"j_pen": np.nan}, "j_pen must be positive"),
    ({"j_pen": None}, "j_pen must be a real number"),
    ({"resolution": 0.0}, "resolution must be positive"),
    ({"resolution": True}, "resolution must be a real number"),
])
def test_bad_constants(over, field):
    _bad(field, **over)


def test_inf_penalty_allowed_and_constants_are_floats():
    inst = Instance(**_kw(j_pen=math.inf, zmin=100, zmax=np.float32(200)))
    assert inst.j_pen == math.inf and type(inst.zmax) is float and type(inst.zmin) is float


def test_with_changes_revalidates():
    inst = Instance(**_kw())
    moved = inst.with_changes(start=[6.0, 6.0, 150.0])
    assert moved.start[0] == 6.0 and moved.digest() != inst.digest()
    with pytest.raises(InvalidInstanceError, match="start"):
        inst.with_changes(start=[60.0, 50.0, 150.0])


def test_digest_covers_every_cost_input():
    base = Instance(**_kw())
    d = base.digest()
    assert len(d) == 64 and d == Instance(**_kw()).digest()
    H = _H()
    H[10, 10] += 1e-9
    variants = [
        _kw(H=H), _kw(threats=[[60.0, 50.0, 40.0, 21.0], [30.0, 80.0, 0.0, 10.0]]),
        _kw(goal=[115.0, 95.0, 151.0]), _kw(threat_heights=[10.0, 20.0]),
        _kw(zmin=90.0), _kw(j_pen=1e5), _kw(danger_dist=5.0), _kw(resolution=2.0), _kw(drone_size=2.0),
    ]
    digests = {Instance(**v).digest() for v in variants}
    assert d not in digests and len(digests) == len(variants)
    # id and provenance are labels, not content
    assert Instance(**_kw(id="other", provenance={"a": 1})).digest() == d


def test_save_load_roundtrip(tmp_path):
    inst = Instance(**_kw(threat_heights=[30.0, math.inf], j_pen=math.inf, id="my/1", provenance={"k": [1, 2]}))
    p = inst.save(tmp_path / "sub" / "inst")
    assert p.name == "inst.npz" and p.exists()
    assert not list(p.parent.glob("*.tmp"))
    back = Instance.load(p)
    assert back.digest() == inst.digest()
    np.testing.assert_array_equal(back.H, inst.H)
    assert back.id == "my/1" and back.provenance == {"k": [1, 2]}
    assert back.j_pen == math.inf and back.threat_heights.tolist() == [30.0, math.inf]
    with zipfile.ZipFile(p) as z:
        assert sorted(z.namelist()) == ["H.npy", "meta.npy"]
        assert z.getinfo("H.npy").compress_type == zipfile.ZIP_DEFLATED
    meta = inst.metadata()
    json.dumps(meta)  # JSON-serialisable
    assert meta["format_version"] == FORMAT_VERSION and meta["digest"] == inst.digest()


def _rewrite(path, H=None, meta=None):
    with np.load(path) as z:
        H0, m0 = z["H"], json.loads(z["meta"].tobytes().decode())
    H = H0 if H is None else H
    m = m0 if meta is None else meta(m0)
    np.savez_compressed(path, H=H, meta=np.frombuffer(json.dumps(m).encode(), dtype=np.uint8))


def test_load_detects_digest_mismatch(tmp_path):
    p = Instance(**_kw()).save(tmp_path / "a.npz")
    H = _H()
    H[50, 50] += 1.0
    _rewrite(p, H=H)
    with pytest.raises(InvalidInstanceError, match="digest mismatch"):
        Instance.load(p)
    p2 = Instance(**_kw()).save(tmp_path / "b.npz")
    _rewrite(p2, meta=lambda m: {**m, "danger_dist": 11.0})
    with pytest.raises(InvalidInstanceError, match="digest mismatch"):
        Instance.load(p2)


def test_load_validates_edited_fields(tmp_path):
    p = Instance(**_kw()).save(tmp_path / "a.npz")
    _rewrite(p, meta=lambda m: {k: v for k, v in m.items() if k != "goal"})
    with pytest.raises(InvalidInstanceError, match="'goal'"):
        Instance.load(p)
    p = Instance(**_kw()).save(tmp_path / "b.npz")
    _rewrite(p, meta=lambda m: {**m, "threats": [[0, 0, 0, -5]], "threat_heights": [None], "digest": None})
    with pytest.raises(InvalidInstanceError, match=r"b\.npz: threats\[0\] has a non-positive radius"):
        Instance.load(p)
    p = Instance(**_kw()).save(tmp_path / "c.npz")
    _rewrite(p, meta=lambda m: {**m, "format_version": FORMAT_VERSION + 1})
    with pytest.raises(InvalidInstanceError, match="newer than supported"):
        Instance.load(p)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "missing", "no_meta", "meta_not_json", "meta_list"])
def test_load_corrupted_file(tmp_path, damage):
    p = Instance(**_kw()).save(tmp_path / "x.npz")
    data = p.read_bytes()
    if damage == "truncate":
        p.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        p.write_bytes(b"\x00not a zip file" * 100)
    elif damage == "missing":
        p.unlink()
    elif damage == "no_meta":
        np.savez_compressed(p, H=_H())
    elif damage == "meta_not_json":
        np.savez_compressed(p, H=_H(), meta=np.frombuffer(b"{nope", dtype=np.uint8))
    else:
        np.savez_compressed(p, H=_H(), meta=np.frombuffer(b"[1, 2]", dtype=np.uint8))
    with pytest.raises(InvalidInstanceError, match=re.escape(str(p))):
        Instance.load(p)


def test_from_metadata_rejects_non_dict_and_bad_threats():
    with pytest.raises(InvalidInstanceError, match="must be a dict"):
        Instance.from_metadata(_H(), [1, 2])
    meta = Instance(**_kw()).metadata()
    meta["threats"] = [[1, 2, 3], [4]]
    meta["digest"] = None
    with pytest.raises(InvalidInstanceError, match="threats"):
        Instance.from_metadata(_H(), meta)
    meta = Instance(**_kw()).metadata()
    meta["provenance"] = [1]
    with pytest.raises(InvalidInstanceError, match="provenance must be a JSON object"):
        Instance.from_metadata(_H(), meta)


# ---------------------------------------------------------------- custom instances
def test_from_heightmap_array_and_three_column_threats():
    inst = Instance.from_heightmap(_H(), [[60, 50, 20], [30, 80, 10]], [5, 5, 150], [115, 95, 150], id="mine")
    assert inst.threats.tolist() == [[60.0, 50.0, 0.0, 20.0], [30.0, 80.0, 0.0, 10.0]]
    assert inst.id == "mine"
    none = Instance.from_heightmap(_H(), None, [5, 5, 150], [115, 95, 150])
    assert none.n_threats == 0


@pytest.mark.parametrize("suffix", [".npy", ".npz", ".csv", ".txt"])
def test_from_heightmap_files(tmp_path, suffix):
    H = _H(40, 50)
    p = tmp_path / f"hm{suffix}"
    if suffix == ".npy":
        np.save(p, H)
    elif suffix == ".npz":
        np.savez(p, H=H)
    else:
        np.savetxt(p, H, delimiter="," if suffix == ".csv" else " ", fmt="%.17g")
    inst = Instance.from_heightmap(p, [[25, 20, 0, 5]], [2, 2, 120], [48, 38, 120], zmin=50, zmax=250)
    np.testing.assert_array_equal(inst.H, H)
    assert inst.provenance == {"heightmap_file": str(p)}
    assert (inst.zmin, inst.zmax) == (50.0, 250.0)
    back = Instance.load(inst.save(tmp_path / "custom.npz"))
    assert back.digest() == inst.digest()


def test_from_heightmap_file_errors(tmp_path):
    args = ([[25, 20, 5]], [2, 2, 120], [48, 38, 120])
    with pytest.raises(InvalidInstanceError, match="does not exist"):
        Instance.from_heightmap(tmp_path / "nope.npy", *args)
    (tmp_path / "a.tif").write_bytes(b"II*\x00")
    with pytest.raises(InvalidInstanceError, match="unsupported heightmap format '.tif'"):
        Instance.from_heightmap(tmp_path / "a.tif", *args)
    np.savez(tmp_path / "b.npz", Z=_H(40, 50))
    with pytest.raises(InvalidInstanceError, match="array named 'H'"):
        Instance.from_heightmap(tmp_path / "b.npz", *args)
    (tmp_path / "c.csv").write_text("1,2\n3,x\n")
    with pytest.raises(InvalidInstanceError, match=r"c\.csv could not be read"):
        Instance.from_heightmap(tmp_path / "c.csv", *args)
    (tmp_path / "d.npy").write_bytes(b"garbage")
    with pytest.raises(InvalidInstanceError, match=r"d\.npy could not be read"):
        Instance.from_heightmap(tmp_path / "d.npy", *args)
    with pytest.raises(InvalidInstanceError, match="threats must be a list"):
        Instance.from_heightmap(_H(40, 50), [[25, 20, 5], [1]], [2, 2, 120], [48, 38, 120])


def test_shared_immutable_heightmap_is_not_copied_and_hashes_agree():
    a = Instance(**_kw())
    b = Instance(**_kw(H=a.H, threats=[]))
    assert b.H is a.H
    c = Instance(**_kw(H=np.array(a.H), threats=[]))
    assert c.H is not a.H and c.digest() == b.digest()
