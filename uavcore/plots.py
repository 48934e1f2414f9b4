"""Figures: terrain previews, paths over the terrain (top view and 3-D), convergence.

Matplotlib with the Agg backend (headless). Every function returns the figure and, when
``out`` is given, saves it there.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavcore.model.instance import Instance

__all__ = [
    "plot_cd_diagram",
    "plot_convergence",
    "plot_ecdf",
    "plot_fixed_budget",
    "plot_instance",
    "plot_paths",
    "plot_rank_intervals",
    "save",
]


def _plt() -> Any:
    import matplotlib

    if os.environ.get("MPLBACKEND") is None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, out: str | os.PathLike[str] | None, dpi: int = 110) -> Path | None:
    """Save ``fig`` to ``out`` (folders created) and close it."""
    if out is None:
        return None
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    _plt().close(fig)
    return path


def _top(ax: Any, inst: Instance) -> None:
    im = ax.imshow(inst.H, origin="lower", cmap="terrain", extent=(0.5, inst.cols + 0.5, 0.5, inst.rows + 0.5))
    plt = _plt()
    for tx, ty, _tz, R in inst.threats:
        ax.add_patch(plt.Circle((tx, ty), R, color="red", alpha=0.35, lw=0))
        ax.add_patch(plt.Circle((tx, ty), R + inst.drone_size + inst.danger_dist, color="red", fill=False,
                                lw=0.6, ls="--"))
    ax.plot(*inst.start[:2], "o", color="lime", mec="k", ms=8, label="start")
    ax.plot(*inst.goal[:2], "*", color="gold", mec="k", ms=12, label="goal")
    ax.set_xlim(0.5, inst.cols + 0.5)
    ax.set_ylim(0.5, inst.rows + 0.5)
    ax.set_xlabel("x (column)")
    ax.set_ylabel("y (row)")
    ax.set_aspect("equal")
    ax.figure.colorbar(im, ax=ax, shrink=0.8, label="terrain height")


def _surface(ax: Any, inst: Instance, stride: int) -> None:
    ys = np.arange(1, inst.rows + 1, stride)
    xs = np.arange(1, inst.cols + 1, stride)
    XX, YY = np.meshgrid(xs, ys)
    ax.plot_surface(XX, YY, inst.H[ys - 1][:, xs - 1], cmap="terrain", linewidth=0, antialiased=False, alpha=0.85)
    zt = float(inst.H.max()) + inst.zmax
    th = np.linspace(0, 2 * np.pi, 40)
    for (tx, ty, tz, R), h in zip(inst.threats, inst.threat_heights):
        top = zt if not np.isfinite(h) else tz + h
        cx, cy = tx + R * np.cos(th), ty + R * np.sin(th)
        for z in (tz, top):
            ax.plot(cx, cy, np.full_like(cx, z), color="red", lw=0.6, alpha=0.7)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z (abs)")


def plot_instance(inst: Instance, out: str | os.PathLike[str] | None = None, stride: int = 15) -> Any:
    """Terrain, threats and start/goal: a top view and a 3-D view."""
    plt = _plt()
    fig = plt.figure(figsize=(13, 5.5))
    ax1 = fig.add_subplot(1, 2, 1)
    _top(ax1, inst)
    ax1.set_title(f"{inst.id}: top view ({inst.n_threats} threats)")
    ax1.legend(loc="upper left", fontsize=8)
    ax2 = fig.add_subplot(1, 2, 2, projection="3d")
    _surface(ax2, inst, stride)
    ax2.set_title("3-D view")
    save(fig, out)
    return fig


def plot_paths(inst: Instance, paths: Sequence[np.ndarray] | np.ndarray, labels: Sequence[str] | None = None,
               out: str | os.PathLike[str] | None = None, title: str = "", history: np.ndarray | None = None,
               stride: int = 15) -> Any:
    """Paths (``(N, 3)`` absolute altitudes) over the terrain: top view, 3-D view and,
    when ``history`` ((k, 2) of nfev, best f) is given, the convergence curve."""
    plt = _plt()
    if isinstance(paths, np.ndarray) and paths.ndim == 2:
        paths = [paths]
    labels = list(labels) if labels else [f"path {i}" for i in range(len(paths))]
    ncol = 3 if history is not None else 2
    fig = plt.figure(figsize=(6.5 * ncol, 5.5))
    ax1 = fig.add_subplot(1, ncol, 1)
    _top(ax1, inst)
    ax2 = fig.add_subplot(1, ncol, 2, projection="3d")
    _surface(ax2, inst, stride)
    for P, lab in zip(paths, labels):
        ax1.plot(P[:, 0], P[:, 1], "-o", ms=3, lw=1.6, label=lab)
        ax2.plot(P[:, 0], P[:, 1], P[:, 2], "-o", ms=2, lw=1.8, label=lab)
    ax1.legend(loc="upper left", fontsize=8)
    ax1.set_title(title or f"{inst.id}: top view")
    ax2.set_title("3-D view (absolute altitude)")
    if history is not None:
        ax3 = fig.add_subplot(1, ncol, 3)
        _convergence(ax3, [history], labels[:1])
    save(fig, out)
    return fig


def _convergence(ax: Any, histories: Sequence[np.ndarray], labels: Sequence[str],
                 budgets: Sequence[int] | None = None) -> None:
    for k, (h, lab) in enumerate(zip(histories, labels)):
        h = np.asarray(h)
        if len(h):
            if budgets is not None and budgets[k] > h[-1, 0]:  # hold the best value to the full budget
                h = np.vstack([h, [budgets[k], h[-1, 1]]])
            ax.step(h[:, 0], h[:, 1], where="post", label=lab)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best cost")
    ax.set_title("convergence")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)


def plot_convergence(histories: Sequence[np.ndarray], labels: Sequence[str],
                     out: str | os.PathLike[str] | None = None, title: str = "",
                     budgets: Sequence[int] | None = None) -> Any:
    """Best-so-far curves ``(nfev, best f)`` of several runs (log-log), each drawn to its ``budgets`` entry."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 5))
    _convergence(ax, histories, labels, budgets)
    if title:
        ax.set_title(title)
    save(fig, out)
    return fig


def _styles(n: int) -> list[tuple[Any, str]]:
    plt = _plt()
    cmap = plt.get_cmap("tab20" if n > 10 else "tab10")
    dashes = ["-", "--", "-.", ":"]
    return [(cmap(k % cmap.N), dashes[(k // 10) % len(dashes)]) for k in range(n)]


def plot_fixed_budget(groups: Sequence[Any], out: str | os.PathLike[str] | None = None, title: str = "") -> Any:
    """Fixed-budget convergence: per panel (one :class:`uavcore.stats.anytime.AnytimeGroup` each) the
    median relative error over instances with the interquartile band, to the full budget.

    Infinite values are drawn on the hatched top strip labelled ``inf`` (never dropped).
    """
    plt = _plt()
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 4.6), squeeze=False, sharey=True)
    fin = [v for g in groups for v in np.concatenate([g.fb_q1.ravel(), g.fb_q3.ravel()]) if np.isfinite(v) and v > 0]
    lo = max(min(fin) if fin else 1e-4, 1e-6) / 2
    top = (max(fin) if fin else 1.0) * 3
    inf_y = top * 2.5
    for ax, g in zip(axes[0], groups):
        for (col, ls), m, med, a, b in zip(_styles(len(g.methods)), g.methods, g.fb_median, g.fb_q1, g.fb_q3):
            clip = lambda v: np.where(np.isinf(v), inf_y, np.maximum(v, lo))  # noqa: E731
            ax.plot(g.grid, clip(med), ls, color=col, lw=1.4, label=m, drawstyle="steps-post")
            ax.fill_between(g.grid, clip(a), clip(b), color=col, alpha=0.12, step="post", lw=0)
        ax.axhspan(top * 1.5, inf_y * 1.5, color="0.85", hatch="//", alpha=0.5, lw=0)
        ax.text(g.grid[0], inf_y, " inf (no finite cost yet)", va="center", fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(lo, inf_y * 1.5)
        ax.set_xlim(1, g.budget)
        ax.axvline(g.budget, color="k", lw=0.6)
        ax.set_title(f"DV = {g.dv}, B = {g.B}: {len(g.instances)} instances")
        ax.set_xlabel("evaluations (to the full budget 3 DV B)")
        ax.grid(True, which="both", alpha=0.25)
    axes[0][0].set_ylabel("relative error to the best final cost\n(median, quartile band over instances)")
    axes[0][-1].legend(fontsize=7, loc="lower left", ncol=2)
    if title:
        fig.suptitle(title)
    save(fig, out)
    return fig


def plot_ecdf(groups: Sequence[Any], out: str | os.PathLike[str] | None = None, title: str = "") -> Any:
    """Fixed-target ECDFs: fraction of (run, target) pairs reached by each evaluation count."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 4.6), squeeze=False, sharey=True)
    for ax, g in zip(axes[0], groups):
        for (col, ls), m, e in zip(_styles(len(g.methods)), g.methods, g.ecdf):
            ax.plot(g.grid, e, ls, color=col, lw=1.4, label=m, drawstyle="steps-post")
        ax.set_xscale("log")
        ax.set_xlim(1, g.budget)
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(f"DV = {g.dv}, B = {g.B}: {len(g.targets)} targets "
                     f"{g.targets[0]:g}..{g.targets[-1]:g}")
        ax.set_xlabel("evaluations")
        ax.grid(True, which="both", alpha=0.25)
    axes[0][0].set_ylabel("fraction of (run, target) pairs reached")
    axes[0][0].legend(fontsize=7, loc="upper left", ncol=2)
    if title:
        fig.suptitle(title)
    save(fig, out)
    return fig


def plot_cd_diagram(methods: Sequence[str], ranks: Sequence[float], cd: float, groups: Sequence[Sequence[int]],
                    out: str | os.PathLike[str] | None = None, title: str = "") -> Any:
    """Critical-difference diagram (Demsar 2006): average ranks on an axis, methods named left (better
    half) and right, a bar joining each group within ``cd`` (not significantly different)."""
    plt = _plt()
    k = len(methods)
    r = np.asarray(ranks, dtype=np.float64)
    order = list(np.argsort(r, kind="stable"))
    half = (k + 1) // 2
    fig, ax = plt.subplots(figsize=(9, 1.6 + 0.28 * half + 0.18 * len(groups)))
    ax.set_xlim(0.5, k + 0.5)
    ax.set_ylim(-(half + 1.5 + 0.25 * len(groups)), 1.6)
    ax.axis("off")
    ax.hlines(0, 1, k, color="k", lw=1)
    for t in range(1, k + 1):
        ax.vlines(t, 0, 0.12, color="k", lw=0.8)
        ax.text(t, 0.22, str(t), ha="center", fontsize=8)
    ax.plot([1, 1 + cd], [1.1, 1.1], color="k", lw=2)
    ax.text(1 + cd / 2, 1.25, f"CD = {cd:.2f}", ha="center", fontsize=8)
    for pos, j in enumerate(order):
        left = pos < half
        y = -(pos + 1 if left else k - pos) * 0.6 - 0.3
        xe = 0.55 if left else k + 0.45
        ax.plot([r[j], r[j], xe], [0, y, y], color="0.3", lw=0.8)
        ax.text(xe + (-0.03 if left else 0.03), y, f"{methods[j]} ({r[j]:.2f})", ha="right" if left else "left",
                va="center", fontsize=8)
    for gi, g in enumerate(groups):
        y = -0.15 - 0.18 * gi
        ax.plot([r[g[0]] - 0.03, r[g[-1]] + 0.03], [y, y], color="tab:red", lw=3, solid_capstyle="round")
    if title:
        ax.set_title(title, fontsize=9)
    save(fig, out)
    return fig


def plot_rank_intervals(methods: Sequence[str], ranks: Sequence[float], lo: Sequence[float], hi: Sequence[float],
                        cd: float | None = None, out: str | os.PathLike[str] | None = None, title: str = "") -> Any:
    """Mean ranks with their intervals, one line per method (best at the top), on the ``1 .. k`` axis;
    with ``cd`` a bar of that length (the critical difference) above the axis for scale."""
    plt = _plt()
    k = len(methods)
    r, a, b = (np.asarray(v, dtype=np.float64) for v in (ranks, lo, hi))
    order = list(np.argsort(r, kind="stable"))
    fig, ax = plt.subplots(figsize=(8, 1.2 + 0.32 * k))
    for pos, j in enumerate(order):
        ax.plot([a[j], b[j]], [pos, pos], color="tab:blue", lw=2.2, solid_capstyle="butt")
        ax.plot(r[j], pos, "o", color="k", ms=4)
    ax.set_yticks(range(k), [f"{methods[j]} ({r[j]:.2f}: {a[j]:.2f} .. {b[j]:.2f})" for j in order], fontsize=8)
    ax.set_ylim(k - 0.4, -1.2 if cd is not None else -0.6)
    ax.set_xlim(0.8, k + 0.2)
    ax.set_xticks(range(1, k + 1))
    ax.set_xlabel("mean rank (1 = best) with its interval")
    ax.grid(True, axis="x", alpha=0.3)
    if cd is not None and np.isfinite(cd):
        ax.plot([1, 1 + cd], [-0.85, -0.85], color="tab:red", lw=2)
        ax.text(1 + cd + 0.05, -0.85, f"CD = {cd:.2f}", va="center", fontsize=8, color="tab:red")
    if title:
        ax.set_title(title, fontsize=9)
    save(fig, out)
    return fig
