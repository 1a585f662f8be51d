"""`eval detections` on a simulated recording against the simulator's own truth, by hand."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from octonav.cli import app

SAMPLES = Path(__file__).resolve().parents[2] / "datasets" / "samples"
runner = CliRunner()


def test_detect_then_eval_on_the_kinect_sample(tmp_path: Path) -> None:
    bag = SAMPLES / "experiment1-kinect.bag"
    pred = tmp_path / "pred.jsonl"
    result = runner.invoke(
        app,
        ["detect", str(bag), "--topic", "/camera/depth/image_raw", "--config", "kinect-v1",
         "--out", str(pred)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    report = tmp_path / "eval.json"
    truth = SAMPLES / "experiment1-kinect.truth.json"
    result = runner.invoke(
        app, ["eval", "detections", str(pred), "--truth", str(truth), "--json", str(report)]
    )
    assert result.exit_code == 0, result.output
    figures = json.loads(report.read_text())
    # The expectation, computed here from the simulator's truth.json, not by a second matcher:
    # each detection (base_link) moved into the map by its frame's true pose, then its nearest
    # true cylinder (the four are metres apart, so nearest is the one-to-one match).
    truth = json.loads(truth.read_text())["frames"]
    frames = [json.loads(line) for line in pred.read_text().splitlines()]
    assert len(frames) == len(truth)
    centre, radius = [], []
    for frame, true in zip(frames, truth, strict=True):
        assert frame["stamp"] == pytest.approx(true["stamp"])
        pose = true["pose"]
        c, s_ = np.cos(pose["yaw"]), np.sin(pose["yaw"])
        cylinders = np.array([[o["x"], o["y"], o["r"]] for o in true["obstacles"]])
        for o in frame["obstacles"]:
            x = pose["x"] + c * o["x"] - s_ * o["y"]
            y = pose["y"] + s_ * o["x"] + c * o["y"]
            gap = np.hypot(cylinders[:, 0] - x, cylinders[:, 1] - y)
            centre.append(gap.min())
            radius.append(abs(o["r"] - cylinders[gap.argmin(), 2]))
    assert len(centre) == figures["tp"] + figures["fp"] and figures["tp"] > 0
    # Precision 1: every detection is within the 0.5 m gate of a real cylinder.
    assert figures["precision"] == 1.0 and max(centre) <= 0.5
    assert figures["centre_error_m"]["median"] == pytest.approx(np.median(centre), abs=1e-6)
    assert figures["radius_error_m"]["median"] == pytest.approx(np.median(radius), abs=1e-6)
    # The accuracy the sensor allows: the grid's 5 cm cell for the centre; the radius grows to
    # cover every point, so one cell plus 3 sigma of the depth noise at 4 m (3 * 1.425e-3 * 16).
    assert np.median(centre) <= 0.05
    assert np.median(radius) <= 0.05 + 3 * 1.425e-3 * 4.0**2
