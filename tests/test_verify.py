"""``uav-bench verify``: recorded sweep runs re-run with this code, compared bit for bit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from uavcore.bench.sweep import SweepSpec, run_sweep
from uavcore.bench.verify import plan_checks, verify_records
from uavcore.cli import main
from uavcore.optim import OPTIMIZERS
from uavcore.records import RecordWriter, read_runs

SPEC = {"instances": (0, 1), "dims": (2,), "base_budgets": (10,), "seeds": 1}


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("verify") / "sweep"
    run_sweep(SweepSpec(optimizers=("RS", "DE"), **SPEC), out, backend="serial", progress=False)
    # an option variant: its non-default options must be passed to the re-run
    run_sweep(SweepSpec(optimizers=("DE",), optimizer_options={"DE": {"pop_size": 8}}, **SPEC), out,
              backend="serial", progress=False)
    return out


def _tampered(src: Path, dest: Path, **changes: object) -> Path:
    runs = [r for r in read_runs(src) if r.optimizer == "DE" and not r.options.get("pop_size") == 8]
    with RecordWriter(dest) as w:
        w.write_run(dataclasses.replace(runs[0], **changes))
    return dest


def test_every_recorded_run_reproduces(folder: Path) -> None:
    rep = verify_records(folder, workers=1, progress=False)  # re-run in a worker process, as the sweep runs
    assert len(rep.checks) == 6 and rep.ok and not rep.skipped
    assert rep.by_method() == {"DE": {"same": 2}, "DE[pop_size=8]": {"same": 2}, "RS": {"same": 2}}
    assert all(c.what == [] and c.rel_diff == 0.0 for c in rep.checks)


def test_a_record_that_does_not_reproduce_is_named_with_its_fields(folder: Path, tmp_path: Path) -> None:
    bad = _tampered(folder, tmp_path / "bad", f=1.0, nfev=3)
    rep = verify_records(bad, backend="serial", progress=False)
    assert not rep.ok and [c.outcome for c in rep.checks] == ["differs"]
    assert rep.failures[0].what == ["f", "nfev"]
    assert "| differs |" in rep.to_markdown()
    hist = _tampered(folder, tmp_path / "hist", history=np.array([[1.0, 2.0]]))
    assert verify_records(hist, backend="serial", progress=False).failures[0].what == ["history"]


def test_older_revisions_are_reported_apart(folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bad = _tampered(folder, tmp_path / "bad", f=1.0)
    info = OPTIMIZERS["DE"]
    monkeypatch.setitem(OPTIMIZERS._items, "DE", dataclasses.replace(info, revision=info.revision + 1))
    rep = verify_records([folder, bad], optimizers=["DE"], backend="serial", progress=False)
    label = f"DE@rev{info.revision}"
    assert rep.by_method() == {label: {"same (other revision)": 2, "changed by a revision": 1},
                               f"DE[pop_size=8]@rev{info.revision}": {"same (other revision)": 2}}
    assert rep.ok  # expected differences of older code are not failures


def test_selection_and_what_cannot_be_rerun(folder: Path) -> None:
    runs = read_runs(folder)
    todo, skipped = plan_checks(runs, optimizers=["rs"], instances=[1])
    assert [r.run_id for r, _ in todo] == ["RS|uav56-v1/01|DV2|B10|r0"] and not skipped
    assert len(plan_checks(runs, sample=3, seed=5)[0]) == 3
    assert [r.run_id for r, _ in plan_checks(runs, sample=3, seed=5)[0]] == \
        [r.run_id for r, _ in plan_checks(runs, sample=3, seed=5)[0]]
    node = dataclasses.replace(runs[0], source="node")
    capped = dataclasses.replace(runs[0], time_limit=1.0)
    failed = dataclasses.replace(runs[0], status="failed")
    reseeded = dataclasses.replace(runs[0], seed=12345)
    todo, skipped = plan_checks([node, capped, failed, reseeded])
    assert not todo and sorted(skipped) == sorted([
        "node record(s) (not sweep runs)", "time-limited run(s) (a wall-time cap is not reproducible)",
        "failed run(s)", "record(s) whose seed is not the sweep's seed of their key"])


def test_cli_exit_codes_and_csv(folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["verify", str(folder), "-a", "RS", "--serial", "--no-progress", "-o", str(tmp_path / "v.csv")]) == 0
    out = capsys.readouterr().out
    assert "2 run(s) re-run, 0 of the current code differ (all reproduce)" in out
    assert (tmp_path / "v.csv").read_text().count("\n") == 3
    bad = _tampered(folder, tmp_path / "bad", f=1.0)
    assert main(["verify", str(bad), "--serial", "--no-progress"]) == 1
    assert "1 of the current code differ" in capsys.readouterr().out
    assert main(["verify", str(folder), "-n", "7", "--serial", "--no-progress"]) == 1  # nothing selected
    assert "no re-runnable sweep record" in capsys.readouterr().out
    assert main(["verify", str(folder), "-a", "NOPE"]) == 2


def test_csv_rows_are_on_disk_as_checks_come(folder: Path, tmp_path: Path) -> None:
    from uavcore.bench.verify import CheckCSV

    p = tmp_path / "v.csv"
    seen: list[int] = []
    with CheckCSV(p) as out:
        def on_check(c: object) -> None:
            out(c)  # type: ignore[arg-type]
            seen.append(p.read_text().count("\n"))  # what a killed verify would leave
        verify_records(folder, optimizers=["RS"], backend="serial", progress=False, on_check=on_check)
    assert seen == [2, 3]


def test_resume_continues_the_csv(folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv_path = tmp_path / "v.csv"
    assert main(["verify", str(folder), "-a", "RS", "--serial", "--no-progress", "-o", str(csv_path)]) == 0
    first = csv_path.read_text()
    with csv_path.open("a") as fh:
        fh.write("DE|uav56-v1/00|DV2|B10|r0,DE,same,,1")  # a row cut short by a kill
    capsys.readouterr()
    assert main(["verify", str(folder), "--serial", "--no-progress", "-o", str(csv_path), "--resume"]) == 0
    out = capsys.readouterr().out
    assert "2 checked before (in the CSV)" in out and "6 run(s) re-run" in out
    text = csv_path.read_text()
    assert text.startswith(first) and text.count("\n") == 7 and "B10|r0,DE,same,,1\n" not in text
    # a difference found before keeps the exit code at 1 when resumed
    bad = text.replace(",RS,same,", ",RS,differs,", 1)
    csv_path.write_text(bad)
    assert main(["verify", str(folder), "--serial", "--no-progress", "-o", str(csv_path), "--resume"]) == 1
    assert main(["verify", str(folder), "--resume"]) == 2  # needs --out


def test_verify_on_dask(folder: Path, tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    import os
    import subprocess
    import sys

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = subprocess.run([sys.executable, "-m", "uavcore.cli", "verify", str(folder), "-a", "DE", "--dask", "-j", "2",
                          "--no-progress"], capture_output=True, text=True, timeout=240, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "4 run(s) re-run, 0 of the current code differ" in out.stdout
