"""Smoke test of the batch-cost benchmark (tiny sizes; not a timed test)."""

from __future__ import annotations

import pytest

from uavcore.bench.cost import bench_cost, format_cost
from uavcore.cli import main


def test_bench_cost_tiny() -> None:
    res = bench_cost(instance=0, waypoints=3, batch=8, reference_batch=2, threads=[1], min_time=0.01, repeats=1)
    for key in ("kernel_serial", "kernel_serial_cpu", "reference", "naive_matlab", "naive_scalar"):
        assert res[key] > 0, key
    assert set(res["kernel_parallel"]) == {1} and res["scaling"][1] == pytest.approx(1.0)
    for key in ("parallel", "reference", "naive_matlab", "naive_scalar"):
        assert res[f"max_rel_diff_{key}"] <= 1e-9, key
    text = format_cost(res)
    assert "kernel, serial" in text and "plain-Python reference" in text and "target" in text


def test_bench_rejects_bad_sizes() -> None:
    with pytest.raises(ValueError, match="batch"):
        bench_cost(batch=0)
    with pytest.raises(ValueError, match="thread counts"):
        bench_cost(threads=[0], batch=4)


def test_bench_command_quick(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    out = tmp_path / "b.json"
    rc = main(["bench", "--quick", "--batch", "16", "--threads", "1", "--skip-naive", "--skip-terrain",
               "--skip-overhead", "--json", str(out), "--waypoints", "2"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "kernel, serial (1 thread)" in text and "straightforward" not in text  # --skip-naive
    assert out.exists() and '"kernel_serial"' in out.read_text()
