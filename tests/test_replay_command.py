"""``uav-bench replay`` lives in ``uav_planner/ros/replay.py`` and joins ``uav-bench`` as a plug-in
(entry-point group ``uav_bench.commands``): uavcore's CLI never imports ``uav_planner``, and says
clearly why the command is missing when the plug-in is not installed or cannot be loaded. The
live replay against a node: ``tests/test_reports_replay.py``."""

from __future__ import annotations

import ast
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

import uavcore.cli as cli

REPO = Path(__file__).resolve().parent.parent


def test_replay_is_the_plug_in_of_uav_planner() -> None:
    (ep,) = [ep for ep in cli.entry_points(group=cli.PLUGIN_GROUP) if ep.name == "replay"]
    assert ep.value == "uav_planner.ros.replay:register"
    args = cli.build_parser().parse_args(["replay", "some.bag", "--dry-run"])
    assert args.func.__module__ == "uav_planner.ros.replay" and args.dry_run


def test_without_the_plug_in_replay_says_where_it_comes_from(monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setattr(cli, "entry_points", lambda group: [])
    assert cli.main(["replay", "some.bag", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "uav-bench replay: error: unavailable" in err and "uav_planner" in err and "make setup" in err


def test_a_broken_plug_in_is_reported_and_the_other_commands_work(monkeypatch: pytest.MonkeyPatch,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    broken = EntryPoint(name="replay", value="uav_planner.no_such_module:register", group=cli.PLUGIN_GROUP)
    monkeypatch.setattr(cli, "entry_points", lambda group: [broken])
    assert cli.main(["replay", "x"]) == 2
    assert "uav_planner.no_such_module:register could not be loaded" in capsys.readouterr().err
    assert cli.main(["optimizers"]) == 0


def test_uavcore_cli_imports_no_uav_planner_and_no_ros() -> None:
    bad = []
    for path in sorted((REPO / "uavcore" / "cli").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad += [f"{path.name}: {n}" for n in names if n.split(".")[0] in ("uav_planner", "rclpy")]
    assert bad == []
    assert not (REPO / "uavcore" / "cli" / "cmd_replay.py").exists()
