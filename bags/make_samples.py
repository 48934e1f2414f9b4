"""Regenerate the sample recordings in ``bags/`` (run from the repository root).

    .venv/bin/python bags/make_samples.py            # both samples
    .venv/bin/python bags/make_samples.py --sweep    # only the tiny sweep

* ``bags/sweep_tiny/`` - a tiny sweep: 4 optimizers x 2 instances x DV {5, 10} x B = 100 x 2 seeds
  (32 runs, master seed 1), written by :func:`uavcore.bench.sweep.run_sweep`.
* ``bags/node_session/`` - a planner-node session: the node (``python -m uav_planner``) runs with
  ``record:=true`` on a private ROS domain, on loopback, and answers three ``get_plan`` requests;
  its recorder writes the bag. Needs the ``uav_planner`` package (rclpy).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def make_sweep() -> None:
    from uavcore.bench.sweep import SweepSpec, run_sweep

    out = HERE / "sweep_tiny"
    shutil.rmtree(out, ignore_errors=True)
    spec = SweepSpec(optimizers=("DE", "LSHADE", "PSO", "RS"), instances=(0, 1), dims=(5, 10), base_budgets=(100,),
                     seeds=2, master_seed=1)
    print(run_sweep(spec, out, workers=2, progress=False))


def make_node_session(domain_id: int = 87) -> None:
    out = HERE / "node_session"
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id))
    env.pop("RMW_IMPLEMENTATION", None)
    node = subprocess.Popen([sys.executable, "-m", "uav_planner", "--ros-args", "-p", "record:=true",
                             "-p", f"record_dir:={out}", "-p", "waypoints:=5", "-p", "budget_base:=1000",
                             "-p", "optimizer:=DE", "-p", "seed:=3"], env=env)
    try:
        import rclpy

        from uav_planner.ros.client import PlannerClient, init_context, make_pose

        os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id))
        ctx = init_context(domain_id)
        client = PlannerClient(context=ctx)
        if not client.wait_ready(timeout=90):
            msg = "the node did not become ready"
            raise RuntimeError(msg)
        for goal, start in (((870.0, 810.0, 0.0), None), ((700.0, 860.0, 0.0), None),
                            ((850.0, 830.0, 0.0), (160.0, 125.0, 0.0))):
            plan = client.call_get_plan(make_pose(*goal), None if start is None else make_pose(*start), timeout=60)
            print("get_plan", goal, "->", None if plan is None else f"{len(plan.poses)} poses")
        client.close()
        rclpy.try_shutdown(context=ctx)
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=30)
        except subprocess.TimeoutExpired:
            node.kill()
    time.sleep(0.2)
    print("node session ->", sorted(p.name for p in out.iterdir()) if out.exists() else "nothing recorded")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sweep", action="store_true", help="only the sweep sample")
    ap.add_argument("--node", action="store_true", help="only the node-session sample")
    a = ap.parse_args()
    if a.sweep or not a.node:
        make_sweep()
    if a.node or not a.sweep:
        make_node_session()


if __name__ == "__main__":
    main()
