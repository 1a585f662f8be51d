"""Per-frame matching of detected circles to true ones, and the detection figures over frames."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from perception.evaluation import precision_recall_f1
from perception.matching import match_centres

DEFAULT_GATE_M = 0.5
DEFAULT_RANGE_BINS_M = (0.0, 5.0, 10.0, 20.0, 40.0, 80.0)


@dataclass(frozen=True)
class FrameMatch:
    """One frame's assignment: matched index pairs, unmatched detections and truths."""

    pairs: NDArray[np.int64]  # (K, 2): detection index, truth index
    false_positives: NDArray[np.int64]  # detection indices left unmatched
    missed: NDArray[np.int64]  # truth indices left unmatched
    centre_error_m: NDArray[np.float64]  # (K,) centre distance of each pair
    radius_error_m: NDArray[np.float64]  # (K,) |r_detected − r_true| of each pair
    truth_range_m: NDArray[np.float64]  # (T,) range of every true circle from the sensor
    detection_range_m: NDArray[np.float64]  # (D,) range of every detected circle
    covered: NDArray[np.bool_]  # (T,) matched, or its disc lies inside a detection's (+ 0.1 m)


def match_frame(
    detections: NDArray[np.float64],
    truth: NDArray[np.float64],
    *,
    gate_m: float = DEFAULT_GATE_M,
    origin: tuple[float, float] = (0.0, 0.0),
) -> FrameMatch:
    """Hungarian assignment on centre distance; pairs farther apart than `gate_m` are not matches.

    A second detection of an already matched truth (a duplicate) stays unmatched and counts as a
    false positive. `origin` is the sensor's position, for ranges.
    """
    det = np.asarray(detections, dtype=np.float64).reshape(-1, 3)
    tru = np.asarray(truth, dtype=np.float64).reshape(-1, 3)
    match = match_centres(det, tru, gate_m)
    dist = match.centre_distance_m  # (m) detections × truths
    pairs = match.pairs
    rows, cols = pairs[:, 0], pairs[:, 1]
    ox, oy = origin
    inside = (dist + tru[None, :, 2] <= det[:, None, 2] + 0.1).any(axis=0) if dist.size else False
    covered = np.zeros(len(tru), dtype=bool) | inside
    covered[cols] = True
    return FrameMatch(
        pairs=pairs,
        false_positives=np.setdiff1d(np.arange(len(det)), rows).astype(np.int64),
        missed=np.setdiff1d(np.arange(len(tru)), cols).astype(np.int64),
        centre_error_m=dist[rows, cols] if dist.size else np.zeros(0),
        radius_error_m=np.abs(det[rows, 2] - tru[cols, 2]),
        truth_range_m=np.hypot(tru[:, 0] - ox, tru[:, 1] - oy),
        detection_range_m=np.hypot(det[:, 0] - ox, det[:, 1] - oy),
        covered=covered,
    )


def error_summary(errors: NDArray[np.float64]) -> dict[str, float | int | None]:
    """Mean, median and 95th percentile of errors (m); None when there is none."""
    e = np.asarray(errors, dtype=np.float64)
    if len(e) == 0:
        return {"n": 0, "mean": None, "median": None, "p95": None}
    return {
        "n": int(len(e)),
        "mean": float(e.mean()),
        "median": float(np.median(e)),
        "p95": float(np.percentile(e, 95)),
    }


def prf(tp: int, fp: int, fn: int) -> dict[str, float | int | None]:
    """Precision, recall and F1 from counts (None where undefined: 0/0)."""
    precision, recall, f1 = precision_recall_f1(tp, fp, fn)
    return {"tp": tp, "fp": fp, "fn": fn, "precision": precision, "recall": recall, "f1": f1}


def _in_bin(ranges: NDArray[np.float64], lo: float, hi: float) -> NDArray[np.bool_]:
    return (ranges >= lo) & (ranges < hi)


def detection_report(
    matches: Sequence[FrameMatch],
    *,
    gate_m: float = DEFAULT_GATE_M,
    range_bins_m: Sequence[float] = DEFAULT_RANGE_BINS_M,
) -> dict[str, object]:
    """Precision, recall, F1, centre and radius errors over frames, overall and by range.

    `covered_rate`: true circles matched or lying inside a detected circle (what a planner
    avoids even when the centres are far apart). In a range bin, a true circle counts by its
    own range (matched → TP, else FN) and an unmatched detection by its own range (FP); a
    pair's errors go to its truth's bin.
    """
    tp = sum(len(m.pairs) for m in matches)
    fp = sum(len(m.false_positives) for m in matches)
    fn = sum(len(m.missed) for m in matches)
    centre = np.concatenate([m.centre_error_m for m in matches] or [np.zeros(0)])
    radius = np.concatenate([m.radius_error_m for m in matches] or [np.zeros(0)])
    pair_range = np.concatenate([m.truth_range_m[m.pairs[:, 1]] for m in matches] or [np.zeros(0)])
    missed_range = np.concatenate([m.truth_range_m[m.missed] for m in matches] or [np.zeros(0)])
    fp_range = np.concatenate(
        [m.detection_range_m[m.false_positives] for m in matches] or [np.zeros(0)]
    )
    by_range = []
    for lo, hi in zip(range_bins_m[:-1], range_bins_m[1:], strict=True):
        hit = _in_bin(pair_range, lo, hi)
        row: dict[str, object] = {"range_m": [float(lo), float(hi)]}
        row.update(
            prf(int(hit.sum()), int(_in_bin(fp_range, lo, hi).sum()),
                int(_in_bin(missed_range, lo, hi).sum()))
        )  # fmt: skip
        row["centre_error_m"] = error_summary(centre[hit])
        row["radius_error_m"] = error_summary(radius[hit])
        by_range.append(row)
    out: dict[str, object] = {"frames": len(matches), "gate_m": gate_m}
    out.update(prf(tp, fp, fn))
    truths = sum(len(m.covered) for m in matches)
    out["covered_rate"] = sum(int(m.covered.sum()) for m in matches) / truths if truths else None
    out["centre_error_m"] = error_summary(centre)
    out["radius_error_m"] = error_summary(radius)
    out["by_range"] = by_range
    return out
