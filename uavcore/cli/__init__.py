"""``uav-bench``: the command-line interface of uavcore.

Each sub-command lives in its own module ``uavcore/cli/cmd_<name>.py`` that defines
``register(subparsers)``; :func:`main` discovers them, so commands are added by adding
modules. Other installed packages add sub-commands through the entry-point group
:data:`PLUGIN_GROUP` (each entry names a ``register`` function; ``uav_planner`` adds
``replay``, which talks to a running ROS node): uavcore itself never imports them.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points

from uavcore.errors import UavcoreError

__all__ = ["PLUGIN_GROUP", "build_parser", "main"]

PLUGIN_GROUP = "uav_bench.commands"
"""Entry-point group of the sub-commands that other installed packages add."""

_PLUGIN_HINTS = {"replay": "it comes with the uav_planner package (the ROS 2 node), whose entry points are "
                           "not installed: install the project (pip install -e . or make setup)"}
"""Sub-commands that plug-ins usually add: what to tell a user whose environment lacks them."""


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (all discovered sub-commands)."""
    parser = argparse.ArgumentParser(
        prog="uav-bench",
        description="uavcore: UAV path planning over terrain with threats, and a benchmark of global "
                    "optimizers on the 56-instance suite (Shehadeh & Kudela). Run 'uav-bench COMMAND --help'.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    pkg = importlib.import_module(__name__)
    for mod in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if mod.name.startswith("cmd_"):
            importlib.import_module(f"{__name__}.{mod.name}").register(sub)
    for ep in sorted(entry_points(group=PLUGIN_GROUP), key=lambda ep: ep.name):
        if ep.name in sub.choices:  # a built-in command of that name wins
            continue
        try:
            ep.load()(sub)
        except Exception as exc:  # noqa: BLE001 - a broken plug-in must not break the other commands
            _unavailable(sub, ep.name, f"{ep.value} could not be loaded ({exc!r}); reinstall the package "
                                       "that provides it")
    for name, hint in _PLUGIN_HINTS.items():
        _unavailable(sub, name, hint)
    return parser


def _unavailable(sub: argparse._SubParsersAction, name: str, reason: str) -> None:  # type: ignore[type-arg]
    """A stand-in sub-command that says why the real one is missing (none if ``name`` exists)."""
    if name in sub.choices:
        return
    p = sub.add_parser(name, help=f"(unavailable: {reason})", add_help=False)
    p.add_argument("rest", nargs=argparse.REMAINDER)

    def run(args: argparse.Namespace) -> int:  # noqa: ARG001 - the sub-command signature
        print(f"uav-bench {name}: error: unavailable: {reason}", file=sys.stderr)
        return 2

    p.set_defaults(func=run)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad input, with a one-line reason)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # argparse would blame the top-level parser: the sub-command's usage says what it takes
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        sub.choices[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        return int(args.func(args) or 0)
    except (UavcoreError, ValueError, FileNotFoundError) as exc:
        print(f"uav-bench {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
