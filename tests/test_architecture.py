"""The architecture of uavcore, checked on its source (AST, nothing imported): see
docs/architecture.md (section uavcore)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
UAVCORE = ROOT / "uavcore"


def _files() -> list[Path]:
    return sorted(UAVCORE.rglob("*.py"))


def _rel(f: Path) -> str:
    return f.relative_to(ROOT).as_posix()


def test_uavcore_imports_no_rclpy() -> None:
    """uavcore never imports rclpy (nor any ROS client library), at module level or inside a function."""
    bad = []
    for f in _files():
        for node in ast.walk(ast.parse(f.read_text(), _rel(f))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            bad += [f"{_rel(f)}:{node.lineno}: {n}" for n in names if n.split(".")[0] in ("rclpy", "rclcpp")]
    assert not bad, f"uavcore must not import rclpy: {bad}"


# ------------------------------------------------------------------ the import graph
LAYERS: tuple[tuple[str, ...], ...] = (
    ("uavcore.errors", "uavcore.rng", "uavcore.pools", "uavcore.fpmath", "uavcore._kernel_cache"),  # the ground
    ("uavcore.optim",),  # generic optimizers: know no UAV (no model, route or suite)
    ("uavcore.terrain",),
    ("uavcore.model",),
    ("uavcore.suite",),
    ("uavcore",),  # the package facade (uavcore/__init__.py: the model, the optimizers, the suite)
    ("uavcore.route",),
    ("uavcore.records",),  # pure I/O of run records
    ("uavcore.study",),  # the protocol and admission
    ("uavcore.stats",),
    ("uavcore.ioh", "uavcore.bench", "uavcore.ela", "uavcore.plots", "uavcore.reports"),
    ("uavcore.cli",),
)
"""The layer order, lowest first (docs/architecture.md): a module may import its own room, its
layer and the layers below it, never a layer above."""

MAX_LINES = 600


def _module(f: Path) -> str:
    parts = list(f.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _graph() -> dict[str, dict[str, int]]:
    """module -> {imported uavcore module: line} (every import, module-level or inside a function)."""
    files = {_module(f): f for f in _files()}
    out: dict[str, dict[str, int]] = {}
    for mod, f in files.items():
        pkg = mod if f.name == "__init__.py" else mod.rsplit(".", 1)[0]
        deps: dict[str, int] = {}
        for node in ast.walk(ast.parse(f.read_text(), _rel(f))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    b = ".".join(base + ([node.module] if node.module else []))
                else:
                    b = node.module or ""
                targets = [f"{b}.{a.name}" if f"{b}.{a.name}" in files else b for a in node.names]
            for t in targets:
                while t not in files and "." in t:
                    t = t.rsplit(".", 1)[0]
                if t in files and t != mod:
                    deps.setdefault(t, node.lineno)
        out[mod] = deps
    return out


def _room(mod: str) -> str:
    parts = mod.split(".")
    return ".".join(parts[:2])


def _layer(mod: str) -> int:
    room = _room(mod)
    for k, rooms in enumerate(LAYERS):
        if room in rooms:
            return k
    msg = f"{mod}: its room {room} is in no layer of LAYERS (add it there and to docs/architecture.md)"
    raise AssertionError(msg)


def test_every_module_has_a_layer() -> None:
    for mod in _graph():
        _layer(mod)


def test_no_import_cycles() -> None:
    graph = _graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles among uavcore modules: {cycles}"


def test_no_import_from_a_lower_layer_to_a_higher_one() -> None:
    bad = []
    for mod, deps in sorted(_graph().items()):
        for dep, line in sorted(deps.items()):
            if _layer(dep) > _layer(mod):
                bad.append(f"{mod}:{line} imports {dep} ({_room(mod)} is below {_room(dep)})")
    assert not bad, "imports against the layer order (tests/test_architecture.py LAYERS):\n" + "\n".join(bad)


def test_the_optimizer_layer_knows_no_uav() -> None:
    for mod, deps in _graph().items():
        if _room(mod) == "uavcore.optim":
            assert all(_layer(d) <= _layer(mod) for d in deps), (mod, deps)


def test_no_file_over_600_lines() -> None:
    long = [f"{_rel(f)}: {n} lines" for f in _files() if (n := len(f.read_text().splitlines())) > MAX_LINES]
    assert not long, f"files over {MAX_LINES} lines (split them along their seams): {long}"
