"""Detection matching and figures on small hand-computed cases; truth readers on small files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from octonav.evaluation.detections import evaluate_detections, read_predictions
from octonav.evaluation.ground import PROTOCOLS, ground_scores
from octonav.evaluation.matching import detection_report, error_summary, match_frame, prf
from octonav.evaluation.planner_runs import Run
from octonav.evaluation.truth import fit_circle, read_sim_truth, semantickitti_pole_truth

TRUTH = np.array([[2.0, 0.0, 0.3], [0.0, 6.0, 0.5], [-12.0, 0.0, 0.2]])


def test_false_positive_missed_and_duplicate() -> None:
    # Two good detections of truths 0 and 1, a duplicate of truth 0 (0.2 m off), and a false
    # positive far from everything; truth 2 is missed.
    det = np.array([[2.1, 0.0, 0.35], [0.0, 6.3, 0.4], [2.2, 0.0, 0.3], [5.0, 5.0, 0.2]])
    m = match_frame(det, TRUTH, gate_m=0.5)
    assert sorted(map(tuple, m.pairs.tolist())) == [(0, 0), (1, 1)]
    assert m.false_positives.tolist() == [2, 3]
    assert m.missed.tolist() == [2]
    assert m.covered.tolist() == [True, True, False]
    assert np.allclose(sorted(m.centre_error_m), [0.1, 0.3])
    assert np.allclose(sorted(m.radius_error_m), [0.05, 0.1])
    r = detection_report([m], gate_m=0.5, range_bins_m=(0.0, 5.0, 10.0, 20.0))
    assert (r["tp"], r["fp"], r["fn"]) == (2, 2, 1)
    assert r["precision"] == pytest.approx(0.5)
    assert r["recall"] == pytest.approx(2 / 3)
    assert r["f1"] == pytest.approx(2 * 0.5 * (2 / 3) / (0.5 + 2 / 3))
    assert r["centre_error_m"]["mean"] == pytest.approx(0.2)
    assert r["centre_error_m"]["median"] == pytest.approx(0.2)
    assert r["centre_error_m"]["p95"] == pytest.approx(0.1 + 0.95 * 0.2)
    near, mid, far = r["by_range"]
    # 0–5 m: truth 0 matched; the duplicate (2.2 m) is a false positive there.
    assert (near["tp"], near["fp"], near["fn"]) == (1, 1, 0)
    # 5–10 m: truth 1 matched (6 m); the false positive at 7.07 m.
    assert (mid["tp"], mid["fp"], mid["fn"]) == (1, 1, 0)
    assert (far["tp"], far["fp"], far["fn"]) == (0, 0, 1)


def test_the_gate_and_the_optimal_assignment() -> None:
    truth = np.array([[0.0, 0.0, 0.2], [1.0, 0.0, 0.2]])
    # Greedy nearest-first would pair det 0 (at 0.55) with truth 1 (0.45 away) and leave
    # truth 0 unmatched; the optimal assignment matches both.
    det = np.array([[0.55, 0.0, 0.2], [1.4, 0.0, 0.2]])
    m = match_frame(det, truth, gate_m=0.6)
    assert sorted(map(tuple, m.pairs.tolist())) == [(0, 0), (1, 1)]
    m = match_frame(det, truth, gate_m=0.3)  # now only nothing is close enough
    assert len(m.pairs) == 0 and len(m.false_positives) == 2 and len(m.missed) == 2


def test_empty_frames() -> None:
    m = match_frame(np.zeros((0, 3)), TRUTH)
    assert len(m.pairs) == 0 and m.missed.tolist() == [0, 1, 2]
    m = match_frame(TRUTH, np.zeros((0, 3)))
    assert m.false_positives.tolist() == [0, 1, 2]
    assert prf(0, 0, 0)["precision"] is None
    assert error_summary(np.zeros(0))["mean"] is None


def test_predictions_pair_with_truth_json(tmp_path: Path) -> None:
    truth = {"frames": [{"stamp": 0.0, "obstacles": [{"x": 2.0, "y": 0.0, "r": 0.3}]},
                        {"stamp": 0.1, "obstacles": [{"x": 2.0, "y": 1.0, "r": 0.3}]}]}  # fmt: skip
    (tmp_path / "truth.json").write_text(json.dumps(truth))
    lines = [{"stamp": s, "source": "sim.bag", "topic": "/points", "frame_id": "base_link",
              "obstacles": obs} for s, obs in ((0.1, [{"x": 2.05, "y": 1.0, "r": 0.25}]),
                                                (0.0, []))]  # fmt: skip
    (tmp_path / "obstacles.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    report, _ = evaluate_detections(
        read_predictions(tmp_path / "obstacles.jsonl"), read_sim_truth(tmp_path / "truth.json")
    )
    assert (report["tp"], report["fp"], report["fn"]) == (1, 0, 1)
    assert report["centre_error_m"]["mean"] == pytest.approx(0.05)


def test_map_frame_truth_moves_with_the_pose(tmp_path: Path) -> None:
    truth = {"obstacles": [{"x": 3.0, "y": 4.0, "r": 0.2}],
             "frames": [{"stamp": 0.0, "pose": [1.0, 4.0, np.pi / 2]}]}  # fmt: skip
    (tmp_path / "truth.json").write_text(json.dumps(truth))
    (frame,) = read_sim_truth(tmp_path / "truth.json")
    # 2 m to the robot's right, robot facing +y: base_link (0, −2).
    assert np.allclose(frame.circles, [[0.0, -2.0, 0.2]], atol=1e-9)


def test_fit_circle_on_a_visible_arc() -> None:
    a = np.linspace(-np.pi / 2, np.pi / 2, 30) + np.pi  # the side facing the sensor at origin
    xy = np.c_[5.0 + 0.2 * np.cos(a), 1.0 + 0.2 * np.sin(a)]
    x, y, r = fit_circle(xy)
    assert (x, y, r) == pytest.approx((5.0, 1.0, 0.2), abs=1e-6)


def test_pole_instances_split_by_distance() -> None:
    rng = np.random.default_rng(0)
    pole_a = np.c_[rng.normal(4.0, 0.03, (40, 2)), rng.uniform(-1, 1, 40)]
    pole_b = np.c_[rng.normal(-3.0, 0.03, (40, 2)), rng.uniform(-1, 1, 40)]
    road = np.c_[rng.uniform(-9, 9, (100, 2)), np.full(100, -1.7)]
    points = np.vstack([pole_a, pole_b, road]).astype(np.float32)
    labels = np.r_[np.full(80, 80), np.full(100, 40)].astype(np.uint32)
    truth = semantickitti_pole_truth(points, labels)
    assert len(truth.circles) == 2
    assert np.allclose(np.sort(truth.circles[:, 0]), [-3.0, 4.0], atol=0.05)


def test_ground_protocols_by_hand() -> None:
    # 4 road points, 2 vegetation (one low), 2 buildings, 1 unlabelled.
    semantic = np.array([40, 40, 40, 40, 70, 70, 50, 50, 0], dtype=np.uint32)
    z = np.array([-1.7, -1.7, -1.7, -1.7, -1.6, -0.5, 0.0, 0.0, -1.7], dtype=np.float32)
    predicted = np.array([1, 1, 1, 0, 1, 0, 1, 0, 1], dtype=bool)
    pw = ground_scores(predicted, semantic, z, PROTOCOLS["patchwork"])
    # truth = 4 road + low vegetation = 5; TP = 3 road + 1 veg = 4; predicted 6, of which the
    # unlabelled one is left out: 5 scored
    assert pw["precision"] == pytest.approx(4 / 5) and pw["recall"] == pytest.approx(4 / 5)
    pp = ground_scores(predicted, semantic, z, PROTOCOLS["patchwork++"])
    # truth = 4 road; TP = 3; scored = 3 road + 1 building (vegetation, unlabelled left out)
    assert pp["precision"] == pytest.approx(3 / 4) and pp["recall"] == pytest.approx(3 / 4)


def test_barn_score() -> None:
    path = np.array([[0.0, 0.0], [0.0, 6.0]])
    run = Run("paper", "w", "k", "reached", False, path, 40.0, 0.1, [0.1], 6.0)
    ot = 6.0 / 0.3  # 20 s
    assert run.barn_score == pytest.approx(ot / 40.0)  # AT inside [2·OT, 8·OT]
    fast = Run("paper", "w", "k", "reached", False, path, 20.0, 0.1, [0.1], 6.0)
    assert fast.barn_score == pytest.approx(0.5)  # clipped at 2·OT
    hit = Run("paper", "w", "k", "reached", True, path, 40.0, -0.1, [0.1], 6.0)
    assert hit.barn_score == 0.0 and not hit.success
