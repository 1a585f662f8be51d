"""`eval detections` on a simulated recording agrees with the closed loop's perception block."""

from __future__ import annotations

import json
from pathlib import Path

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
    # Every detection is a real obstacle; the ones in view are found with the accuracy the
    # demo's summary.json reports for the same sensor (centre within 5 cm, radius within 5 cm).
    assert figures["precision"] == 1.0
    assert figures["centre_error_m"]["median"] <= 0.05
    assert figures["radius_error_m"]["median"] <= 0.05
    demo = tmp_path / "demo"
    assert runner.invoke(app, ["demo", "--out", str(demo)]).exit_code == 0
    block = json.loads((demo / "summary.json").read_text())["perception"]
    assert abs(block["centre_error_m"]["median"] - figures["centre_error_m"]["median"]) <= 0.02
    assert abs(block["radius_error_m"]["median"] - figures["radius_error_m"]["median"]) <= 0.03
