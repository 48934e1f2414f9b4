"""What a newcomer hit first: sweeps writing outside their folder, ``eval`` on ``solve``'s JSON,
``score`` of corrupt files, and the usage an unknown flag prints."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uavcore.cli import main
from uavcore.records import BagWriter, RecordWriter

TINY_SWEEP = ["sweep", "-a", "RS", "-i", "0", "-n", "1", "-B", "1", "--serial", "--no-progress"]


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_sweep_writes_only_inside_its_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "metadata.yaml").write_text("my: own metadata\n")  # the decoys next to the target
    (tmp_path / "notes.txt").write_text("keep me\n")
    before = _tree(tmp_path)
    assert main([*TINY_SWEEP, "-o", "results.mcap"]) == 2  # a file name: refused, nothing written
    err = capsys.readouterr().err
    assert "names a record file" in err and "-o 'results'" in err
    assert _tree(tmp_path) == before
    assert main([*TINY_SWEEP, "-o", "."]) == 2  # the folder holds a metadata.yaml of the user's own
    assert "metadata.yaml is not a rosbag2 index" in capsys.readouterr().err
    assert _tree(tmp_path) == before
    (tmp_path / "afile").write_text("x")
    assert main([*TINY_SWEEP, "-o", "afile"]) == 2
    assert "is not a folder" in capsys.readouterr().err
    before = _tree(tmp_path)
    assert main([*TINY_SWEEP, "-o", "results"]) == 0
    after = _tree(tmp_path)
    assert {k: v for k, v in after.items() if not k.startswith("results/")} == before
    assert sorted(k for k in after if k.startswith("results/")) == ["results/metadata.yaml", "results/results_0.mcap"]


def test_record_writers_never_replace_a_foreign_metadata_yaml(tmp_path: Path) -> None:
    (tmp_path / "metadata.yaml").write_text("my: own metadata\n")
    with pytest.raises(FileExistsError, match="not a rosbag2 index"):
        RecordWriter(tmp_path / "runs.mcap")
    with pytest.raises(FileExistsError, match="not a rosbag2 index"):
        BagWriter(tmp_path / "b.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metadata.yaml"]
    assert (tmp_path / "metadata.yaml").read_text() == "my: own metadata\n"


def test_eval_takes_the_json_solve_writes(tmp_path: Path, capsys) -> None:
    js = tmp_path / "r.json"
    assert main(["solve", "0", "-a", "RS", "-n", "2", "-B", "2", "--seed", "1", "-o", str(tmp_path / "p.png"),
                 "--json", str(js)]) == 0
    best = json.loads(js.read_text())
    capsys.readouterr()
    assert main(["eval", "0", "-n", "2", "--x", str(js)]) == 0
    assert f"cost {best['f']:.6f}" in capsys.readouterr().out
    (tmp_path / "list.json").write_text(json.dumps(best["x"]))
    assert main(["eval", "0", "-n", "2", "--x", str(tmp_path / "list.json")]) == 0
    assert f"cost {best['f']:.6f}" in capsys.readouterr().out
    for name, text, what in [("nox.json", '{"f": 1}', "without 'x'"), ("cut.json", "[1, 2", "JSONDecodeError"),
                             ("words.json", '["a", "b"]', "cannot read a decision vector"),
                             ("nested.json", '{"x": {"a": 1}}', "cannot read a decision vector"),
                             ("nan.txt", "1 nan 2", "not finite"), ("empty.txt", "", "holds no values")]:
        (tmp_path / name).write_text(text)
        assert main(["eval", "0", "-n", "2", "--x", str(tmp_path / name)]) == 2, name
        err = capsys.readouterr().err
        assert name in err and what in err and "Traceback" not in err, err


def test_score_of_corrupt_files_names_them_and_writes_nothing(tmp_path: Path, capsys) -> None:
    assert main([*TINY_SWEEP, "-o", str(tmp_path / "good")]) == 0
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "bad_0.mcap").write_bytes((tmp_path / "good" / "good_0.mcap").read_bytes()[:300])  # cut inside a chunk
    capsys.readouterr()
    assert main(["score", str(bad), "-o", str(tmp_path / "rep"), "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "no run record could be read" in err and "bad_0.mcap" in err
    assert not (tmp_path / "rep").exists()


@pytest.mark.parametrize("argv", [["eval", "0", "-n", "2", "--x", "x.json", "--bogus"],
                                  ["sweep", "-a", "RS", "-o", "o", "--nope", "1"]])
def test_an_unknown_flag_prints_the_sub_commands_usage(argv: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: uav-bench {argv[0]} ")
    assert f"uav-bench {argv[0]}: error: unrecognized arguments: {argv[-1] if argv[0] == 'eval' else '--nope 1'}" in err
