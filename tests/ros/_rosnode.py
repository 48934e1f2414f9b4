"""Helpers for the node's integration tests: a planner node in a subprocess, a client in
this process, real DDS on loopback, a unique ``ROS_DOMAIN_ID`` per node process."""

from __future__ import annotations

import itertools
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import rclpy  # a hard dependency: its absence is a failure, never a skip
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from uav_planner.ros.client import PlannerClient, init_context

_counter = itertools.count()
_nodes = itertools.count()


def unique_namespace(domain_id: int, prefix: str = "t") -> str:
    """A namespace no other node of this test process has (``/<prefix><pid>_<n>_<domain>``): a range
    of domain ids whose size shares a factor with the id step (26 ids and step 13 give 2 ids) reuses
    ids within a process, and the namespace still keeps each node's traffic apart."""
    return f"/{prefix}{os.getpid()}_{next(_nodes)}_{domain_id}"


MAX_DOMAIN_ID = 232
"""The highest ROS 2 domain id (on Linux)."""


def domain_range() -> tuple[int, int]:
    """The ROS domain ids this test run may use: ``UAV_TEST_DOMAINS="lo-hi"`` (inclusive; CI gives
    test runs that go on at the same time disjoint ranges) or 1-100."""
    text = os.environ.get("UAV_TEST_DOMAINS", "1-100")
    lo, _, hi = text.partition("-")
    try:
        a, b = int(lo), int(hi)
    except ValueError:
        a, b = -1, -1
    # a domain id maps onto UDP ports 7400 + 250 * id + ...: above 232 they leave the port range,
    # and the DDS layer of a process that joins such a domain ends it (exit 1, no message)
    if not 0 <= a <= b <= MAX_DOMAIN_ID:
        msg = f"UAV_TEST_DOMAINS={text!r}: give 'lo-hi' with 0 <= lo <= hi <= {MAX_DOMAIN_ID} (ROS 2 domain ids)"
        raise pytest.UsageError(msg)
    return a, b


def next_domain_id() -> int:
    """A domain id in :func:`domain_range` derived from the pid and a per-process counter."""
    lo, hi = domain_range()
    return lo + (os.getpid() * 7 + next(_counter) * 13) % (hi - lo + 1)


@dataclass
class RunningNode:
    """A planner subprocess and a client connected to it."""

    proc: subprocess.Popen
    client: PlannerClient
    domain_id: int
    log: Path
    namespace: str = ""
    closed: bool = False
    started_at: float = field(default_factory=time.monotonic)
    """:func:`time.monotonic` when the process was started."""
    started_wall: float = field(default_factory=time.time)
    """:func:`time.time` then (the node's log lines carry wall-clock stamps)."""

    def logged_at(self, text: str) -> float | None:
        """Seconds from the process's start to the node's first log line containing ``text``
        (from the line's own wall-clock stamp), or ``None``."""
        for line in self.log.read_text(errors="replace").splitlines():
            m = re.match(r"\[\w+\] \[(\d+\.\d+)\]", line)
            if m and text in line:
                return float(m.group(1)) - self.started_wall
        return None

    def set_params(self, **values: object) -> list[object]:
        """Set parameters on the node through its set_parameters service; the results."""
        cli = self.client.node.create_client(SetParameters, f"{self.namespace}/uav_planner/set_parameters")
        assert cli.wait_for_service(timeout_sec=10.0)
        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        fut = cli.call_async(req)
        assert self.client.wait_for(fut.done, 10.0), "set_parameters did not answer"
        self.client.node.destroy_client(cli)
        return list(fut.result().results)

    def stop(self, timeout: float = 20.0) -> int:
        """SIGINT the node and return its exit code (SIGKILL and shm clean-up after ``timeout``)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                return self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                # where it hangs: every thread's stack into its log (SIGUSR1), shown with the failure
                self.proc.send_signal(signal.SIGUSR1)
                time.sleep(1.0)
                print(f"node did not exit within {timeout} s of SIGINT; its log:\n"
                      f"{self.log.read_text(errors='replace')[-6000:]}", file=sys.stderr)
                self.proc.kill()
                self.proc.wait()
                subprocess.run([str(Path(sys.executable).parent / "fastdds"), "shm", "clean"], check=False,
                               capture_output=True)
                return -9
        return int(self.proc.returncode)


def start_node(tmp: Path, *ros_args: str, ready: bool = True, timeout: float = 90.0,
               namespace: str | None = None, preexec_fn: Callable[[], None] | None = None) -> RunningNode:
    """Start ``python -m uav_planner --ros-args <ros_args>`` in its own domain and connect a client.

    The node runs in a namespace unique to this process and node (``-r __ns:=...``), so
    that even a domain id shared with someone else's node cannot mix their traffic with
    the test's. With ``namespace`` given, ``ros_args`` must set that namespace itself.
    ``preexec_fn`` runs in the child before the node's program (e.g. a resource limit).
    """
    dom = next_domain_id()
    if namespace is None:
        namespace = unique_namespace(dom)
        ros_args = ("-r", f"__ns:={namespace}", *ros_args)
    env = dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    log = tmp / f"node_{dom}.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([sys.executable, "-m", "uav_planner", "--ros-args", *ros_args], env=env,
                                stdout=fh, stderr=subprocess.STDOUT, preexec_fn=preexec_fn)
    ctx = init_context(dom)
    client = PlannerClient(context=ctx, node_name=f"{namespace}/uav_planner", namespace=namespace)
    node = RunningNode(proc, client, dom, log, namespace)
    if ready and not client.wait_ready(timeout):
        node.stop()
        pytest.fail(f"planner node did not become ready; log:\n{log.read_text()}")
    return node


def close_node(node: RunningNode) -> int:
    """Stop the node and the client (idempotent); the node's exit code."""
    code = node.stop()
    if node.closed:
        return code
    node.closed = True
    ctx = node.client.context
    node.client.close()
    rclpy.try_shutdown(context=ctx)
    return code


FAST = ("-p", "waypoints:=5", "-p", "budget_evaluations:=3000", "-p", "progress_rate:=20.0")
"""Start-up arguments for quick plans (with the shipped default optimizer, EA4eig)."""


def wait_status(node: RunningNode, pred, timeout: float = 15.0) -> dict[str, str] | None:  # noqa: ANN001
    """The first ``~/cost`` values (newest last) that satisfy ``pred``."""
    from uav_planner.ros.client import cost_values

    return node.client.wait_for(lambda: next((v for v in map(cost_values, node.client.costs) if pred(v)), None),
                                timeout)


def now() -> float:
    """Monotonic seconds."""
    return time.monotonic()


def whole_path(plan: object, waypoints: int) -> bool:
    """``plan`` (a ``nav_msgs/Path``) is a path of ``waypoints`` free waypoints as the node returns
    it: 2 to ``waypoints + 2`` poses (consecutive waypoints that coincide are one pose) and no
    zero-length step."""
    import numpy as np

    from uav_planner.ros.msgs import path_msg_to_array

    if plan is None:
        return False
    pts = path_msg_to_array(plan)  # type: ignore[arg-type]
    if not 2 <= len(pts) <= waypoints + 2:
        return False
    return bool(np.min(np.linalg.norm(np.diff(pts, axis=0), axis=1)) > 0)


def publish_threats(node: RunningNode, *cyls: tuple[int, float, float, float], ns: str = "threats") -> None:
    """Replace the node's threats by vertical cylinders ``(id, x, y, radius)`` (map metres; a
    DELETEALL first), then give the node half a second to take them in."""
    from visualization_msgs.msg import Marker, MarkerArray

    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = "map"
    ms = [clear]
    for mid, x, y, r in cyls:
        m = Marker()
        m.header.frame_id = "map"
        m.ns, m.id, m.type, m.action = ns, mid, Marker.CYLINDER, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, 500.0
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = 2 * r
        m.scale.z = 1000.0
        ms.append(m)
    node.client.threats_pub.publish(MarkerArray(markers=ms))
    node.client.wait_for(lambda: False, 0.5)


def publish_start(node: RunningNode, x: float, y: float, settle: float = 0.4) -> None:
    """Set the node's start (``initialpose`` in ``map``), then wait ``settle`` s for it to arrive."""
    from geometry_msgs.msg import PoseWithCovarianceStamped

    s = PoseWithCovarianceStamped()
    s.header.frame_id = "map"
    s.pose.pose.position.x, s.pose.pose.position.y = x, y
    node.client.start_pub.publish(s)
    node.client.wait_for(lambda: False, settle)


def read_everything(folder: Path) -> tuple[int, int]:
    """``/uavcore/run`` messages read by rosbags' AnyReader (the folder) and by the mcap reader (each file)."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    with AnyReader([folder]) as reader:
        conns = [x for x in reader.connections if x.topic == "/uavcore/run"]
        n_rosbags = sum(1 for _ in reader.messages(connections=conns))
    n_mcap = 0
    for f in sorted(folder.glob("*.mcap")):
        with open(f, "rb") as fh:
            n_mcap += sum(1 for _ in make_reader(fh).iter_messages(topics=["/uavcore/run"]))
    return n_rosbags, n_mcap
