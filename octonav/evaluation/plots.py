"""Evaluation figures: detection error against range, a frame's detections over the truth,
ground F1 per method, each planner's path in a sample world."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # figures go to files
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from octonav.sinks.atomic import atomic_path  # noqa: E402

COLOURS = {"paper": "tab:blue", "vfh+": "tab:orange", "apf": "tab:green", "ftg": "tab:red"}


def _save(fig: Any, out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_error_vs_range(
    out: Path, ranges: NDArray[np.float64], centre: NDArray[np.float64],
    radius: NDArray[np.float64],
) -> Path:  # fmt: skip
    """Centre and radius error (m) of every matched pair against the truth's range (m)."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.scatter(ranges, centre, s=14, label="centre error")
    ax.scatter(ranges, radius, s=14, marker="x", label="|radius error|")
    ax.set_xlabel("range from the sensor (m)")
    ax.set_ylabel("error (m)")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, out)


def plot_frame(
    out: Path, detections: NDArray[np.float64], truth: NDArray[np.float64],
    pairs: NDArray[np.int64], *, title: str = "", extent_m: float = 25.0,
) -> Path:  # fmt: skip
    """One frame seen from above: true circles (green), detections (matched blue, others red)."""
    fig, ax = plt.subplots(figsize=(6, 6))
    matched = set(pairs[:, 0].tolist())
    for x, y, r in truth:
        ax.add_patch(Circle((x, y), r, fill=False, color="tab:green", lw=2))
    for k, (x, y, r) in enumerate(detections):
        colour = "tab:blue" if k in matched else "tab:red"
        ax.add_patch(Circle((x, y), r, fill=False, color=colour, lw=1))
    ax.plot([0], [0], "k^", label="sensor")
    ax.plot([], [], color="tab:green", label="truth")
    ax.plot([], [], color="tab:blue", label="matched detection")
    ax.plot([], [], color="tab:red", label="unmatched detection")
    ax.set_xlim(-extent_m, extent_m)
    ax.set_ylim(-extent_m, extent_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, forward)")
    ax.set_ylabel("y (m, left)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out)


def plot_ground_f1(out: Path, blocks: Sequence[dict[str, Any]]) -> Path:
    """Mean F1 per method and protocol, as bars."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    labels = [f"{b['method']}\n{b['protocol']}" for b in blocks]
    ax.bar(range(len(blocks)), [b["mean"]["f1"] for b in blocks], color="tab:blue")
    ax.set_xticks(range(len(blocks)), labels, fontsize=7)
    ax.set_ylim(0.8, 1.0)
    ax.set_ylabel("mean F1")
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, out)


def plot_planner_paths(
    out: Path, obstacles: NDArray[np.float64], start: tuple[float, float],
    target: tuple[float, float], paths: dict[str, NDArray[np.float64]], *, title: str = "",
) -> Path:  # fmt: skip
    """Each planner's walked path among the world's circles (map frame)."""
    fig, ax = plt.subplots(figsize=(5, 7))
    for x, y, r in obstacles[:, :3]:
        ax.add_patch(Circle((x, y), r, color="0.6"))
    for name, path in paths.items():
        ax.plot(path[:, 0], path[:, 1], color=COLOURS.get(name), lw=1.5, label=name)
    ax.plot(*start, "ko", label="start")
    ax.plot(*target, "k*", ms=12, label="target")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out)
