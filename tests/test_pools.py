"""Local pools: spawned workers that stop when their parent is killed (Linux)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uavcore.pools import process_pool

PARENT = """
import sys, time
from uavcore.pools import process_pool
ex = process_pool(2)
futs = [ex.submit(time.sleep, 120) for _ in range(2)]
while len(ex._processes) < 2:
    time.sleep(0.05)
time.sleep(1.0)  # the workers are running their tasks
print(" ".join(str(p) for p in ex._processes), flush=True)
time.sleep(120)
"""


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for its reaper counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def _mark(name: str, value: str) -> None:
    os.environ[name] = value


def _env(name: str) -> str | None:
    return os.environ.get(name)


def test_the_pool_runs_tasks_and_its_initializer() -> None:
    with process_pool(2, initializer=_mark, initargs=("UAVCORE_POOL_TEST", "set")) as ex:
        assert list(ex.map(abs, [-1, -2, 3])) == [1, 2, 3]
        assert ex.submit(_env, "UAVCORE_POOL_TEST").result() == "set"
        assert ex.submit(os.getpid).result() != os.getpid()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's")
def test_workers_stop_when_their_parent_is_killed() -> None:
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline() if proc.stdout else ""
        workers = [int(p) for p in line.split()]
        assert len(workers) == 2 and all(_alive(p) for p in workers), line
    finally:
        proc.send_signal(signal.SIGKILL)  # no handler, no cleanup: only the kernel can stop the workers
        proc.wait(timeout=30)
    deadline = time.monotonic() + 20.0
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = [p for p in workers if _alive(p)]
    for p in left:  # do not leave them behind if the check fails
        os.kill(p, signal.SIGKILL)
    assert not left, f"workers {left} outlived their killed parent"
