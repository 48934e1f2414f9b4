"""``uav-bench replay``: re-issue recorded node requests to a running planner node and compare.

For every node request recorded in the bag, the command sets the node parameters that decide
the result (optimizer, waypoints, budget, the seed actually used, altitude band, model switches)
through the node's ``set_parameters`` service, calls ``get_plan`` (``nav_msgs/srv/GetPlan``, in the node's namespace)
with the recorded start and goal, and compares the returned path with the recorded one pose by
pose: same seed and inputs => same path (the recorded path with its coincident consecutive poses
merged, as the node returns paths: :func:`uav_planner.core.geometry.merge_coincident`). **The node
is left as it was:** the values of every parameter the replay sets are read first
(``get_parameters``) and set back at the end, all at once (``set_parameters_atomically``), also
when a replayed request fails. DDS stays on loopback
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` unless set). It talks to the node through
:class:`uav_planner.ros.client.PlannerClient`, the one client of the node's interface.

The sub-command joins ``uav-bench`` as a plug-in: ``pyproject.toml`` names :func:`register`
in the entry-point group ``uav_bench.commands``, which ``uavcore.cli`` loads (``uavcore``
never imports ``uav_planner`` or ``rclpy``). Registering imports nothing of ROS; ``rclpy``
is imported when the command runs (``--dry-run`` needs none). The offline half (which runs
a bag holds, comparing paths) is ``uavcore.records.replay``.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``replay`` sub-command to ``uav-bench``'s sub-parsers (the plug-in's entry point)."""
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
    p.add_argument("--no-parameters", action="store_true", help="do not set the recorded parameters first "
                   "(by default they are set per request and the node's own values are restored at the end)")
    p.add_argument("--dry-run", action="store_true", help="list what would be replayed; no ROS needed")
    p.set_defaults(func=_run)


def _revision_note(run: Any) -> str:
    """Why a mismatch may be expected: the record was made by another revision of its optimizer."""
    from uavcore.records.key import current_revision, is_superseded, record_revision

    if not is_superseded(run):
        return ""
    return (f"; recorded by revision {record_revision(run)} of {run.optimizer}, this code has revision "
            f"{current_revision(run.optimizer)}: its results have changed since, so a difference is expected")


def _restore(client: Any, name: str, before: dict[str, Any], timeout: float) -> None:
    """Set the node's parameters back to ``before`` (all at once: a band moved by the replay is
    moved back whole)."""
    bad = client.set_parameters(before, timeout=timeout, atomically=True)
    if bad is None:
        print(f"replay: warning: no answer from {name}/set_parameters_atomically within {timeout} s: the node "
              f"keeps the last replayed parameters; its own were {before}")
    elif bad:
        print(f"replay: warning: the node's parameters could not be restored ({'; '.join(bad)}); they were {before}")
    else:
        print(f"replay: the node's parameters are restored ({', '.join(f'{k}={v!r}' for k, v in before.items())})")


def _run(args: argparse.Namespace) -> int:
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
    from uav_planner.rclpy_check import require_rclpy

    require_rclpy("uav-bench replay")
    import rclpy

    from uav_planner.core.geometry import merge_coincident
    from uav_planner.ros.client import PlannerClient, init_context, make_pose
    from uav_planner.ros.msgs import path_msg_to_array

    ctx = init_context(args.domain_id)
    name = args.node.rstrip("/")
    srv = f"{args.namespace.rstrip('/')}/get_plan"
    client = PlannerClient(context=ctx, node_name=name, namespace=args.namespace)
    n_match = 0
    before: dict[str, Any] | None = None
    try:
        if not client.get_plan.wait_for_service(timeout_sec=args.timeout):
            print(f"replay: error: no service {srv} within {args.timeout} s (is the node running, "
                  f"same ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST?)")
            return 2
        names = sorted({k for it in items for k in it.parameters})
        if names and not args.no_parameters:
            before = client.get_parameters(names, timeout=args.timeout)
            if before is None:
                print(f"replay: error: no answer from {name}/get_parameters within {args.timeout} s: the node's "
                      "parameters could not be saved, so none are changed (--no-parameters replays without)")
                return 2
        for it in items:
            if it.parameters and not args.no_parameters:
                bad = client.set_parameters(it.parameters, timeout=args.timeout)
                if bad is None:
                    print(f"replay: error: no answer from {name}/set_parameters within {args.timeout} s")
                    return 2
                if bad:
                    print(f"  {it.run.run_id}: could not set parameters: {bad}")
            t0 = time.perf_counter()
            plan = client.call_get_plan(make_pose(*it.goal),
                                        start=None if it.start is None else make_pose(*it.start),
                                        timeout=args.timeout)
            dt = time.perf_counter() - t0
            if plan is None:
                print(f"  {it.run.run_id}: no answer within {args.timeout} s")
                continue
            cmp = compare_paths(merge_coincident(it.expected), path_msg_to_array(plan), atol=args.atol)
            n_match += cmp.match
            print(f"  {it.run.run_id}: {cmp} (answered in {dt:.2f} s; recorded f = {it.run.f:.6g})"
                  + ("" if cmp.match else _revision_note(it.run)))
    finally:
        if before:
            _restore(client, name, before, args.timeout)
        client.close()
        rclpy.try_shutdown(context=ctx)
    print(f"replay: {n_match}/{len(items)} request(s) reproduced the recorded path")
    return 0 if n_match == len(items) else 1
