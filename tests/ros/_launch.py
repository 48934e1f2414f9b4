"""Helpers of the install and lifecycle tests: start a node from any command line (an
installed launcher, a module) in its own domain and namespace, with a client here."""

from __future__ import annotations

import os
import subprocess
import sys
import time
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

import pytest
from _rosnode import FAST, RunningNode, close_node, next_domain_id, unique_namespace, whole_path  # noqa: F401 - re-exported

from uav_planner.ros.client import PlannerClient, init_context

REPO = Path(__file__).resolve().parents[2]

GOAL = (800.0, 800.0)
"""A goal on the default instance that DE finds a feasible path to with ``FAST``."""


def launch(cmd: list[str], tmp: Path, *ros_args: str, env: Mapping[str, str] | None = None,
           name: str = "node") -> RunningNode:
    """Start ``cmd --ros-args -r __ns:=<unique> <ros_args>`` in a fresh domain; a client for it.

    ``env`` replaces the environment (``ROS_DOMAIN_ID`` and loopback discovery are added).
    The caller waits for readiness (a managed node is not ready before it is configured).
    """
    dom = next_domain_id()
    ns = unique_namespace(dom)
    full_env = dict(os.environ if env is None else env, ROS_DOMAIN_ID=str(dom),
                    ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    log = tmp / f"{name}_{dom}.log"
    t0, wall = time.monotonic(), time.time()
    with open(log, "w") as fh:
        proc = subprocess.Popen([*cmd, "--ros-args", "-r", f"__ns:={ns}", *ros_args], env=full_env, cwd=tmp,
                                stdout=fh, stderr=subprocess.STDOUT)
    ctx = init_context(dom)
    client = PlannerClient(context=ctx, node_name=f"{ns}/uav_planner", namespace=ns)
    return RunningNode(proc, client, dom, log, ns, started_at=t0, started_wall=wall)


def action_goal(node: RunningNode, timeout: float = 60.0) -> tuple[int, object]:
    """Send the example goal on the node's ``compute_path_to_pose`` action; ``(goal status, result)``."""
    from nav2_msgs.action import ComputePathToPose

    from uav_planner.ros.client import make_pose

    cli = node.client.path_action()
    assert cli.wait_for_server(timeout_sec=30.0), f"no compute_path_to_pose server; log:\n{node.log.read_text()}"
    goal = ComputePathToPose.Goal()
    goal.goal = make_pose(*GOAL)
    fut = cli.send_goal_async(goal)
    assert node.client.wait_for(fut.done, 20.0) and fut.result().accepted
    res = fut.result().get_result_async()
    assert node.client.wait_for(res.done, timeout), "no result"
    return res.result().status, res.result().result


def plan_once(node: RunningNode, timeout: float = 240.0, waypoints: int = 5,
              times: dict[str, float] | None = None, *, action: bool = False,
              at_ready: Callable[[], object] | None = None) -> tuple[list[str], dict[str, str]]:
    """Wait for the node to warm up, send the example goal and check the plan (``waypoints``:
    the node's DV; ``action``: also on the ``compute_path_to_pose`` action); then SIGINT it (exit
    code 0 expected). ``times``, when given, receives ``ready`` (seconds from :func:`launch` to the
    node's READY seen here: DDS discovery included), ``node_ready`` (to the node's own READY, from
    its log) and ``first_plan`` (seconds from the goal's publication to its answer); ``at_ready``,
when given, is called once the node is READY, before the goal is sent.

    Returns:
        The node process's command line and environment, read while it served (the launcher
        has exec'd the console script by then).
    """
    try:
        if not node.client.wait_ready(timeout):
            pytest.fail(f"node did not become ready (exit code {node.proc.poll()}); log:\n{node.log.read_text()}")
        ready = time.monotonic() - node.started_at
        if at_ready is not None:
            at_ready()
        t_goal = time.monotonic()
        plan, vals = node.client.send_goal(*GOAL, timeout=60.0)
        if times is not None:
            times["first_plan"] = time.monotonic() - t_goal
            times["ready"] = ready
            # the node's own READY: it is published right after the warm-up's log line
            times["node_ready"] = node.logged_at("warm-up done") or float("nan")
        assert vals is not None and vals["status"] == "OK", (vals, node.log.read_text())
        assert whole_path(plan, waypoints) and plan.header.frame_id == "map"
        if action:
            from action_msgs.msg import GoalStatus

            status, result = action_goal(node)
            assert status == GoalStatus.STATUS_SUCCEEDED and whole_path(result.path, waypoints), (status, result)
        proc = Path(f"/proc/{node.proc.pid}")
        cmdline = proc.joinpath("cmdline").read_bytes().decode().split("\0")
        environ = dict(kv.split("=", 1) for kv in proc.joinpath("environ").read_bytes().decode(errors="replace")
                       .split("\0") if "=" in kv)
    finally:
        code = close_node(node)
    assert code == 0, node.log.read_text()
    return cmdline, environ


def clean_env(**extra: str) -> dict[str, str]:
    """This environment without any virtual environment, ROS set-up or library path: the
    shell of a user who activated nothing (``PATH`` is the system's)."""
    drop = {"VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME", "LD_LIBRARY_PATH", "AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH",
            "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "CMAKE_PREFIX_PATH"}
    env = {k: v for k, v in os.environ.items() if k not in drop and not k.startswith("PYTEST")}
    env["PATH"] = "/usr/local/bin:/usr/bin:/bin"
    env.update(extra)
    return env


def source_files() -> list[str]:
    """The repository's files as a fresh clone has them (tracked and not ignored)."""
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO, capture_output=True, text=True)
    if out.returncode != 0:
        pytest.skip("not a git checkout: cannot list the source files")
    return [f for f in out.stdout.splitlines() if (REPO / f).is_file()]


def copy_sources(dest: Path) -> Path:
    """Copy the repository's files (as :func:`source_files`) to ``dest``; ``dest``."""
    import shutil

    for f in source_files():
        target = dest / f
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / f, target)
    return dest


def build_wheel(src: Path, out: Path) -> Path:
    """``pip wheel --no-deps`` of the sources in ``src``; the wheel's path."""
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(out), str(src)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = out.glob("uav_planner-*.whl")
    with zipfile.ZipFile(wheel) as z:
        assert z.testzip() is None
    return wheel
