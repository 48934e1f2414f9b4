"""Helpers shared by the CLI commands."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.model.instance import Instance
from uavcore.suite import load_instance


def resolve_instance(ref: str) -> Instance:
    """A suite id/index, or a path to an instance file written by ``Instance.save``."""
    p = Path(ref)
    if p.suffix == ".npz" and p.exists():
        return Instance.load(p)
    return load_instance(ref)


def load_vector(path: str) -> np.ndarray:
    """A decision vector from ``.npy``, ``.json`` or whitespace/comma separated text.

    A ``.json`` file is either a list of numbers or a result written by ``uav-bench solve
    --json`` (an object whose ``x`` is the best point).

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file holds no vector of finite numbers (the message names the file and
            what is wrong with it).
    """
    p = Path(path)
    if not p.is_file():
        msg = f"decision-vector file {p} does not exist" if not p.exists() else f"{p} is not a file"
        raise FileNotFoundError(msg)
    try:
        if p.suffix == ".npy":
            data: Any = np.load(p, allow_pickle=False)
        elif p.suffix == ".json":
            data = json.loads(p.read_text())
            if isinstance(data, dict):
                if "x" not in data:
                    msg = (f"{p}: a JSON object without 'x' (expected a list of numbers or a result written "
                           f"by 'uav-bench solve --json'; its keys: {', '.join(sorted(data)[:8])})")
                    raise ValueError(msg)
                data = data["x"]
        else:
            data = p.read_text().replace(",", " ").split()
        x = np.asarray(data, dtype=np.float64)
    except (ValueError, TypeError, OSError, UnicodeDecodeError) as exc:
        if isinstance(exc, ValueError) and str(exc).startswith(f"{p}:"):
            raise
        msg = f"{p}: cannot read a decision vector ({type(exc).__name__}: {exc})"
        raise ValueError(msg) from None
    if x.ndim > 1 and 1 not in x.shape:
        msg = f"{p}: expected one vector, got an array of shape {x.shape}"
        raise ValueError(msg)
    x = x.ravel()
    if x.size == 0:
        msg = f"{p}: holds no values"
        raise ValueError(msg)
    if not np.isfinite(x).all():
        msg = f"{p}: value {int(np.flatnonzero(~np.isfinite(x))[0])} is not finite"
        raise ValueError(msg)
    return x


def breakdown_lines(terms: np.ndarray, weights: tuple[float, ...]) -> list[str]:
    """Human-readable cost breakdown (unweighted and weighted)."""
    names = ("F1 length", "F2 threat", "F3 altitude", "F4 smoothness")
    out = []
    for n, t, w in zip(names, terms, weights):
        out.append(f"  {n:<14} {t:14.4f}   x{w:g} = {w * t:14.4f}")
    out.append(f"  {'total':<14} {'':14}        {float(np.dot(terms, weights)):14.4f}")
    return out


# ---------------------------------------------------------------------------------------------
# The one CLI vocabulary: every flag of every sub-command, with its one short form and meaning.
# Shared flags are added through the helpers below; tests/test_optim_cli.py checks every
# sub-command's parser against FLAGS (same long name -> same short name and meaning).
# ---------------------------------------------------------------------------------------------

FLAGS: dict[str, tuple[str | None, str]] = {
    # shared meanings
    "--optimizers": ("-a", "optimizers: comma-separated registry names, 'study' or 'all'"),
    "--optimizer": ("-a", "one optimizer (registry name)"),
    "--instances": ("-i", "instance selector: 'all', indices/ranges '0-3,7', ids 'uav56-v1/07'"),
    "--instance": (None, "one instance: suite index, id, or .npz file"),
    "--waypoints": ("-n", "DV, the number of free waypoints (dimension 3 DV); a list where the command loops"),
    "--dims": ("-d", "alias of --waypoints in sweep (DVs)"),
    "--budget-base": ("-B", "base budget B: each run gets 3 * DV * B evaluations; a list where the command loops"),
    "--evaluations": (None, "exact evaluation budget per run (overrides --budget-base)"),
    "--repeats": ("-r", "repetitions (runs per cell, timing runs)"),
    "--seeds": ("-s", "alias of --repeats (-s kept for sweeps started with it; no other flag uses -s)"),
    "--runs": (None, "alias of --repeats"),
    "--dv": (None, "alias of --waypoints (results)"),
    "--base": (None, "alias of --budget-base (results)"),
    "--seed": (None, "random seed (a single run's seed, or the first of consecutive seeds)"),
    "--master-seed": (None, "the seed every run's seed derives from"),
    "--option": ("-O", "optimizer option KEY=VALUE (OPT.KEY=VALUE where several optimizers run); repeatable"),
    "--out": ("-o", "output file or folder"),
    "--workers": ("-j", "worker processes"),
    "--time-limit": (None, "wall-time cap per run in seconds"),
    "--no-progress": (None, "no progress bar"),
    "--json": (None, "JSON output: '--json' prints it, '--json PATH' writes it to PATH"),
    "--serial": (None, "run in this process / one thread"),
    "--help": ("-h", "help"),
    # command-specific
    "--dask": (None, "sweep, verify: run on a Dask LocalCluster"),
    "--scheduler": (None, "sweep, verify: address of a running Dask scheduler"),
    "--retry-failed": (None, "sweep: re-run runs recorded as failed"),
    "--plan": (None, "sweep: run nothing, print what is left to run and about how long it takes"),
    "--keep-old-revisions": (None, "score: records of older optimizer revisions as methods of their own"),
    "--sample": (None, "verify: re-run a random sample of this many records"),
    "--resume": (None, "verify: continue the CSV of --out"),
    "--formats": (None, "score: table formats"),
    "--no-figures": (None, "score: tables only"),
    "--alpha": (None, "score: significance level"),
    "--agg": (None, "score: aggregation of repeats"),
    "--figures-dir": (None, "score: folder for the figures"),
    "--trajectories": (None, "score: number of path figures"),
    "--targets": (None, "score: relative-error target ladder of the fixed-target views"),
    "--store-positions": (None, "ioh: also log x"),
    "--folder": (None, "ioh: log folder name"),
    "--from-records": (None, "ioh: export existing run records instead of running"),
    "--x": (None, "eval: decision-vector file"),
    "--x0": (None, "solve: warm-start file"),
    "--node": (None, "replay: node name"),
    "--namespace": (None, "replay: node namespace"),
    "--timeout": (None, "replay: seconds to wait"),
    "--atol": (None, "replay: accepted pose deviation"),
    "--domain-id": (None, "replay: ROS_DOMAIN_ID"),
    "--no-parameters": (None, "replay: do not set recorded parameters"),
    "--dry-run": (None, "replay: list only"),
    "--wins-on": (None, "results: instances the wins are counted on"),
    "--pop-size": (None, "overhead: population size"),
    "--batch": (None, "bench: rows per kernel call"),
    "--reference-batch": (None, "bench: rows for the reference"),
    "--threads": (None, "bench: thread counts"),
    "--min-time": (None, "bench: seconds per timing run"),
    "--skip-naive": (None, "bench"),
    "--skip-cost": (None, "bench"),
    "--skip-terrain": (None, "bench"),
    "--terrain-suite": (None, "bench"),
    "--skip-terrain-reference": (None, "bench"),
    "--skip-overhead": (None, "bench"),
    "--skip-sweep-rate": (None, "bench"),
    "--overhead-optimizers": (None, "bench"),
    "--overhead-budget-base": (None, "bench: B of the overhead timings"),
    "--quick": (None, "bench: short run"),
    "--oracle": (None, "instances list: add the route oracle's answers at this DV"),
    "--seed-route": (None, "solve: warm-start from the route oracle's route"),
    "--methods": (None, "peers: methods to compare"),
    "--node-optimizer": (None, "peers: optimizer of the node's default"),
    "--table-only": (None, "peers: only print the table"),
    "--seeding": (None, "peers: the route-seeding benchmark"),
    "--configs": (None, "peers --seeding: configurations"),
    "--bbob-dims": (None, "ela"), "--bbob-instances": (None, "ela"), "--bbob-functions": (None, "ela"),
    "--cec-dims": (None, "ela"), "--samples-per-dim": (None, "ela"), "--x-scaling": (None, "ela"),
    "--adj-r2": (None, "ela"), "--max-corr": (None, "ela"), "--embeddings": (None, "ela"),
    "--cache-dir": (None, "ela"), "--no-cache": (None, "ela"), "--figure": (None, "ela: figure path"),
}
"""Long flag -> (its short form or None, meaning)."""


def _names(long: str, *aliases: str) -> list[str]:
    out = [long]
    short = FLAGS[long][0]
    if short:
        out.append(short)
    for a in aliases:
        out.append(a)
        if FLAGS[a][0]:
            out.append(FLAGS[a][0])
    return out


def flag(p: Any, long: str, *aliases: str, **kw: Any) -> Any:
    """``p.add_argument`` with the vocabulary's short form of ``long`` (and of the aliases).

    The one way a sub-command declares a flag: ``long`` and every alias must be in :data:`FLAGS`
    (a ``KeyError`` names the missing one), so a flag means one thing with one short form everywhere.
    """
    return p.add_argument(*_names(long, *aliases), **kw)


def positional(p: Any, name: str, **kw: Any) -> Any:
    """``p.add_argument(name, ...)`` for a positional argument (no vocabulary: it has no flag)."""
    if name.startswith("-"):
        msg = f"positional() takes an argument name, got the flag {name!r}: use flag()"
        raise ValueError(msg)
    return p.add_argument(name, **kw)


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the example's line breaks."""


def command(sub: Any, name: str, *, help: str, description: str, example: str, **kw: Any) -> argparse.ArgumentParser:
    """A sub-command parser whose ``--help`` ends with an example."""
    kw.setdefault("formatter_class", Formatter)
    kw.setdefault("epilog", "example:\n  " + example.strip())
    return sub.add_parser(name, help=help, description=description, **kw)


def positive_ints(text: str) -> tuple[int, ...]:
    """``'5,10'``, ``'0-3'`` or ``'1e4'`` -> positive integers (an ``argparse`` type naming the problem)."""
    out: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part[1:]:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if hi < lo:
                    raise ValueError
                out += range(lo, hi + 1)
            else:
                v = float(part)
                if not v.is_integer():
                    raise ValueError
                out.append(int(v))
        except ValueError:
            msg = f"expected positive integers like '5,10', '1000' or '1-3', got {text!r}"
            raise argparse.ArgumentTypeError(msg) from None
    if not out or any(v < 1 for v in out):
        msg = f"expected positive integers like '5,10', '1000' or '1-3', got {text!r}"
        raise argparse.ArgumentTypeError(msg)
    return tuple(out)


def positive_int(text: str) -> int:
    """One positive integer (``'1000'``, ``'1e3'``)."""
    v = positive_ints(text)
    if len(v) != 1:
        msg = f"expected one positive integer, got {text!r}"
        raise argparse.ArgumentTypeError(msg)
    return v[0]


def instance_selector(text: str) -> tuple[int, ...]:
    """The one instance selector: ``'all'``, indices and ranges (``'0-3,7'``) and ids (``'uav56-v1/07'``)."""
    from uavcore.errors import InvalidInstanceError
    from uavcore.suite import N_INSTANCES, parse_instance_ref

    if str(text).strip().lower() == "all":
        return tuple(range(N_INSTANCES))
    out: list[int] = []
    try:
        for part in (p.strip() for p in str(text).split(",")):
            if not part:
                continue
            if "/" not in part and "-" in part[1:]:
                a, b = part.split("-", 1)
                lo, hi = parse_instance_ref(a), parse_instance_ref(b)
                out += range(lo, hi + 1)
            else:
                out.append(parse_instance_ref(part))
    except InvalidInstanceError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not out:
        msg = f"selects no instance: {text!r} (use 'all', '0-3,7' or 'uav56-v1/07')"
        raise argparse.ArgumentTypeError(msg)
    return tuple(dict.fromkeys(out))


def option_value(text: str) -> Any:
    """An option value: JSON when it parses (``20``, ``0.5``, ``true``, ``[1,2]``), else the string."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def key_value(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` -> ``(KEY, value)`` (an ``argparse`` type): the one KEY=VALUE parser of the CLI
    (the value is JSON when it parses, else the string: ``mode=sync``)."""
    key, sep, raw = str(text).partition("=")
    if not sep or not key.strip():
        msg = f"expected KEY=VALUE (e.g. pop_size=50), got {text!r}"
        raise argparse.ArgumentTypeError(msg)
    return key.strip(), option_value(raw.strip())


def qualified_key_value(text: str) -> tuple[str, str, Any]:
    """``OPT.KEY=VALUE`` -> ``(OPT, KEY, value)`` (an ``argparse`` type; :func:`key_value` after the dot)."""
    head, _, _ = str(text).partition("=")
    opt, dot, _ = head.partition(".")
    if not dot or not opt.strip():
        msg = f"expected OPT.KEY=VALUE (e.g. DE.pop_size=20), got {text!r}"
        raise argparse.ArgumentTypeError(msg)
    try:
        key, value = key_value(str(text)[len(opt) + 1:])
    except argparse.ArgumentTypeError:
        msg = f"expected OPT.KEY=VALUE (e.g. DE.pop_size=20), got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None
    return opt.strip(), key, value


def options_by_optimizer(items: list[tuple[str, str, Any]]) -> dict[str, dict[str, Any]]:
    """The ``--option OPT.KEY=VALUE`` values grouped: ``{OPT: {KEY: value}}``."""
    out: dict[str, dict[str, Any]] = {}
    for opt, key, value in items:
        out.setdefault(opt, {})[key] = value
    return out


def add_out(p: Any, default: str | None, what: str, *, required: bool = False) -> None:
    """``--out/-o``."""
    flag(p, "--out", default=default, required=required, help=what)


def add_option(p: Any, qualified: bool = False, help: str | None = None) -> None:
    """``--option/-O`` (``OPT.KEY=VALUE`` when ``qualified``: several optimizers run), parsed by
    :func:`key_value` (:func:`qualified_key_value`); ``help`` replaces the default help text."""
    if qualified:
        flag(p, "--option", action="append", type=qualified_key_value, default=[], metavar="OPT.KEY=VALUE",
             help=help or "optimizer option override (JSON value), e.g. DE.pop_size=20; repeatable")
    else:
        flag(p, "--option", action="append", type=key_value, default=[], metavar="KEY=VALUE",
             help=help or "optimizer option (JSON value), e.g. pop_size=50; repeatable")


def add_instances(p: Any, default: str) -> None:
    """``--instances/-i`` (the one selector)."""
    flag(p, "--instances", type=instance_selector, default=default, metavar="SEL",
         help=f"'all', indices and ranges like '0-3,7', or ids like 'uav56-v1/07' (default {default})")


def optimizer_names(text: str) -> list[str]:
    """``'study'``, ``'all'`` or comma-separated registry names -> registered names (a clear error otherwise)."""
    from uavcore.errors import InvalidOptionError
    from uavcore.optim import OPTIMIZERS
    from uavcore.optim.registry import study_optimizers

    key = text.strip().lower()
    if key == "study":
        return study_optimizers()
    if key == "all":
        return list(OPTIMIZERS)
    try:
        return [OPTIMIZERS[s.strip()].name for s in text.split(",") if s.strip()]
    except Exception as exc:
        msg = f"--optimizers: {exc}"
        raise InvalidOptionError(msg) from None


def sweep_methods(text: str) -> tuple[list[str], dict[str, dict[str, Any]], list[str]]:
    """The methods ``--optimizers`` names for a sweep: ``(optimizers, their study options, extra labels)``.

    ``text`` is ``+``-joined sets: ``study`` (the study's twelve as the study ran them, their
    options from :data:`uavcore.study.preset.STUDY`), a set of extra methods of
    :data:`uavcore.study.preset.EXTRA` (``fixed``: the corrected variants), ``all`` (every
    registered optimizer with its defaults), or comma-separated registry names (their defaults)
    and method labels with brackets (``EBOwithCMAR[fixed]``, ``DE[pop_size=100]``: relative to
    the study preset). ``study+fixed`` is the twelve and the corrected variants.
    """
    from uavcore.errors import InvalidOptionError
    from uavcore.study.method import Method, split_labels
    from uavcore.study.preset import EXTRA, study_options

    names: list[str] = []
    preset: dict[str, dict[str, Any]] = {}
    extras: list[str] = []
    for token in (t.strip() for t in text.split("+") if t.strip()):
        key = token.lower()
        if key == "study":
            for n in optimizer_names("study"):
                names.append(n)
                if study_options(n):
                    preset[n] = study_options(n)
        elif key in EXTRA:
            extras += list(EXTRA[key])
        elif "[" in token:
            for part in split_labels(token):
                if "[" in part:
                    try:
                        extras.append(Method.from_label(part).label)
                    except Exception as exc:
                        msg = f"--optimizers: {exc}"
                        raise InvalidOptionError(msg) from None
                else:
                    names += optimizer_names(part)
        else:
            names += optimizer_names(token)
    return list(dict.fromkeys(names)), preset, list(dict.fromkeys(extras))


def add_backend(p: Any, scheduler_help: str) -> None:
    """``--dask`` / ``--scheduler ADDRESS`` / ``--serial`` (one of them; default: a local process pool)."""
    g = p.add_mutually_exclusive_group()
    flag(g, "--dask", action="store_true", help="run on a Dask LocalCluster")
    flag(g, "--scheduler", default=None, metavar="ADDRESS", help=scheduler_help)
    flag(g, "--serial", action="store_true", help="run in this process (debugging)")


def backend_of(args: argparse.Namespace) -> str:
    """The backend the flags of :func:`add_backend` chose."""
    return "serial" if args.serial else ("dask" if (args.dask or args.scheduler) else "process")


def add_workers(p: Any, default: int | None, what: str = "worker processes") -> None:
    """``--workers/-j``."""
    flag(p, "--workers", type=positive_int, default=default, help=what)


def add_json(p: Any, what: str = "JSON output") -> None:
    """``--json [PATH]``: without PATH print to stdout."""
    flag(p, "--json", nargs="?", const="-", default=None, metavar="PATH",
         help=f"{what}: '--json' prints it, '--json PATH' writes it to PATH")


def write_json(target: str, text: str) -> None:
    """Print ``text`` (``target == '-'``) or write it to ``target``."""
    if target == "-":
        print(text)
        return
    path = Path(target)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}")
