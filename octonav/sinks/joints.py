"""Joint sinks: the 18 prismatic lengths as CSV and as a figure like the paper's Fig. 19."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from octonav.sinks.atomic import atomic_path


def _checked(times: ArrayLike, joints: ArrayLike, names: Sequence[str]) -> tuple[np.ndarray, ...]:
    """Times (T,) and joints (T, J) as arrays whose shapes agree with the J names."""
    t = np.asarray(times, dtype=float)
    q = np.asarray(joints, dtype=float)
    if t.ndim != 1 or q.ndim != 2 or q.shape != (t.size, len(names)):
        raise ValueError(f"joints must be (T, {len(names)}) for T = {t.size} times, got {q.shape}")
    return t, q


def write_joints_csv(
    path: Path | str, times: ArrayLike, joints: ArrayLike, names: Sequence[str]
) -> Path:
    """Write `time_s, FRF_p1, FRF_p2, ...` (s, then metres) atomically; returns the path."""
    t, q = _checked(times, joints, names)
    target = Path(path)
    with atomic_path(target) as tmp:
        np.savetxt(
            tmp,
            np.column_stack([t, q]),
            delimiter=",",
            header=",".join(["time_s", *names]),
            comments="",
            fmt=["%.3f"] + ["%.6f"] * len(names),
        )
    return target


def plot_joints(
    path: Path | str,
    times: ArrayLike,
    joints: ArrayLike,
    names: Sequence[str],
    *,
    title: str = "Control inputs: the 18 prismatic joint lengths",
) -> Path:
    """Six panels (one per leg), three lengths each, against time, as in the paper's Fig. 19."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, q = _checked(times, joints, names)
    legs = list(dict.fromkeys(name.split("_")[0] for name in names))
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True, squeeze=False)
    for ax, leg in zip(axes.ravel(), legs, strict=False):
        for j, name in enumerate(names):
            if name.split("_")[0] == leg:
                ax.plot(t, q[:, j] * 1000.0, lw=1.0, label=name.split("_", 1)[1])
        ax.set_title(leg, fontsize=10)
        ax.set_ylabel("length (mm)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    target = Path(path)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format=target.suffix.lstrip(".") or "png", dpi=120)
    plt.close(fig)
    return target
