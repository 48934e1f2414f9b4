"""Foreign files in the record folder never stop planning and are never touched (real DDS,
the node in a subprocess).

Each case starts a node with ``record:=true`` on a folder prepared with files the node did not
write (text or zeros named ``.mcap``, an empty file, another program's MCAP, complete or
truncated, and a truncated run file of another producer named as the node names its own):
the next goal is planned and published, ``get_plan`` answers with a path, the node records
beside them into a new file of its own, names them once in the log, and every one of them is
byte-identical afterwards; both readers (``mcap``, and ``rosbags`` on the folder) read the
node's runs.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from _record_folders import QUICK, folder_bytes, serves
from _rosnode import close_node, start_node

pytestmark = pytest.mark.ros


def _foreign_mcap(path: Path, cut: int | None = None) -> None:
    """Another program's MCAP (JSON messages, no ROS schema); ``cut``: only its first bytes."""
    from mcap.writer import Writer

    tmp = path.with_suffix(".tmp")
    with open(tmp, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="someone else's logger")
        sid = w.register_schema("reading", "jsonschema", b'{"type": "object"}')
        cid = w.register_channel("/sensor", "json", sid)
        for i in range(50):
            w.add_message(cid, log_time=i, data=b'{"v": %d}' % i, publish_time=i)
        w.finish()
    data = tmp.read_bytes()
    tmp.unlink()
    path.write_bytes(data if cut is None else data[:cut])


def _truncated_run_file(path: Path) -> None:
    """A run-record file of another producer (a sweep), named as the node names its own, cut short."""
    import uavcore
    from uavcore.records import RecordWriter, RunRecord

    prob = uavcore.Problem(uavcore.load_instance(0), 4)
    run = RunRecord.from_result(prob, uavcore.minimize(prob, "RS", budget=100, seed=1), source="sweep")
    src = path.parent.parent / "src"
    with RecordWriter(src, metadata={"producer": "uavcore.bench.sweep"}) as w:
        w.write_run(run)
        size = os.path.getsize(w.path)
        w.write_run(run)
    path.write_bytes(Path(w.path).read_bytes()[: size + 50])
    old = os.path.getmtime(path) - 60  # older than the live-writer guard: a repair candidate if it were the node's
    os.utime(path, (old, old))


def _own_runs(folder: Path) -> int:
    """``/uavcore/run`` messages of the node's own files, read by the ``mcap`` reader."""
    from mcap.reader import make_reader

    from uav_planner.ros.recording import is_own_file

    n = 0
    for f in sorted(folder.glob("*.mcap")):
        if is_own_file(f):
            with open(f, "rb") as fh:
                n += sum(1 for _ in make_reader(fh).iter_messages(topics=["/uavcore/run"]))
    return n


def _records_beside(tmp_path: Path, prepare) -> None:  # noqa: ANN001
    """Start on a folder ``prepare`` fills with foreign files: the node plans, records beside them
    into a file of its own, names them once in the log, and leaves every one byte-identical."""
    bag = tmp_path / "bag"
    bag.mkdir()
    prepare(bag)
    before = folder_bytes(bag)
    node = start_node(tmp_path, *QUICK, "-p", "record:=true", "-p", f"record_dir:={bag}")
    try:
        v = serves(node)
        assert v["recording"].startswith(str(bag / "bag_")), v  # its own new file
        serves(node)
    finally:
        assert close_node(node) == 0
    after = folder_bytes(bag)
    for name, data in before.items():
        assert after.get(name) == data, f"{name} was changed, moved or deleted"
    assert _own_runs(bag) == 4  # two goals and two get_plan calls
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:  # the index lists only the node's complete file: rosbags reads the folder
        assert sum(1 for c, _, _ in reader.messages() if c.topic == "/uavcore/run") == 4
    log = node.log.read_text()
    assert "Traceback" not in log and "recording off" not in log, log
    assert log.count("left alone") == 1, log
    for name in before:
        assert name in log


def test_a_text_file_named_mcap_is_left_alone(tmp_path: Path) -> None:
    _records_beside(tmp_path, lambda bag: (bag / "notes.mcap").write_text("shopping list\n"))


def test_zeros_named_mcap_are_left_alone(tmp_path: Path) -> None:
    _records_beside(tmp_path, lambda bag: (bag / "zeros.mcap").write_bytes(bytes(4096)))


def test_an_empty_mcap_file_is_never_deleted(tmp_path: Path) -> None:
    _records_beside(tmp_path, lambda bag: (bag / "empty.mcap").write_bytes(b""))


def test_foreign_complete_and_truncated_mcaps_are_left_alone(tmp_path: Path) -> None:
    def prepare(bag: Path) -> None:
        _foreign_mcap(bag / "theirs.mcap")
        _foreign_mcap(bag / "theirs_cut.mcap", cut=300)
        _truncated_run_file(bag / "bag_0.mcap")  # the node's naming, another producer's file: not the node's

    _records_beside(tmp_path, prepare)
