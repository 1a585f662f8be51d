"""Figures like the paper's: the trajectory among obstacles (Fig. 18)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed: figures go to files
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from octonav.sinks.atomic import atomic_path  # noqa: E402
from planning import PlannerConfig  # noqa: E402
from planning.geometry import robot_circle_offsets  # noqa: E402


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
) -> None:
    """Obstacles in red, the robot's two circles at each cycle in blue, the path in black."""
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
    with atomic_path(path_out) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format=path_out.suffix.lstrip(".") or "png")
    plt.close(fig)
