"""Ground-segmentation scores on SemanticKITTI labels under the Patchwork / Patchwork++ protocols.

Both follow `include/common.hpp` of url-kaist/Ground-Segmentation-Benchmark:
- "patchwork" (`calculate_precision_recall`): ground = road 40, parking 44, sidewalk 48,
  other-ground 49, lane-marking 60, terrain 72, and vegetation 70 below z = −¾ · 1.73 m in the
  LiDAR frame; unlabeled 0 and outlier 1 never count as false positives.
- "patchwork++" (`calculate_precision_recall_without_vegetation`, the Patchwork++ paper's
  table): the same classes without vegetation, and vegetation points are left out entirely.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Literal

import numpy as np

from perception.errors import PerceptionError

GROUND_CLASSES = (40, 44, 48, 49, 60, 72)  # road, parking, sidewalk, other-ground, marking, terrain
VEGETATION = 70
OUTLIER_CLASSES = (0, 1)
VEGETATION_Z_M = -0.75 * 1.73  # Patchwork: low vegetation counts as ground (LiDAR frame, m)

Protocol = Literal["patchwork", "patchwork++"]


def precision_recall_f1(
    tp: int, fp: int, fn: int
) -> tuple[float | None, float | None, float | None]:
    """Precision, recall and F1 from confusion counts; None where a ratio is 0/0."""
    precision = tp / (tp + fp) if tp + fp else None
    recall = tp / (tp + fn) if tp + fn else None
    if precision is None or recall is None or precision + recall == 0.0:
        f1 = 0.0 if (precision == 0.0 or recall == 0.0) else None
    else:
        f1 = 2.0 * precision * recall / (precision + recall)
    return precision, recall, f1


@dataclass(frozen=True)
class GroundScore:
    """Precision, recall and F1 of ground labels, with the confusion counts."""

    precision: float
    recall: float
    f1: float
    tp: int
    fp: int
    fn: int


def ground_score(
    predicted_ground: np.ndarray,
    semantic: np.ndarray,
    z: np.ndarray,
    *,
    protocol: Protocol = "patchwork++",
) -> GroundScore:
    """Score a boolean per-point ground prediction against SemanticKITTI semantic classes."""
    predicted = np.asarray(predicted_ground, dtype=bool)
    semantic = np.asarray(semantic).astype(np.int64) & 0xFFFF
    if not (len(predicted) == len(semantic) == len(z)):
        raise PerceptionError(
            f"ground_score: {len(predicted)} predictions, {len(semantic)} labels, {len(z)} z"
        )
    truth = np.isin(semantic, GROUND_CLASSES)
    scored = ~np.isin(semantic, OUTLIER_CLASSES)
    vegetation = semantic == VEGETATION
    if protocol == "patchwork":
        truth |= vegetation & (np.asarray(z) < VEGETATION_Z_M)
    elif protocol == "patchwork++":
        scored &= ~vegetation
    else:
        raise PerceptionError(f"unknown protocol '{protocol}' (patchwork, patchwork++)")
    tp = int((predicted & truth & scored).sum())
    fp = int((predicted & ~truth & scored).sum())
    fn = int((~predicted & truth & scored).sum())
    precision, recall, f1 = precision_recall_f1(tp, fp, fn)
    return GroundScore(precision or 0.0, recall or 0.0, f1 or 0.0, tp, fp, fn)


def read_semantic_labels(path: str | os.PathLike[str], *, count: int | None = None) -> np.ndarray:
    """SemanticKITTI `.label` file → `(N,)` semantic class ids (lower 16 bits)."""
    from pathlib import Path

    file = Path(path)
    if not file.is_file():
        raise PerceptionError(f"{file}: no such file")
    if file.stat().st_size % 4:
        raise PerceptionError(f"{file}: size is not a whole number of uint32 labels")
    labels = np.fromfile(file, dtype="<u4") & 0xFFFF
    if count is not None and len(labels) != count:
        raise PerceptionError(f"{file}: {len(labels)} labels for {count} points")
    return labels.astype(np.uint16)
