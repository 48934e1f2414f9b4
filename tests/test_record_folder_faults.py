"""The record folder's rules without ROS: only a :class:`~uavcore.records.RecordWriter`'s own
truncated files are repaired; foreign files (text, zeros, empty, another program's MCAP, complete
or truncated) are never touched, and the bag index lists only complete ROS 2 MCAP files."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml

import uavcore
from uavcore.records import RecordWriter, RunRecord, read_runs, seal_truncated, write_metadata_yaml
from uavcore.records.io import record_file_metadata


@pytest.fixture(scope="module")
def run() -> RunRecord:
    prob = uavcore.Problem(uavcore.load_instance(0), 5)
    return RunRecord.from_result(prob, uavcore.minimize(prob, "RS", budget=200, seed=1), source="node")


def _truncated(folder: Path, name: str, run: RunRecord, producer: str | None) -> Path:
    """A record file with 2 complete runs and a cut third, named ``name`` in ``folder``."""
    tmp = folder.parent / f"_src_{name}"
    with RecordWriter(tmp, metadata={"producer": producer} if producer else {}) as w:
        for _ in range(2):
            w.write_run(run)
        size = os.path.getsize(w.path)  # each run is flushed as its own chunk
        w.write_run(run)
    cut = folder / name
    cut.write_bytes(Path(w.path).read_bytes()[: size + 40])  # the third run cut short
    assert len(read_runs(cut)) == 2
    old = os.path.getmtime(cut) - 10
    os.utime(cut, (old, old))
    return cut


def _foreign_mcap(path: Path) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="someone else")
        sid = w.register_schema("x", "jsonschema", b"{}")
        cid = w.register_channel("/theirs", "json", sid)
        w.add_message(cid, log_time=1, data=b"{}", publish_time=1)
        w.finish()


def test_only_own_truncated_files_are_repaired_and_foreign_ones_are_untouched(tmp_path: Path,
                                                                            run: RunRecord) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "notes.mcap").write_text("my notes\n")
    (bag / "zeros.mcap").write_bytes(bytes(4096))
    (bag / "empty.mcap").write_bytes(b"")
    (bag / "bag_5.mcap").write_bytes(b"")  # the node's naming, but not its file
    _foreign_mcap(bag / "theirs.mcap")
    _foreign_mcap(tmp_path / "full.mcap")
    (bag / "theirs_cut.mcap").write_bytes((tmp_path / "full.mcap").read_bytes()[:60])
    _truncated(bag, "bag_7.mcap", run, producer="uavcore.bench.sweep")  # another producer's, same name scheme
    _truncated(bag, "sweep_0.mcap", run, producer="uav_planner")  # the producer's, another folder's name
    (bag / "bag_8.mcap").symlink_to(_truncated(tmp_path, "bag_1.mcap", run, producer="uav_planner"))
    mine = _truncated(bag, "bag_2.mcap", run, producer="uav_planner")
    before = {p.name: p.read_bytes() for p in bag.iterdir() if not p.is_symlink()}

    (res,) = seal_truncated(bag, producer="uav_planner")
    assert res[0] == mine and res[2] == 2 and res[1] is not None and res[1].name == "bag_9.mcap"
    assert not mine.exists()
    assert record_file_metadata(res[1])["producer"] == "uav_planner"  # the copy is the node's too
    assert record_file_metadata(res[1])["recovered_from"] == "bag_2.mcap"
    after = {p.name: p.read_bytes() for p in bag.iterdir() if not p.is_symlink()}
    for name, data in before.items():
        if name != "bag_2.mcap":
            assert after[name] == data, name
    assert (bag / "bag_8.mcap").is_symlink()
    # the index lists complete ROS 2 MCAP files only: rosbags opens the folder despite the rest
    listed = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["relative_file_paths"]
    assert listed == ["bag_9.mcap"]
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        assert sum(1 for c, _, _ in reader.messages() if c.topic == "/uavcore/run") == 2


def test_without_a_producer_every_run_file_of_the_folder_scheme_is_repaired(tmp_path: Path, run: RunRecord) -> None:
    d = tmp_path / "out"
    d.mkdir()
    (d / "notes.mcap").write_text("text\n")
    (d / "out_3.mcap").write_bytes(bytes(100))
    cut = _truncated(d, "out_0.mcap", run, producer="uavcore.bench.sweep")
    (res,) = seal_truncated(d, min_age=0.0)
    assert res[0] == cut and res[2] == 2
    assert (d / "notes.mcap").read_text() == "text\n" and (d / "out_3.mcap").read_bytes() == bytes(100)


def test_index_survives_a_file_that_vanishes(tmp_path: Path, run: RunRecord) -> None:
    d = tmp_path / "b"
    with RecordWriter(d) as w:
        w.write_run(run)
    (d / "ghost.mcap").symlink_to(tmp_path / "nowhere.mcap")  # listed by glob, cannot be opened
    write_metadata_yaml(d)
    listed = yaml.safe_load((d / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["relative_file_paths"]
    assert listed == [Path(w.path).name]
