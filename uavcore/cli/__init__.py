"""``uav-bench``: the command-line interface of uavcore.

Each sub-command lives in its own module ``uavcore/cli/cmd_<name>.py`` that defines
``register(subparsers)``; :func:`main` discovers them, so commands are added by adding
modules.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

from uavcore.errors import UavcoreError

__all__ = ["build_parser", "main"]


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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad input, with a one-line reason)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = build_parser()
    args = parser.parse_args(argv)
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
