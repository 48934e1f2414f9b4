"""``uav-bench solve`` and ``uav-bench overhead`` (small runs)."""

from __future__ import annotations

import json

import numpy as np

from uavcore.cli import main


def test_solve_prints_result_and_writes_png_and_json(tmp_path, capsys) -> None:
    png, js = tmp_path / "p.png", tmp_path / "r.json"
    rc = main(["solve", "3", "-n", "5", "-a", "PSO", "-B", "40", "--seed", "2", "-O", "pop_size=30",
               "-o", str(png), "--json", str(js)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "PSO on uav56-v1/03@DV5" in out and "nfev = 600/600" in out and "F1 length" in out
    assert png.stat().st_size > 10_000
    rec = json.loads(js.read_text())
    assert rec["nfev"] == 600 and rec["options"]["pop_size"] == 30 and rec["seed"] == 2


def test_solve_rejects_bad_input(capsys) -> None:
    assert main(["solve", "3", "-a", "NOPE"]) == 2
    err = capsys.readouterr().err
    assert "unknown optimizer" in err and "LSHADE" in err
    assert main(["solve", "3", "-a", "DE", "-O", "popsize=3"]) == 2
    assert "valid options: pop_size, F, CR" in capsys.readouterr().err
    assert main(["solve", "3", "-a", "DE", "-B", "0"]) == 2


def test_overhead_cli_small(capsys) -> None:
    rc = main(["overhead", "--optimizers", "DE,SPSO", "--waypoints", "2", "--budget-base", "50", "--repeats", "1"])
    out = capsys.readouterr().out
    assert rc == 0 and "DE" in out and "SPSO" in out and "ratio" in out


def test_solve_warm_starts_from_a_result_json_or_an_array(tmp_path, capsys) -> None:
    first = tmp_path / "first.json"
    assert main(["solve", "3", "-n", "4", "-a", "DE", "-B", "30", "--seed", "1", "-o", str(tmp_path / "a.png"),
                 "--json", str(first)]) == 0
    f_first = json.loads(first.read_text())["f"]
    second = tmp_path / "second.json"
    assert main(["solve", "3", "-n", "4", "-a", "DE", "-B", "30", "--seed", "2", "-o", str(tmp_path / "b.png"),
                 "--x0", str(first), "--json", str(second)]) == 0
    assert json.loads(second.read_text())["f"] <= f_first
    arr = tmp_path / "x0.npy"
    np.save(arr, np.asarray(json.loads(first.read_text())["x"])[None, :])
    assert main(["solve", "3", "-n", "4", "-a", "NM", "-B", "30", "-o", str(tmp_path / "c.png"), "--x0", str(arr)]) == 0
    capsys.readouterr()
    assert main(["solve", "3", "-n", "5", "-a", "DE", "-B", "30", "--x0", str(first)]) == 2  # wrong DV
    assert "15 values per point" in capsys.readouterr().err
    assert main(["solve", "3", "-n", "4", "--x0", str(tmp_path / "missing.json")]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text('{"f": 1}')
    assert main(["solve", "3", "-n", "4", "--x0", str(bad)]) == 2
    assert "no 'x'" in capsys.readouterr().err


def _subparsers(parser):
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def test_every_sub_command_uses_the_one_vocabulary() -> None:
    """Every flag of every sub-command (nested ones too) is in the shared vocabulary with its one short form;
    a short form means one thing everywhere; every sub-command's --help ends with an example."""
    import argparse

    from uavcore.cli import build_parser
    from uavcore.cli._common import FLAGS

    shorts = [s for s, _ in FLAGS.values() if s]
    assert len(shorts) == len(set(shorts) - {"-a"}) + shorts.count("-a") and shorts.count("-a") == 2  # -a: optimizer(s)
    seen_short: dict[str, set[str]] = {}
    top = dict(_subparsers(build_parser()))
    assert {"sweep", "score", "solve", "ioh", "ioh-export", "results", "instances"} <= set(top)
    todo = list(top.items())
    while todo:
        name, p = todo.pop()
        assert "example" in p.format_help(), f"'uav-bench {name} --help' has no example"
        todo += [(f"{name} {n}", q) for n, q in _subparsers(p)]
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction) or not a.option_strings:
                continue
            longs = [o for o in a.option_strings if o.startswith("--")]
            shorts_here = [o for o in a.option_strings if not o.startswith("--")]
            for lg in longs:
                assert lg in FLAGS, f"uav-bench {name}: {lg} is not in the CLI vocabulary (uavcore/cli/_common.py)"
            allowed = {FLAGS[lg][0] for lg in longs} - {None}
            for s in shorts_here:
                assert s in allowed, f"uav-bench {name}: {s} is not the vocabulary's short form of {longs}"
                seen_short.setdefault(s, set()).add(longs[0])
    assert seen_short["-o"] == {"--out"} and seen_short["-i"] == {"--instances"}
    assert seen_short["-B"] == {"--budget-base"} and seen_short["-O"] == {"--option"}
    assert seen_short["-n"] == {"--waypoints"} and seen_short["-r"] <= {"--repeats"}


def test_cli_errors_name_the_flag_and_the_problem(tmp_path, capsys) -> None:
    import pytest

    for argv, needle in ((["sweep", "-a", "DE", "-B", "-5", "-o", str(tmp_path / "s")], "--budget-base/-B"),
                         (["sweep", "-a", "DE", "-B", "0", "-o", str(tmp_path / "s")], "--budget-base/-B"),
                         (["sweep", "-a", "DE", "-i", "77", "-o", str(tmp_path / "s")], "--instances/-i"),
                         (["ioh", "-a", "RS", "-i", "99"], "--instances/-i")):
        with pytest.raises(SystemExit):
            main(argv)
        assert needle in capsys.readouterr().err
    assert main(["sweep", "-a", "DE", "-O", "DE.nonexistent=1", "-o", str(tmp_path / "s")]) == 2
    assert "--option: unknown option(s) nonexistent for DE" in capsys.readouterr().err
    assert main(["sweep", "-a", "NOPE", "-o", str(tmp_path / "s")]) == 2
    assert "--optimizers: unknown optimizer" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()  # nothing was run or written
    # the same instance selector everywhere: ids, ranges and 'all'
    from uavcore.cli._common import instance_selector

    assert instance_selector("uav56-v1/07,0-2") == (7, 0, 1, 2) and len(instance_selector("all")) == 56
    # records: a non-MCAP file and a folder without .mcap files get a clear error
    (tmp_path / "notes.mcap").write_text("hello, not a bag")
    (tmp_path / "empty").mkdir()
    assert main(["score", str(tmp_path / "notes.mcap"), "-o", str(tmp_path / "r")]) == 2
    assert "is not an MCAP record file" in capsys.readouterr().err
    assert main(["score", str(tmp_path / "empty"), "-o", str(tmp_path / "r")]) == 2
    assert "no .mcap record files under" in capsys.readouterr().err
    assert main(["ioh-export", str(tmp_path / "empty"), "-o", str(tmp_path / "r")]) == 2


def test_every_sub_command_declares_its_flags_through_the_vocabulary() -> None:
    """No sub-command calls ``add_argument`` itself: flags go through ``flag()`` (the vocabulary of
    uavcore/cli/_common.py) and positionals through ``positional()``; options through ``add_option``
    (the one KEY=VALUE parser, ``key_value``)."""
    import ast
    from pathlib import Path

    cli = Path(__file__).resolve().parents[1] / "uavcore" / "cli"
    files = sorted(cli.glob("cmd_*.py"))
    assert len(files) >= 15
    bad = []
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "add_argument":
                bad.append(f"{f.name}:{node.lineno}")
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in ("partition", "split") and node.args
                    and isinstance(node.args[0], ast.Constant) and node.args[0].value == "="):
                bad.append(f"{f.name}:{node.lineno}: parses KEY=VALUE itself")
    assert not bad, f"sub-commands bypassing the shared vocabulary: {bad}"


def test_one_key_value_parser_for_single_and_qualified_options() -> None:
    import argparse

    import pytest

    from uavcore.cli._common import key_value, options_by_optimizer, qualified_key_value

    assert key_value("pop_size=50") == ("pop_size", 50) and key_value("mode=sync") == ("mode", "sync")
    assert qualified_key_value("DE.pop_size=20") == ("DE", "pop_size", 20)
    assert options_by_optimizer([("DE", "F", 0.5), ("DE", "CR", 0.9), ("PSO", "w", 1)]) == {
        "DE": {"F": 0.5, "CR": 0.9}, "PSO": {"w": 1}}
    for bad in ("pop_size", "DE.pop_size", "pop_size=3", ".x=1"):
        with pytest.raises(argparse.ArgumentTypeError, match="OPT.KEY=VALUE"):
            qualified_key_value(bad)
