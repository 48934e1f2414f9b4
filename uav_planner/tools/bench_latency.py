"""Latency benchmark (not a test): ``goal_pose`` -> published ``plan`` for DV = 10, B = 1e3
(30 000 evaluations) after warm-up; the target (docs/requirements.md: Performance) is <= 1 s.

Starts the node as a subprocess on loopback, waits for its READY status (warm-up done),
then publishes ``--repeats`` goals one after the other and times each from publishing
the goal to receiving the plan. In the same run it times the bare
``uavcore.minimize`` call with the same settings in this process (after one warm-up
call), so the node's own overhead shows as the difference.

    python -m uav_planner.tools.bench_latency [--optimizer DE] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time


def _bare(optimizer: str, waypoints: int, budget: int, repeats: int, parallel: bool) -> list[float]:
    import uavcore

    prob = uavcore.Problem(uavcore.load_instance(uavcore.DEFAULT_INSTANCE), waypoints, parallel=parallel)
    uavcore.minimize(prob, optimizer, budget=300, seed=0)
    out = []
    for k in range(repeats):
        t = time.perf_counter()
        uavcore.minimize(prob, optimizer, budget=budget, seed=1 + k)
        out.append(time.perf_counter() - t)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the latencies; 0 when every request succeeded."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--optimizer", default="DE")
    ap.add_argument("--waypoints", type=int, default=10)
    ap.add_argument("--budget-base", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--parallel-kernel", action="store_true", help="set the node's parallel_kernel parameter")
    a = ap.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", "43")
    budget = 3 * a.waypoints * a.budget_base

    import rclpy

    from uav_planner.ros.client import PlannerClient

    cmd = [sys.executable, "-m", "uav_planner", "--ros-args", "-p", f"optimizer:={a.optimizer}",
           "-p", f"waypoints:={a.waypoints}", "-p", f"budget_base:={a.budget_base}", "-p", "progress_rate:=0.0",
           "-p", f"parallel_kernel:={'true' if a.parallel_kernel else 'false'}"]
    node = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    client = PlannerClient()
    lat: list[float] = []
    ok = True
    try:
        t0 = time.monotonic()
        if not client.wait_ready(a.timeout):
            print("node not ready", file=sys.stderr)
            return 1
        startup = time.monotonic() - t0
        for k in range(a.repeats):
            goal = (800.0 - 10 * k, 800.0, 0.0)
            t = time.perf_counter()
            plan, vals = client.send_goal(*goal, timeout=a.timeout)
            lat.append(time.perf_counter() - t)
            if plan is None or not plan.poses or vals is None or vals.get("status") != "OK":
                ok = False
                print(f"request {k} failed: {vals}", file=sys.stderr)
    finally:
        client.close()
        rclpy.try_shutdown()
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=20)
        except subprocess.TimeoutExpired:
            node.kill()
    bare = _bare(a.optimizer, a.waypoints, budget, a.repeats, a.parallel_kernel)
    med, bmed = statistics.median(lat), statistics.median(bare)
    print(f"uav_planner latency: {a.optimizer}, DV {a.waypoints}, B {a.budget_base} ({budget} evaluations), "
          f"{a.repeats} goals after warm-up, parallel_kernel={a.parallel_kernel}")
    print(f"  node start-up to READY (imports + instance + warm-up): {startup:.2f} s")
    print(f"  goal -> plan:  median {med:.3f} s, min {min(lat):.3f} s, max {max(lat):.3f} s  (target <= 1 s)")
    print(f"  bare uavcore.minimize in-process (same kernel): median {bmed:.3f} s; node overhead {med - bmed:+.3f} s "
          f"(ratio {med / bmed:.2f})")
    print(f"  load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
