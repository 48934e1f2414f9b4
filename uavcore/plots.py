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

__all__ = ["plot_instance", "plot_paths", "plot_convergence", "save"]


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


def _convergence(ax: Any, histories: Sequence[np.ndarray], labels: Sequence[str]) -> None:
    for h, lab in zip(histories, labels):
        h = np.asarray(h)
        if len(h):
            ax.step(h[:, 0], h[:, 1], where="post", label=lab)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best cost")
    ax.set_title("convergence")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)


def plot_convergence(histories: Sequence[np.ndarray], labels: Sequence[str],
                     out: str | os.PathLike[str] | None = None, title: str = "") -> Any:
    """Best-so-far curves ``(nfev, best f)`` of several runs (log-log)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 5))
    _convergence(ax, histories, labels)
    if title:
        ax.set_title(title)
    save(fig, out)
    return fig
