"""A record folder the node cannot use turns recording off, and planning goes on (real DDS, the
node in a subprocess): an empty ``record_dir``, the node's file deleted while it records, a
folder it cannot write to. The reason is logged once and said once on ``~/cost``
(``RECORDING_OFF``, and in the ``recording`` value of every answer); the next goal is planned
and published and ``get_plan`` answers with a path.

Tests run as root, where ``chmod`` does not stop writes: the unwritable folder is made
immutable (``chattr +i``, which stops root too); where that is not possible, the folder is a
path below a regular file (no folder can be created there), the same fault for the node.
"""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from _record_folders import GOAL, QUICK, folder_bytes, serves
from _rosnode import RunningNode, close_node, start_node, wait_status

pytestmark = pytest.mark.ros


def _empty_record_dir_said_once(node: RunningNode) -> None:
    """An empty record_dir: INVALID_CONFIG naming it, and the node plans with recording off."""
    v = wait_status(node, lambda v: v.get("status") == "INVALID_CONFIG")
    assert v is not None and "record_dir is empty" in v["error_msg"], v
    g = serves(node)
    assert g["recording"].startswith("off: record_dir is empty"), g


def test_an_empty_record_dir_is_one_line_and_recording_off(tmp_path: Path) -> None:
    node = start_node(tmp_path, *QUICK, "-p", "record:=true", "-p", "record_dir:=")
    try:
        _empty_record_dir_said_once(node)
    finally:
        assert close_node(node) == 0
    log = node.log.read_text()
    assert log.count("record_dir is empty") == 1 and "Traceback" not in log, log


def test_the_file_deleted_during_a_run_turns_recording_off(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    node = start_node(tmp_path, *QUICK, "-p", "record:=true", "-p", f"record_dir:={bag}")
    try:
        first = serves(node)
        mine = Path(first["recording"])
        assert mine.is_file()
        mine.unlink()  # someone deletes the file the node writes
        n = len(node.client.costs)
        _, v = node.client.send_goal(*GOAL)
        assert v["status"] == "OK" and "vanished" in v["recording"], v
        off = wait_status(node, lambda v: v.get("status") == "RECORDING_OFF")
        assert off is not None and "vanished" in off["error_msg"], off
        assert sum(1 for m in node.client.costs[n:] if "RECORDING_OFF" in str(m)) == 1
        g = serves(node)  # and on: planned, answered, recording still off, said once
        assert g["recording"].startswith("off: "), g
    finally:
        assert close_node(node) == 0
    log = node.log.read_text()
    assert log.count("recording off") == 1 and "Traceback" not in log, log


@pytest.fixture
def unwritable(tmp_path: Path) -> Iterator[tuple[Path, str]]:
    """A folder holding a user's file that the node cannot write to, even as root; and how it was made."""
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "notes.mcap").write_text("a user's file\n")
    made = subprocess.run(["chattr", "+i", str(bag)], capture_output=True, check=False).returncode == 0
    if made:
        try:
            (bag / "probe").write_text("x")
        except PermissionError:
            pass
        else:  # the attribute does not stop writes here
            (bag / "probe").unlink()
            subprocess.run(["chattr", "-i", str(bag)], check=False)
            made = False
    if made:
        try:
            yield bag, "immutable"
        finally:
            subprocess.run(["chattr", "-i", str(bag)], check=False)
    else:
        (tmp_path / "file").write_text("a regular file\n")
        yield tmp_path / "file" / "bag", "below a regular file"


def test_a_folder_it_cannot_write_to_turns_recording_off(tmp_path: Path, unwritable: tuple[Path, str]) -> None:
    bag, how = unwritable
    before = folder_bytes(bag) if bag.is_dir() else {}
    node = start_node(tmp_path, *QUICK, "-p", "record:=true", "-p", f"record_dir:={bag}")
    try:
        off = wait_status(node, lambda v: v.get("status") == "RECORDING_OFF")
        assert off is not None and f"cannot record in {bag}" in off["error_msg"], (how, off)
        g = serves(node)
        assert g["recording"].startswith(f"off: cannot record in {bag}"), g
        serves(node)
    finally:
        assert close_node(node) == 0
    if before:
        assert folder_bytes(bag) == before
    log = node.log.read_text()
    assert log.count("recording off") == 1 and "Traceback" not in log, log


def test_the_managed_node_treats_an_empty_record_dir_the_same(tmp_path: Path) -> None:
    import sys

    from _launch import launch
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    node = launch([sys.executable, "-m", "uav_planner.ros.lifecycle_node"], tmp_path, *QUICK,
                  "-p", "record:=true", "-p", "record_dir:=", name="managed")
    try:
        cli = node.client.node.create_client(ChangeState, f"{node.namespace}/uav_planner/change_state")
        assert cli.wait_for_service(timeout_sec=60.0), node.log.read_text()
        for tid in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
            fut = cli.call_async(ChangeState.Request(transition=Transition(id=tid)))
            assert node.client.wait_for(fut.done, 120.0) and fut.result().success, node.log.read_text()
        _empty_record_dir_said_once(node)
    finally:
        assert close_node(node) == 0
    log = node.log.read_text()
    assert log.count("record_dir is empty") == 1 and "Traceback" not in log, log
