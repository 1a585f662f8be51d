"""`eval detections`: pair obstacles.jsonl frames with ground-truth frames, match, report."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from octonav.evaluation.cover import mean_cover, point_cover
from octonav.evaluation.matching import (
    DEFAULT_GATE_M,
    DEFAULT_RANGE_BINS_M,
    FrameMatch,
    detection_report,
    match_frame,
)
from octonav.evaluation.truth import FrameTruth, TruthError

DEFAULT_BULGE_M = 0.1  # circles.max_bulge_m's default: ground this near an obstacle may be covered
ROUNDING_M = 2e-4  # obstacles.jsonl rounds x, y, r to 0.1 mm: a covered point may seem just out


@dataclass(frozen=True)
class PredictedFrame:
    """One obstacles.jsonl line: its name (the source's stem or the stamp) and circles."""

    name: str
    stamp: float
    circles: NDArray[np.float64]


def read_predictions(path: Path) -> list[PredictedFrame]:
    """obstacles.jsonl lines `{"stamp", "source", "obstacles": [{x, y, r}], ...}`."""
    frames = []
    for n, line in enumerate(Path(path).read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            circles = np.array(
                [[o["x"], o["y"], o["r"]] for o in rec["obstacles"]], dtype=np.float64
            ).reshape(-1, 3)
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise TruthError(f"{path}:{n}: not an obstacles line ({exc})") from None
        source = str(rec.get("source", ""))
        multi = rec.get("topic") or Path(source).suffix in (".pcap", ".bag", ".mcap", ".db3")
        name = Path(source).stem if source and not multi else str(rec.get("stamp", n - 1))
        frames.append(PredictedFrame(name, float(rec.get("stamp", n - 1)), circles))
    if not frames:
        raise TruthError(f"{path}: no obstacles line")
    return frames


def pair_frames(
    predicted: Sequence[PredictedFrame], truth: Sequence[FrameTruth]
) -> list[tuple[PredictedFrame, FrameTruth]]:
    """Pair by name (KITTI stems), else by stamp, else in order when the counts agree."""
    by_name = {t.name: t for t in truth}
    if all(p.name in by_name for p in predicted):
        return [(p, by_name[p.name]) for p in predicted]
    by_stamp = {}
    for t in truth:
        try:
            by_stamp[round(float(t.name), 6)] = t
        except ValueError:
            break
    if len(by_stamp) == len(truth) and all(round(p.stamp, 6) in by_stamp for p in predicted):
        return [(p, by_stamp[round(p.stamp, 6)]) for p in predicted]
    if len(predicted) == len(truth):
        return list(zip(predicted, truth, strict=True))
    names = ", ".join(sorted(by_name)[:5])
    raise TruthError(
        f"cannot pair {len(predicted)} predicted frames with {len(truth)} truth frames "
        f"(truth names: {names}...)"
    )


def evaluate_detections(
    predicted: Sequence[PredictedFrame],
    truth: Sequence[FrameTruth],
    *,
    gate_m: float = DEFAULT_GATE_M,
    range_bins_m: Sequence[float] = DEFAULT_RANGE_BINS_M,
    bulge_m: float = DEFAULT_BULGE_M,
) -> tuple[dict[str, object], list[tuple[PredictedFrame, FrameTruth, FrameMatch]]]:
    """The report (see `detection_report`) plus per-frame figures, and each frame's match.

    Detections outside the region the truth labels (KITTI: the camera's view; a range limit)
    are left out before matching: there, nothing is known to be true or false. Where the truth
    has labelled points (SemanticKITTI), each frame also gets the share of ground points inside
    circles (all, and beyond `bulge_m` of every non-ground point) and of the true objects'
    points inside circles; `point_cover` holds their means (None without labelled points).
    """
    rows = []
    frames = []
    covers = []
    for pred, tru in pair_frames(predicted, truth):
        seen = pred.circles[tru.covers(pred.circles[:, :2])]
        m = match_frame(seen, tru.circles, gate_m=gate_m)
        rows.append((PredictedFrame(pred.name, pred.stamp, seen), tru, m))
        cover = point_cover(pred.circles, tru.ground_xy, tru.object_xy, bulge_m=bulge_m,
                            obstacle_xy=tru.obstacle_xy, tolerance=ROUNDING_M)  # fmt: skip
        covers.append(cover)
        frames.append(
            {"name": tru.name, "truth": len(tru.circles), "detections": len(seen),
             "tp": len(m.pairs), "fp": len(m.false_positives), "fn": len(m.missed),
             "missed": [tru.kinds[i] if tru.kinds else "obstacle" for i in m.missed],
             **cover.as_dict()}
        )  # fmt: skip
    report = detection_report([r[2] for r in rows], gate_m=gate_m, range_bins_m=range_bins_m)
    report["point_cover"] = {**mean_cover(covers), "bulge_m": bulge_m}
    report["per_frame"] = frames
    return report, rows
