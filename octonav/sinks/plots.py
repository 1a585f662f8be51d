"""Figures like the paper's: the trajectory among obstacles (Fig. 18); a recording's path, grids."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from octonav.sinks.atomic import atomic_path
from planning import PlannerConfig
from planning.geometry import robot_circle_offsets

matplotlib.use("Agg")  # no display needed: figures go to files

SEEN_GRID_M = 0.01  # circles seen again within a centimetre are drawn once (a robot standing)


def _subplots(nrows: int = 1, ncols: int = 1, **options: Any) -> tuple[Figure, Any]:
    # `plt.subplots` without pyplot (~0.1-0.3 s to import, a figure manager per figure): the
    # same Figure, drawn by the same Agg canvas on `savefig`.
    figsize = options.pop("figsize", None)
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **options)


def distinct_circles(
    circles: NDArray[np.float64], grid: float = SEEN_GRID_M
) -> NDArray[np.float64]:
    """`(M, 3)` circles with repeats within `grid` (centre and radius) dropped, first kept."""
    if len(circles) < 2:
        return circles
    keys = np.round(circles[:, :3] / grid).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return circles[np.sort(first)]


def plot_trajectory(
    path_out: Path,
    path: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    target: tuple[float, float],
    yaw: float,
    config: PlannerConfig,
    *,
    title: str = "",
    detected: NDArray[np.float64] | None = None,
    reference: NDArray[np.float64] | None = None,
    status: str = "",
    reason: str = "",
) -> None:
    """Obstacles in red, the robot's two circles at each cycle in blue, the path in black;
    the walk's status and, when it stopped short, the reason written in the figure."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(6, 8))
    for x, y, r in obstacles[:, :3]:
        ax.add_patch(Circle((x, y), r, color="tab:red", alpha=0.35, lw=0))
        ax.add_patch(Circle((x, y), r, fill=False, color="tab:red", lw=1.2))
    if detected is not None:
        for x, y, r in detected[:, :3]:
            ax.add_patch(Circle((x, y), r, fill=False, color="tab:orange", lw=1.0, ls="--"))
        ax.plot([], [], color="tab:orange", ls="--", label="obstacles as perceived")
    offsets, radii = robot_circle_offsets(config, yaw)
    for px, py in path:
        for off, rad in zip(offsets, radii, strict=True):
            ax.add_patch(
                Circle(
                    (px + off.real, py + off.imag),
                    rad,
                    fill=False,
                    color="tab:blue",
                    lw=0.4,
                    alpha=0.5,
                )
            )
    ax.plot(path[:, 0], path[:, 1], "k.-", lw=1.5, label="robot path (plan cycles)")
    if reference is not None:
        ax.plot(reference[:, 0], reference[:, 1], "gx", ms=7, label="paper, Table 2")
    ax.plot(*target, marker="*", color="tab:green", ms=14, ls="none", label="target")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower right", fontsize=8)
    _status_note(ax, status, reason, path[-1] if len(path) else None)
    with atomic_path(path_out) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format=path_out.suffix.lstrip(".") or "png")
    plt.close(fig)


def plot_path(path: Path, results: list[Any], target: tuple[float, float] | None) -> None:
    """The robot's poses, each plan cycle's predicted path and the last obstacles (Fig. 18)."""
    from matplotlib.collections import EllipseCollection

    fig, ax = _subplots(figsize=(6, 6))
    cycles = [r for r in results if r.plan is not None]
    # Each cycle's circles once: a robot standing for a minute sees the same ones 600 times
    # (drawing them, and `loc="best"` weighing them for the legend, took seconds).
    seen = distinct_circles(
        np.vstack([np.zeros((0, 3))] + [r.obstacles_map[:, :3] for r in cycles])
    )
    for circles, alpha in ((seen, 0.15), (results[-1].obstacles_map[:, :3], 0.5)):
        # what each plan cycle saw, faint; the last frame's, stronger
        ax.add_collection(
            EllipseCollection(
                2 * circles[:, 2],
                2 * circles[:, 2],
                0.0,
                units="xy",
                offsets=circles[:, :2],
                offset_transform=ax.transData,
                facecolors="tab:red",
                alpha=alpha,
                linewidths=0,
            )
        )
    if len(seen):
        ax.update_datalim(np.r_[seen[:, :2] - seen[:, 2:], seen[:, :2] + seen[:, 2:]])
    poses = np.array([r.pose[:2] for r in results])
    ax.plot(poses[:, 0], poses[:, 1], "k.-", label="robot")
    for r in results:
        if r.plan is not None and len(r.plan.steps):
            line = np.vstack([r.pose[:2], r.plan.steps])
            ax.plot(line[:, 0], line[:, 1], "-", color="tab:blue", alpha=0.7)
    if target is not None:
        ax.plot(*target, "g*", markersize=14, label="target")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best")
    last = next((r.plan for r in reversed(results) if r.plan is not None), None)
    if last is not None:
        _status_note(ax, str(last.status), str(getattr(last, "reason", "") or ""), poses[-1])
    fig.savefig(path, dpi=100)


def status_text(status: str, reason: str) -> str:
    """The line a figure shows: `status: reason` (the reason wrapped), or just the status."""
    import textwrap

    if not status:
        return ""
    text = f"status: {status}"
    return text + ("\n" + textwrap.fill(reason, 60) if reason else "")


def _status_note(ax: Any, status: str, reason: str, where: NDArray[np.float64] | None) -> None:
    # Why the walk ended, in the figure: a stopped robot is otherwise just a dot.
    text = status_text(status, reason)
    if not text:
        return
    stopped = status not in ("reached", "ok", "walking")
    colour = "tab:red" if stopped else "tab:green"
    ax.text(0.02, 0.98, text, transform=ax.transAxes, va="top", ha="left", fontsize=8,
            color=colour, bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": colour},
            gid="status")  # fmt: skip
    if stopped and where is not None:
        ax.plot(where[0], where[1], marker="X", color="tab:red", ms=12, ls="none",
                label=f"stopped: {status}")  # fmt: skip


def plot_grids(path: Path, grids: list[tuple[float, Any]]) -> None:
    """Height-grid snapshots (mean height per cell) at the first plan cycles, one colour scale."""
    means = [np.asarray(grid.mean, dtype=float) for _, grid in grids]
    finite = np.concatenate([m[np.isfinite(m)] for m in means] + [np.zeros(1)])
    low, high = np.percentile(finite, [1, 99])
    fig, axes = _subplots(1, len(grids), figsize=(3.6 * len(grids) + 1, 3.6), squeeze=False)
    for ax, (t, grid), mean in zip(axes[0], grids, means, strict=True):
        extent = (grid.x_min, grid.x_min + mean.shape[0] * grid.resolution,
                  grid.y_min, grid.y_min + mean.shape[1] * grid.resolution)  # fmt: skip
        image = ax.imshow(mean.T, origin="lower", extent=extent, cmap="viridis", vmin=low,
                          vmax=high, interpolation="nearest")  # fmt: skip
        ax.set_title(f"t = {t:.2f} s", fontsize=9)
        ax.set_xlabel("x (m, base_link)", fontsize=8)
    axes[0][0].set_ylabel("y (m)", fontsize=8)
    fig.colorbar(image, ax=list(axes[0]), label="mean height (m)", shrink=0.8)
    fig.savefig(path, dpi=80)
