"""MCAP run records: rosbag2 conventions, two independent readers, crash recovery."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import uavcore
from uavcore.records import (
    TOPIC_COST,
    TOPIC_PATH,
    TOPIC_RUN,
    RecordWriter,
    RunRecord,
    read_runs,
    record_files,
)
from uavcore.records.rosmsg import DELIMITER, message_definition, type_hash


@pytest.fixture(scope="module")
def runs() -> list[RunRecord]:
    prob = uavcore.Problem(uavcore.load_instance(1), 5, parallel=False)
    out = []
    for seed in (1, 2):
        res = uavcore.minimize(prob, "RS", budget=300, seed=seed)
        out.append(RunRecord.from_result(prob, res, config={"repeat": seed, "note": "ünïcode"}, source="sweep",
                                         run_id=f"RS|{prob.instance.id}|DV5|B20|r{seed}", base_budget=20))
    out.append(RunRecord.failed(run_id="bad", source="node", error="InvalidOptionError: nope",
                                instance_id="uav56-v1/01", n_waypoints=5, budget=300, optimizer="RS"))
    return out


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory, runs: list[RunRecord]) -> Path:
    d = tmp_path_factory.mktemp("rec") / "bag"
    with RecordWriter(d, metadata={"who": "test"}) as w:
        for r in runs:
            w.write_run(r)
    return d


def test_definition_is_rosbag2_concatenated_form() -> None:
    d = message_definition("nav_msgs/msg/Path")
    share = Path(sys.prefix) / "share"
    if (share / "nav_msgs/msg/Path.msg").exists():
        assert d.startswith((share / "nav_msgs/msg/Path.msg").read_text())
        assert ("\n" + DELIMITER + "\nMSG: std_msgs/Header\n" + (share / "std_msgs/msg/Header.msg").read_text()) in d
    names = [ln[5:] for ln in d.splitlines() if ln.startswith("MSG: ")]
    assert len(names) == len(set(names))  # each dependency once
    assert set(names) == {"geometry_msgs/PoseStamped", "geometry_msgs/Pose", "geometry_msgs/Point",
                          "geometry_msgs/Quaternion", "std_msgs/Header", "builtin_interfaces/Time"}
    assert names[0] == "geometry_msgs/PoseStamped"  # depth-first, sorted
    assert type_hash("nav_msgs/msg/Path").startswith("RIHS01_1957a5bb")


def test_file_follows_rosbag2_conventions(bag: Path, runs: list[RunRecord]) -> None:
    from mcap.reader import make_reader

    (f,) = record_files(bag)
    assert f.name == "bag_0.mcap"
    with open(f, "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summ = reader.get_summary()
        assert summ is not None and summ.statistics.message_count == 3 * len(runs)
        assert {s.encoding for s in summ.schemas.values()} == {"ros2msg"}
        for ch in summ.channels.values():
            assert ch.message_encoding == "cdr"
            qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
            assert qos[0]["history"] == "keep_last" and qos[0]["reliability"] == "reliable"
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
        metas = {m.name: m.metadata for m in reader.iter_metadata()}
    info = yaml.safe_load(metas["rosbag2"]["serialized_metadata"])["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["message_count"] == 3 * len(runs)
    assert info["custom_data"]["who"] == "test"
    side = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert side["relative_file_paths"] == ["bag_0.mcap"]
    assert isinstance(side["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"], list)


def _reader_mcap(bag: Path) -> list[tuple[str, int, object]]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = []
    for f in record_files(bag):
        with open(f, "rb") as fh:
            for _schema, ch, msg, dec in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                out.append((ch.topic, msg.log_time, _plain(ch.topic, dec)))
    return out


def _reader_rosbags(bag: Path) -> list[tuple[str, int, object]]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    out = []
    with Reader(bag) as rd:
        for conn, t, raw in rd.messages():
            out.append((conn.topic, t, _plain(conn.topic, ts.deserialize_cdr(raw, conn.msgtype))))
    return out


def _plain(topic: str, m: object) -> object:
    """Decoder-independent content of a message."""
    if topic == TOPIC_RUN:
        return json.loads(m.data)  # type: ignore[attr-defined]
    if topic == TOPIC_PATH:
        return (m.header.frame_id, [(p.pose.position.x, p.pose.position.y, p.pose.position.z,  # type: ignore[attr-defined]
                                     p.pose.orientation.z, p.pose.orientation.w) for p in m.poses])
    st = m.status[0]  # type: ignore[attr-defined]
    return (int(st.level), st.name, st.hardware_id, [(kv.key, kv.value) for kv in st.values])


def test_two_independent_readers_agree(bag: Path, runs: list[RunRecord]) -> None:
    a = _reader_mcap(bag)
    b = _reader_rosbags(bag)
    assert len(a) == len(b) == 3 * len(runs)
    assert sorted(a, key=lambda x: (x[1], x[0])) == sorted(b, key=lambda x: (x[1], x[0]))
    by_topic: dict[str, list[object]] = {}
    for topic, _t, content in a:
        by_topic.setdefault(topic, []).append(content)
    # the JSON record is the one written, the path is the record's map-frame path, frame "map"
    for r, js, (frame, poses) in zip(runs, by_topic[TOPIC_RUN], by_topic[TOPIC_PATH]):
        assert RunRecord.from_json(js).to_json() == r.to_json()
        assert frame == "map"
        np.testing.assert_allclose(np.array(poses)[:, :3].reshape(-1, 3) if poses else np.empty((0, 3)),
                                   r.map_path())
    assert dict(by_topic[TOPIC_COST][0][3])["total"] == repr(runs[0].f)
    # the three messages of one run share one log time
    times = {}
    for topic, t, _ in a:
        times.setdefault(t, set()).add(topic)
    assert all(v == {TOPIC_RUN, TOPIC_PATH, TOPIC_COST} for v in times.values())


def test_read_runs_round_trip(bag: Path, runs: list[RunRecord]) -> None:
    got = read_runs(bag)
    assert [g.to_json() for g in got] == [r.to_json() for r in runs]
    g = got[0]
    assert g.history.shape[1] == 2 and g.path.shape == (7, 3) and g.x.shape == (15,)
    assert g.config["n_threats"] == 30 and g.config["note"] == "ünïcode"
    assert g.versions["numpy"] == np.__version__
    bad = got[2]
    assert not bad.ok and math.isinf(bad.f) and bad.error.startswith("InvalidOptionError")
    assert json.loads(bad.to_json())["f"] == "inf"  # standard JSON, no Infinity literal


def test_writer_never_overwrites(tmp_path: Path, runs: list[RunRecord]) -> None:
    d = tmp_path / "b"
    for _ in range(2):
        with RecordWriter(d) as w:
            w.write_run(runs[0])
    assert [p.name for p in record_files(d)] == ["b_0.mcap", "b_1.mcap"]
    assert len(read_runs(d)) == 2
    with pytest.raises(FileExistsError):
        RecordWriter(d / "b_0.mcap")
    with pytest.raises(TypeError, match="RunRecord"):
        RecordWriter(tmp_path / "c").write_run("not a record")  # type: ignore[arg-type]


def test_every_truncation_keeps_complete_runs(bag: Path, runs: list[RunRecord], tmp_path: Path) -> None:
    """Cut the file at many offsets (a writer killed anywhere): the reader returns a prefix of the runs."""
    data = record_files(bag)[0].read_bytes()
    expected = [r.to_json() for r in runs]
    seen = set()
    for cut in np.linspace(0, len(data), 60).astype(int):
        p = tmp_path / f"cut_{cut}.mcap"
        p.write_bytes(data[:cut])
        errors: list[str] = []
        got = [g.to_json() for g in read_runs(p, errors)]
        assert got == expected[: len(got)]
        seen.add(len(got))
        if cut < len(data):
            assert errors or len(got) == len(runs)
        p.unlink()
    assert seen >= {0, len(runs)}


_KILL_SCRIPT = textwrap.dedent("""
    import sys, time, numpy as np
    from uavcore.records import RecordWriter, RunRecord
    w = RecordWriter(sys.argv[1])
    i = 0
    while True:
        r = RunRecord(run_id=f"r{i}", source="sweep", instance_id="uav56-v1/00", instance_digest="x",
                      n_waypoints=5, budget=100, optimizer="RS", f=float(i), nfev=100,
                      history=np.column_stack([np.arange(1, 201), np.linspace(9e3, i, 200)]),
                      x=np.full(15, 0.5), path=np.random.default_rng(i).uniform(0, 900, (7, 3)))
        w.write_run(r)
        print(i, flush=True)
        i += 1
""")


def test_sigkill_mid_write_keeps_every_complete_run(tmp_path: Path) -> None:
    script = tmp_path / "writer.py"
    script.write_text(_KILL_SCRIPT)
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, str(script), str(out)], stdout=subprocess.PIPE, text=True)
    reported = -1
    t0 = time.monotonic()
    try:
        while reported < 40 and time.monotonic() - t0 < 60:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            reported = int(line)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert reported >= 40, "the writer did not get going"
    errors: list[str] = []
    got = read_runs(out, errors)
    ids = [g.run_id for g in got]
    assert ids == [f"r{i}" for i in range(len(ids))]  # complete runs, in order, none duplicated
    assert len(ids) >= reported + 1  # every run reported as written is readable
    assert all(g.path.shape == (7, 3) and g.history.shape == (200, 2) for g in got)


def test_seal_truncated_rewrites_complete_runs(bag: Path, runs: list[RunRecord], tmp_path: Path) -> None:
    from rosbags.rosbag2 import Reader

    from uavcore.records import seal_truncated

    data = record_files(bag)[0].read_bytes()
    d = tmp_path / "crashed"
    d.mkdir()
    target = d / "crashed_0.mcap"
    for frac in np.linspace(0.2, 0.95, 16):  # a writer killed after one or two runs
        target.write_bytes(data[: int(len(data) * frac)])
        n = len(read_runs(d))
        if 0 < n < len(runs):
            break
    assert 0 < n < len(runs)
    assert seal_truncated(d, min_age=3600) == []  # a recent file may belong to a live writer: untouched
    (res,) = seal_truncated(d, min_age=0.0)
    assert res[0].name == "crashed_0.mcap" and res[1] is not None and res[1].name == "crashed_1.mcap" and res[2] == n
    assert [p.name for p in record_files(d)] == ["crashed_1.mcap"]
    assert [r.to_json() for r in read_runs(d)] == [r.to_json() for r in runs[:n]]
    with Reader(d) as rd:  # complete again: the rosbag2 reader opens the folder
        assert sum(1 for c, _, _ in rd.messages() if c.topic == TOPIC_RUN) == n


def test_run_key_and_method_label_from_recorded_fields() -> None:
    """Keys come from fields every record has always held, so folders of older code get the same keys."""
    from uavcore.records.key import method_label, run_key, sweep_run_id

    r = RunRecord(run_id="DE|uav56-v1/07|DV10|B1000|r0", source="sweep", instance_id="uav56-v1/07",
                  instance_digest="", n_waypoints=10, budget=30000, base_budget=1000, optimizer="DE",
                  options={"pop_size": 100, "F": 0.5, "CR": 0.9}, seed=42, config={"repeat": 0})
    assert method_label(r.optimizer, r.options) == "DE" and sweep_run_id(r) == r.run_id
    k = run_key(r)
    assert k == ("DE", "uav56-v1/07", 10, 30000, "42", "r0", "sweep")
    r.options = {"pop_size": 20.0, "F": 0.5, "CR": 0.9}
    assert run_key(r).method == "DE[pop_size=20]" and sweep_run_id(r).startswith("DE[pop_size=20]|")
    assert method_label("DE", {"CR": 0.1, "pop_size": 20}) == "DE[CR=0.1,pop_size=20]"  # sorted, canonical


def test_readers_name_the_file_and_refuse_non_mcap(tmp_path: Path, bag: Path) -> None:
    from uavcore.records import NotARecordError, record_files

    assert all(r.file and r.file.endswith(".mcap") for r in read_runs(bag))
    (tmp_path / "x.mcap").write_bytes(b"PK\x03\x04 a zip file")
    with pytest.raises(NotARecordError, match="not an MCAP record file"):
        record_files(tmp_path / "x.mcap")
    (tmp_path / "none").mkdir()
    assert record_files(tmp_path / "none") == []
    with pytest.raises(NotARecordError, match="no .mcap record files"):
        record_files(tmp_path / "none", require=True)
