"""Command-line input checked before use; errors once, on stderr, one line; stdout stays data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.sinks.strict_json import dumps, sanitise
from tests.octonav.test_plan_cli import pole_bag
from tests.perception import files

runner = CliRunner()


def _one_error(result, *words: str) -> None:  # noqa: ANN001
    """Exit 2, nothing on stdout, exactly one non-empty stderr line naming `words`."""
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error:") and all(w in lines[0] for w in words), lines[0]
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("target", [["nan", "6"], ["inf", "0"], ["0", "-inf"], ["1e9", "0"]])
def test_plan_target_must_be_finite(tmp_path: Path, target: list[str]) -> None:
    """The defect: `--target nan 6` was accepted and plan.jsonl held NaN (not JSON)."""
    bag = pole_bag(tmp_path / "a.bag", "ros1", frames=2)
    result = runner.invoke(
        app, ["plan", str(bag), "--target", *target, "--out", str(tmp_path / "o")]
    )
    _one_error(result, "--target")
    assert not (tmp_path / "o").exists()


def test_live_target_must_be_finite(tmp_path: Path) -> None:
    result = runner.invoke(app, ["live", "--velodyne", "udp://127.0.0.1:0", "--target", "nan", "6",
                                 "--out", str(tmp_path), "--quiet", "--duration", "1"])  # fmt: skip
    _one_error(result, "--target", "nan")


def test_depth_scale_must_be_positive(tmp_path: Path) -> None:
    scan = tmp_path / "a.bin"
    scan.write_bytes(files.kitti(files.cloud()))
    _one_error(runner.invoke(app, ["detect", str(scan), "--depth-scale", "-1000"]), "--depth-scale")


def test_pcd_without_ground_plans_stopped(tmp_path: Path) -> None:
    """The defect: `plan office.pcd --target 3 0` got no_ground and walked 0.75 m; now stopped."""
    cloud = tmp_path / "office.pcd"
    rng = np.random.default_rng(0)
    wall = np.column_stack([np.full(3000, 3.0), rng.uniform(-3, 3, 3000),
                            rng.uniform(0.5, 2.5, 3000), np.zeros(3000)])  # fmt: skip
    wall = wall.astype(np.float32)
    cloud.write_bytes(files.pcd(wall, "ascii"))
    result = runner.invoke(app, ["plan", str(cloud), "--target", "3", "0", "--config", "vlp16",
                                 "--out", str(tmp_path / "o"), "--no-bag"])  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["final_status"] == "stopped" and report["perception_stops"] == 1
    line = json.loads((tmp_path / "o" / "latest" / "plan.jsonl").read_text())
    assert line["status"] == "stopped" and line["distance_m"] == 0.0
    assert not (tmp_path / "o" / "latest" / "joints.csv").exists()  # nothing walked


def test_missing_input_error_printed_once(tmp_path: Path) -> None:
    """The defect: some errors were printed three times."""
    missing = tmp_path / "missing.bag"
    _one_error(runner.invoke(app, ["plan", str(missing), "--target", "1", "0"]), str(missing))
    _one_error(runner.invoke(app, ["detect", str(missing)]), str(missing))


def test_truth_json_list_and_missing_pose(tmp_path: Path) -> None:
    """The defects: a JSON-list truth was a traceback; a truth without pose scored recall 0."""
    pred = tmp_path / "pred.jsonl"
    pred.write_text(
        json.dumps({"stamp": 0.0, "obstacles": [{"x": 1.0, "y": 0.0, "r": 0.2}]}) + "\n"
    )
    listed = tmp_path / "list.truth.json"
    listed.write_text("[1, 2]")
    _one_error(runner.invoke(app, ["eval", "detections", str(pred), "--truth", str(listed)]),
               "list.truth.json", "JSON object")  # fmt: skip
    posed = tmp_path / "nopose.truth.json"
    posed.write_text(json.dumps({"frame": "map", "frames": [
        {"stamp": 0.0, "circles": [{"x": 1.0, "y": 0.0, "r": 0.2}]}]}))  # fmt: skip
    _one_error(runner.invoke(app, ["eval", "detections", str(pred), "--truth", str(posed)]),
               "frames[0]", "no pose")  # fmt: skip


def test_strict_json_never_writes_nan() -> None:
    record = {"a": float("nan"), "b": [1.0, float("inf")], "c": {"d": -float("inf")},
              "e": np.float64("nan")}  # fmt: skip
    text = dumps(record)
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "a_reason": "not a number", "b": [1.0, None],
                                "c": {"d": None, "d_reason": "-infinite"}, "e": None,
                                "e_reason": "not a number"}  # fmt: skip
    assert sanitise({"ok": 1.5}) == {"ok": 1.5}
