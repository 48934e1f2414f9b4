"""Every command and snippet of README.md and docs/*.md that a user would copy runs as written.

The convention (README.md, *Running the commands of the docs*):

* a fenced block whose info string is ``bash``, ``sh`` or ``shell`` is commands, one whose info
  string is ``python`` a Python snippet: both are run, each block as a whole (a bash script with
  ``set -e -o pipefail``; a Python file);
* a fence without an info string (or ``text``, ``yaml``, ...) is a layout, an output or a
  usage line, never run;
* ``<!-- long -->`` (or ``<!-- long: why -->``) on the line right before the opening fence marks
  a block not run here: ROS nodes that run until Ctrl-C, installs, multi-hour sweeps, GPU-only
  commands, anything over about 20 s.

Each block runs from the root of a temporary copy of the repository (the project environment
linked in as ``.venv``; two blocks at a time, ``UAV_DOCS_JOBS``), with that environment's ``bin``
first on ``PATH``,
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` from ``UAV_TEST_DOMAINS``,
so nothing it writes lands in the repository. A block that is not marked long and takes more
than :data:`SHORT_S` fails too: mark it, or make it smaller.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL = ("bash", "sh", "shell")
LONG = re.compile(r"^\s*<!--\s*long\b.*-->\s*$")
FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})\s*([\w+-]*)")
SHORT_S = 60.0
"""Seconds a block not marked long may take on a quiet 2-core machine (stretched by the load)."""


@dataclass(frozen=True)
class Block:
    """One fenced block: where it is, its kind (``bash`` or ``python``), its text, whether marked long."""

    page: Path
    line: int
    kind: str
    text: str
    long: bool

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    """The runnable fenced blocks of ``page`` (shell and Python), each with its long marker."""
    lines = page.read_text().splitlines()
    out: list[Block] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, info = m.group(1), m.group(2), m.group(3).lower()
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        body = "\n".join(ln[len(indent):] if ln.startswith(indent) else ln for ln in lines[i + 1:j])
        kind = "bash" if info in SHELL else ("python" if info == "python" else "")
        if kind:
            out.append(Block(page, i + 1, kind, body + "\n", i > 0 and bool(LONG.match(lines[i - 1]))))
        i = j + 1
    return out


ALL = [b for p in PAGES for b in blocks(p)]
RUN = [b for b in ALL if not b.long]


def test_the_long_marker_is_only_used_before_a_block() -> None:
    """A ``<!-- long -->`` that is not right before a shell or Python fence marks nothing: an error
    (e.g. a blank line between it and the fence)."""
    stray = []
    for page in PAGES:
        lines = page.read_text().splitlines()
        marked = {b.line - 2 for b in blocks(page) if b.long}  # 0-based index of the marker line
        stray += [f"{page.relative_to(ROOT)}:{k + 1}" for k, ln in enumerate(lines)
                  if LONG.match(ln) and k not in marked]
    assert not stray, f"long markers not right before a bash/python fence: {stray}"


def test_there_are_commands_to_run() -> None:
    assert len(RUN) >= 10 and {b.kind for b in RUN} == {"bash", "python"}


def _domain() -> str:
    lo, _, hi = os.environ.get("UAV_TEST_DOMAINS", "1-100").partition("-")
    return str(int(lo) + (os.getpid() + 7) % (int(hi) - int(lo) + 1))


@pytest.fixture(scope="module")
def copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The repository as a fresh clone has it (no outputs, no caches), with the environment linked in."""
    dest = tmp_path_factory.mktemp("docs") / "repo"
    shutil.copytree(ROOT, dest, symlinks=True, ignore=shutil.ignore_patterns(
        ".git", ".venv*", "out", "__pycache__", ".pytest_cache", ".ruff_cache", "*.egg-info", "build", "dist"))
    (dest / ".venv").symlink_to(Path(sys.prefix))
    return dest


@dataclass(frozen=True)
class Ran:
    """How a block ran: exit status, output, seconds."""

    returncode: int
    stdout: str
    stderr: str
    seconds: float


def _run(block: Block, copy: Path, scratch: Path) -> Ran:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": _domain(), "MPLBACKEND": "Agg",
           "PYTHONDONTWRITEBYTECODE": "1"}
    if block.kind == "bash":
        argv = ["bash", "-e", "-o", "pipefail", "-c", block.text]
    else:
        script = scratch / f"{block.id.replace('/', '_').replace(':', '_')}.py"
        script.write_text(block.text)
        argv = [sys.executable, str(script)]
    t = time.perf_counter()
    try:
        proc = subprocess.run(argv, cwd=copy, env=env, capture_output=True, text=True, timeout=4 * SHORT_S,
                              check=False)
    except subprocess.TimeoutExpired as exc:
        return Ran(-9, str(exc.stdout or ""), f"timed out after {4 * SHORT_S:.0f} s", time.perf_counter() - t)
    return Ran(proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - t)


@pytest.fixture(scope="module")
def ran(copy: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Ran]:
    """Every block not marked long, run two at a time (``UAV_DOCS_JOBS``); the blocks write
    different files, as a user running them one after the other would."""
    scratch = tmp_path_factory.mktemp("snippets")
    with ThreadPoolExecutor(max_workers=max(1, int(os.environ.get("UAV_DOCS_JOBS", "2")))) as pool:
        futures = {b.id: pool.submit(_run, b, copy, scratch) for b in RUN}
        return {k: f.result() for k, f in futures.items()}


@pytest.mark.parametrize("block", RUN, ids=[b.id for b in RUN])
def test_doc_block_runs_as_written(block: Block, ran: dict[str, Ran]) -> None:
    r = ran[block.id]
    assert r.returncode == 0, (f"{block.id} failed (exit {r.returncode}):\n{block.text}\n"
                               f"--- stdout\n{r.stdout[-3000:]}\n--- stderr\n{r.stderr[-3000:]}")
    # the bound is a quiet machine's, stretched by the load average per core above 1 (as the node's
    # latency tests do): a busy machine must not fail a block that is short on a user's
    bound = SHORT_S * max(1.0, os.getloadavg()[0] / max(1, len(os.sched_getaffinity(0))))
    assert r.seconds < bound, (f"{block.id} took {r.seconds:.0f} s (bound {bound:.0f} s): "
                               "mark it <!-- long --> or make it smaller")
