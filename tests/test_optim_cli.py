"""``uav-bench solve`` and ``uav-bench overhead`` (small runs)."""

from __future__ import annotations

import json

from uavcore.cli import main


def test_solve_prints_result_and_writes_png_and_json(tmp_path, capsys) -> None:
    png, js = tmp_path / "p.png", tmp_path / "r.json"
    rc = main(["solve", "3", "-n", "5", "-a", "PSO", "-B", "40", "-s", "2", "-O", "pop_size=30",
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
