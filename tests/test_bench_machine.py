"""The benchmarks say when they start on a busy machine (their ratios are not a quiet machine's)."""

from __future__ import annotations

import pytest

from uavcore.bench import machine


def test_busy_note_from_the_load_and_the_cores() -> None:
    assert machine.busy_note(load=1.9, cores=2) is None
    note = machine.busy_note(load=2.6, cores=2)
    assert note is not None and "load average is 2.60 on 2 usable core(s)" in note
    assert machine.busy_note(load=0.0, cores=1) is None
    assert machine.usable_cores() >= 1


def test_no_load_average_means_no_note(monkeypatch: pytest.MonkeyPatch) -> None:
    def unavailable() -> tuple[float, float, float]:
        raise OSError("no load average here")

    monkeypatch.setattr(machine.os, "getloadavg", unavailable)
    assert machine.load_average() is None and machine.busy_note() is None


def test_overhead_prints_the_note_on_stderr(monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from uavcore.cli import main

    monkeypatch.setattr(machine.os, "getloadavg", lambda: (64.0, 64.0, 64.0))
    assert main(["overhead", "-a", "RS", "-n", "2", "-B", "20", "--serial", "--json"]) == 0
    out, err = capsys.readouterr()
    assert "load average is 64.00" in err and "load average" not in out
    rows = json.loads(out[out.index("["):])  # the table, then the JSON rows: the note stays out of both
    assert rows[0]["name"] == "RS"
