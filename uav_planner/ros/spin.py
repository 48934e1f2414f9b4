"""Running a planner node in a process: ``rclpy.init`` on the command line, a multi-threaded
executor, and the end of the process (used by ``python -m uav_planner`` and by the managed
node's ``main``).

On SIGINT or SIGTERM rclpy shuts the context down; the node then cancels the running plan,
records it as ``CANCELLED`` and closes its bag (nothing is published on the dead context).
The process then ends at once (:func:`end_process`): every stage of a plan stops within a few
milliseconds, and the interpreter's own teardown of a loaded node (modules, Numba, the DDS
objects' finalisers) would otherwise take 0.5-0.8 s more.

SIGUSR1 makes the process write every thread's stack to stderr (Python's ``faulthandler``) and
go on: the way to see where a node that does not answer is; a crash writes them too.

Standard ROS arguments apply (``-p name:=value``, ``--params-file FILE``, ``-r __ns:=/uav1``,
remappings). A params file that rcl cannot parse does not stop the node: it is left out,
the error is logged and published on ``~/cost``, and the node starts on the other
arguments. ``-p name:=`` with nothing after ``:=`` gives the parameter the empty string.
"""

from __future__ import annotations

import atexit
import faulthandler
import os
import signal
import sys
from collections.abc import Callable
from typing import NoReturn

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

__all__ = ["SPIN_WAKE_S", "end_process", "init_ros", "spin"]

SPIN_WAKE_S = 0.2
"""The longest the node's main thread waits in the executor before it looks at the ROS context
and at pending signals again."""


def _params_files(args: list[str]) -> list[int]:
    """Indices of the file names following ``--params-file`` in ``args``."""
    return [i + 1 for i, a in enumerate(args[:-1]) if a == "--params-file"]


def _drop_bad_params_files(args: list[str]) -> tuple[list[str], list[str]]:
    """Check each ``--params-file`` alone with rcl; return the args without the bad ones and the reasons."""
    errors: list[str] = []
    bad: set[int] = set()
    for i in _params_files(args):
        ctx = Context()
        try:
            rclpy.init(args=["uav_planner", "--ros-args", "--params-file", args[i]], context=ctx)
        except Exception as exc:  # noqa: BLE001 - rcl reports parse errors as RCLError
            first = str(exc).strip().splitlines()[0]
            errors.append(f"params file {args[i]} could not be parsed and was ignored: {first}")
            bad.update((i - 1, i))
        else:
            rclpy.shutdown(context=ctx)
    kept = [a for j, a in enumerate(args) if j not in bad]
    return kept, errors


def _empty_values_as_strings(args: list[str]) -> list[str]:
    """``-p name:=`` (an empty value, e.g. ``record_dir:=''`` in a shell) as ``-p name:=''``: rcl
    cannot parse the former at all; the latter is the empty string, which the node checks and
    reports like any other value (``record_dir``: recording off with the reason)."""
    out = list(args)
    ros = False
    for i, a in enumerate(out[:-1]):
        if a in ("--ros-args", "--"):
            ros = a == "--ros-args"
        elif ros and a in ("-p", "--param") and out[i + 1].endswith(":=") and out[i + 1].count(":=") == 1:
            out[i + 1] += "''"
    return out


def init_ros(args: list[str] | None = None) -> list[str]:
    """``rclpy.init`` on the command line, leaving out params files that rcl cannot parse.

    Args:
        args: command line (default ``sys.argv``), including ``--ros-args``.

    Returns:
        The start-up problems (one per params file left out), for the node to report.
    """
    if hasattr(signal, "SIGUSR1"):
        faulthandler.register(signal.SIGUSR1, all_threads=True, chain=False)
    faulthandler.enable(all_threads=True)  # a crash (SIGSEGV, SIGABRT, ...) writes every thread's stack first
    argv = _empty_values_as_strings(list(sys.argv if args is None else args))
    startup_errors: list[str] = []
    try:
        rclpy.init(args=argv)
    except Exception:  # noqa: BLE001 - find out whether a params file is to blame
        argv, startup_errors = _drop_bad_params_files(argv)
        if not startup_errors:
            raise
        for e in startup_errors:
            print(f"[uav_planner] ERROR: {e}", file=sys.stderr)
        rclpy.init(args=argv)
    return startup_errors


def end_process(code: int = 0) -> NoReturn:
    """End the process now: run the ``atexit`` handlers, flush stdout and stderr, and exit with
    ``code`` without the interpreter's teardown (finalising every module and object of a loaded
    node takes 0.5-0.8 s on a busy machine). Call it only when everything that must reach a disk
    or the network is closed: the bag, the node, the rclpy context."""
    try:
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001 - a closed stream: nothing left to flush
                pass
        os._exit(code)


def spin(make_node: Callable[[], Node], finished: Callable[[Node], bool] | None = None, *,
         end: bool = True) -> int:
    """Create the node, spin it on a multi-threaded executor until SIGINT, external shutdown
    or ``finished(node)``, then destroy it (the running plan is cancelled and recorded, the
    bag closed), stop the executor, shut rclpy down and, with ``end`` (the default: this is a
    process's main loop), end the process with :func:`end_process`.

    Returns:
        0 (only with ``end=False``; an exception from the node is raised, not swallowed).
    """
    from uav_planner.ros.interface import EXECUTOR_THREADS

    node = None
    executor = None
    try:
        node = make_node()
        # get_plan callbacks wait on their thread (bounded queue): EXECUTOR_THREADS leaves room for the rest
        executor = MultiThreadedExecutor(num_threads=EXECUTOR_THREADS)
        executor.add_node(node)
        # spin_once with a timeout, never an unbounded spin(): the main thread comes back to Python
        # at least every SPIN_WAKE_S, so a SIGINT/SIGTERM is acted on even when the wake-up that
        # rclpy's signal handler sends the executor is missed (seen on an idle node under Python
        # 3.12: it went on waiting in rcl_wait, the signal pending, until it was killed)
        while rclpy.ok() and (finished is None or not finished(node)):
            try:
                executor.spin_once(timeout_sec=SPIN_WAKE_S)
            except Exception:
                # a signal that shuts the context down between the ok() check and spin_once's
                # wait set makes rcl refuse the wait set ("the given context is not valid"): that
                # is the shutdown, not a failure; any other error is raised
                if rclpy.ok():
                    raise
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None and finished is not None:
            # let the callback that finished the node (the shutdown transition) send its answer
            executor.shutdown(timeout_sec=5.0)
        if node is not None:
            node.destroy_node()  # answers every request (get_plan callbacks return), closes the bag
        if executor is not None and finished is None:
            executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
    if end:
        rclpy.get_default_context().destroy()  # the DDS participant goes (its shared-memory files too)
        end_process(0)
    return 0
