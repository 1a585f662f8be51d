"""Ground segmentation scored against SemanticKITTI labels under the Patchwork protocols."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from perception.evaluation import GROUND_CLASSES, precision_recall_f1

VEGETATION = 70
OUTLIERS = (0, 1)  # unlabeled, outlier
KITTI_SENSOR_HEIGHT_M = 1.73


@dataclass(frozen=True)
class GroundProtocol:
    """Which labelled points are ground, and which are left out of precision."""

    name: str
    ground_classes: tuple[int, ...]
    vegetation_below_m: float | None  # vegetation lower than this z (sensor frame, m) is ground
    ignored_classes: tuple[int, ...]  # predicted-ground points of these classes are not scored

    def describe(self) -> str:
        """The class lists in words, for reports."""
        veg = (
            f" + {VEGETATION} vegetation where z < {self.vegetation_below_m:.4f} m"
            if self.vegetation_below_m is not None
            else ""
        )
        return (
            f"ground = {list(self.ground_classes)}{veg}; "
            f"left out of precision: {list(self.ignored_classes)}"
        )

    def truth(
        self, semantic: NDArray[np.uint32], z: NDArray[np.float32]
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Per point: is it true ground, and is it ignored when predicted ground."""
        ground = np.isin(semantic, self.ground_classes)
        if self.vegetation_below_m is not None:
            ground |= (semantic == VEGETATION) & (z < self.vegetation_below_m)
        return ground, np.isin(semantic, self.ignored_classes) & ~ground


# LimHyungTae/patchwork include/patchwork/utils.hpp: calculate_precision_recall (Patchwork, RA-L
# 2021) counts low vegetation as ground; its _without_vegetation variant, used for Patchwork++
# (IROS 2022), neither rewards nor penalises vegetation.
PROTOCOLS = {
    "patchwork": GroundProtocol(
        "patchwork", GROUND_CLASSES, -0.75 * KITTI_SENSOR_HEIGHT_M, OUTLIERS
    ),
    "patchwork++": GroundProtocol("patchwork++", GROUND_CLASSES, None, (*OUTLIERS, VEGETATION)),
}


def ground_scores(
    predicted: NDArray[np.bool_],
    semantic: NDArray[np.uint32],
    z: NDArray[np.float32],
    protocol: GroundProtocol,
) -> dict[str, float]:
    """Point-wise precision, recall and F1 of predicted ground against the labels."""
    predicted = np.asarray(predicted, dtype=bool)
    if predicted.shape != semantic.shape:
        raise ValueError(f"{len(predicted)} predictions for {len(semantic)} labels")
    truth, ignored = protocol.truth(semantic, z)
    tp = int((predicted & truth).sum())
    fp = int((predicted & ~ignored).sum()) - tp  # predicted ground that counts, not ground
    fn = int(truth.sum()) - tp
    precision, recall, f1 = precision_recall_f1(tp, fp, fn)
    return {"precision": precision or 0.0, "recall": recall or 0.0, "f1": f1 or 0.0}


def protocol_block(
    protocol: GroundProtocol, frames: list[dict[str, float | str]], method: str
) -> dict[str, Any]:
    """`{"protocol", "classes", "method", "frames": [...], "mean": {...}}` for one protocol."""
    mean = {k: float(np.mean([f[k] for f in frames])) for k in ("precision", "recall", "f1")}
    return {
        "protocol": protocol.name,
        "classes": protocol.describe(),
        "method": method,
        "frames": frames,
        "mean": mean,
    }


def read_scan_and_labels(
    scan: Path, labels_dir: Path
) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """A KITTI `.bin` scan and its SemanticKITTI `.label` file (same stem)."""
    points = np.fromfile(scan, dtype="<f4").reshape(-1, 4)
    label_file = Path(labels_dir) / (Path(scan).stem + ".label")
    if not label_file.is_file():
        raise FileNotFoundError(f"{scan}: no labels at {label_file}")
    labels = np.fromfile(label_file, dtype="<u4")
    if len(labels) != len(points):
        raise ValueError(f"{label_file}: {len(labels)} labels for {len(points)} points")
    return points, labels


def scan_files(scans: Path) -> list[Path]:
    """A `.bin` file, or every `.bin` in a folder, sorted."""
    scans = Path(scans)
    files = [scans] if scans.is_file() else sorted(scans.glob("*.bin"))
    if not files:
        raise FileNotFoundError(f"{scans}: no KITTI .bin scans")
    return files
