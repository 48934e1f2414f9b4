"""``uav-bench replay``: re-issue recorded node requests to a running planner node and compare.

For every node request recorded in the bag, the command sets the node parameters that decide
the result (optimizer, waypoints, budget, the seed actually used, altitude band, model switches)
through the node's ``set_parameters`` service, calls ``get_plan`` (``nav_msgs/srv/GetPlan``, in the node's namespace)
with the recorded start and goal, and compares the returned path with the recorded one pose by
pose: same seed and inputs => same path. DDS stays on loopback
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless set). ``rclpy`` is imported only here,
when the command runs.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from uavcore.cli._common import command

    p = command(sub, example="uav-bench replay bags/node_session --dry-run",
        name=
        "replay", help="re-issue recorded node requests (GetPlan) to a running node and compare paths",
        description="Read node requests from a record bag, re-issue them to a running uav_planner node over "
                    "DDS on loopback and report whether each returned path matches the recorded one.")
    p.add_argument("bag", help="record file or bag folder written by the node")
    p.add_argument("--node", default="/uav_planner",
                   help="fully qualified node name, for <node>/set_parameters (default /uav_planner)")
    p.add_argument("--namespace", default="", help="namespace of the node's get_plan service (default: none)")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for the node / each answer")
    p.add_argument("--atol", type=float, default=1e-6, help="largest accepted pose deviation in metres")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID to use (default: the environment's)")
    p.add_argument("--no-parameters", action="store_true", help="do not set the recorded parameters first")
    p.add_argument("--dry-run", action="store_true", help="list what would be replayed; no ROS needed")
    p.set_defaults(func=_run)


def _param_msg(name: str, value: Any) -> Any:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

    v = ParameterValue()
    if isinstance(value, bool):
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
    else:
        v.type, v.string_value = ParameterType.PARAMETER_STRING, str(value)
    return Parameter(name=name, value=v)


def _pose(xyz: tuple[float, float, float] | None) -> Any:
    from geometry_msgs.msg import PoseStamped

    ps = PoseStamped()
    ps.header.frame_id = "map"
    if xyz is not None:
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(c) for c in xyz)
    ps.pose.orientation.w = 1.0
    return ps


def _revision_note(run: Any) -> str:
    """Why a mismatch may be expected: the record was made by another revision of its optimizer."""
    from uavcore.records.key import current_revision, is_superseded, record_revision

    if not is_superseded(run):
        return ""
    return (f"; recorded by revision {record_revision(run)} of {run.optimizer}, this code has revision "
            f"{current_revision(run.optimizer)}: its results have changed since, so a difference is expected")


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from uavcore.records import read_runs
    from uavcore.records.replay import compare_paths, replay_plan

    errors: list[str] = []
    items, skipped = replay_plan(read_runs(args.bag, errors))
    for e in errors:
        print(f"warning: {e}")
    print(f"replay: {len(items)} request(s) to re-issue, {len(skipped)} record(s) skipped")
    for s in skipped:
        print(f"  skipped {s}")
    if args.dry_run or not items:
        for it in items:
            print(f"  {it.run.run_id}: goal {it.goal}, start {it.start}, parameters {it.parameters}")
        return 0 if items or args.dry_run else 1

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from nav_msgs.srv import GetPlan
    from rcl_interfaces.srv import SetParameters
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    ctx = Context()
    rclpy.init(context=ctx, domain_id=args.domain_id)
    node = rclpy.create_node("uav_bench_replay", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    name = args.node.rstrip("/")
    srv = f"{args.namespace.rstrip('/')}/get_plan"
    plan_cli = node.create_client(GetPlan, srv)
    par_cli = node.create_client(SetParameters, f"{name}/set_parameters")

    def call(client: Any, req: Any) -> Any:
        fut = client.call_async(req)
        ex.spin_until_future_complete(fut, timeout_sec=args.timeout)
        return fut.result() if fut.done() else None

    n_match = 0
    try:
        if not plan_cli.wait_for_service(timeout_sec=args.timeout):
            print(f"replay: error: no service {srv} within {args.timeout} s (is the node running, "
                  f"same ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST?)")
            return 2
        for it in items:
            if it.parameters and not args.no_parameters:
                if not par_cli.wait_for_service(timeout_sec=args.timeout):
                    print(f"replay: error: no service {name}/set_parameters")
                    return 2
                preq = SetParameters.Request()
                preq.parameters = [_param_msg(k, v) for k, v in it.parameters.items()]
                pres = call(par_cli, preq)
                bad = [] if pres is None else [f"{k}: {r.reason}" for k, r in zip(it.parameters, pres.results)
                                               if not r.successful]
                if pres is None or bad:
                    print(f"  {it.run.run_id}: could not set parameters: {'timeout' if pres is None else bad}")
            req = GetPlan.Request()
            req.goal = _pose(it.goal)
            if it.start is not None:
                req.start = _pose(it.start)
            t0 = time.perf_counter()
            res = call(plan_cli, req)
            dt = time.perf_counter() - t0
            if res is None:
                print(f"  {it.run.run_id}: no answer within {args.timeout} s")
                continue
            got = np.array([(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in res.plan.poses])
            cmp = compare_paths(it.expected, got, atol=args.atol)
            n_match += cmp.match
            print(f"  {it.run.run_id}: {cmp} (answered in {dt:.2f} s; recorded f = {it.run.f:.6g})"
                  + ("" if cmp.match else _revision_note(it.run)))
    finally:
        node.destroy_node()
        ex.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=ctx)
    print(f"replay: {n_match}/{len(items)} request(s) reproduced the recorded path")
    return 0 if n_match == len(items) else 1
