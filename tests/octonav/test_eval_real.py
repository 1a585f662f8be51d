"""`octonav eval detections` and `eval ground` on the shared real KITTI / SemanticKITTI scans."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.evaluation.truth import load_truth

runner = CliRunner()


def detect_to(tmp_path: Path, scans: Path, name: str) -> Path:
    """Run `octonav detect` over a folder of scans into an obstacles.jsonl."""
    out = tmp_path / f"{name}.jsonl"
    result = runner.invoke(app, ["detect", str(scans), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def test_kitti_label_circles_match_the_readme_table(shared_data: Path) -> None:
    frames = {f.name: f for f in load_truth(shared_data / "kitti_object")}
    assert frames["000000"].kinds == ("Pedestrian",)
    assert np.allclose(frames["000000"].circles, [[8.74, -1.87, 0.65]], atol=0.01)
    assert np.allclose(
        frames["000002"].circles, [[8.83, -3.22, 1.40], [34.67, -3.16, 2.32]], atol=0.01
    )


def test_kitti_pedestrian_is_found(shared_data: Path, tmp_path: Path) -> None:
    pred = detect_to(tmp_path, shared_data / "kitti_object" / "velodyne", "kitti")
    report = tmp_path / "det.json"
    result = runner.invoke(
        app,
        ["eval", "detections", str(pred), "--truth", str(shared_data / "kitti_object"),
         "--classes", "Pedestrian", "--json", str(report), "--plots", str(tmp_path / "plots")],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    for key in ("precision", "recall", "f1", "centre_error_m", "radius_error_m", "by_range"):
        assert key in data
    assert data["tp"] == 1 and data["fn"] == 0 and data["recall"] == 1.0
    assert data["centre_error_m"]["mean"] < 0.3
    assert (tmp_path / "plots" / "error_vs_range.png").stat().st_size > 0


def test_semantickitti_poles_within_20_m_are_found(shared_data: Path, tmp_path: Path) -> None:
    root = shared_data / "semantickitti_seq00"
    pred = detect_to(tmp_path, root / "velodyne", "sk")
    report = tmp_path / "poles.json"
    result = runner.invoke(
        app,
        ["eval", "detections", str(pred), "--truth", str(root / "labels"), "--max-range", "20",
         "--json", str(report)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    # 17 pole/trunk instances within 20 m over the two scans; 14 matched when this was written,
    # a 15th lies inside a larger detected circle (merged with its neighbour).
    assert data["tp"] + data["fn"] == 17
    assert data["recall"] >= 0.8
    assert data["covered_rate"] >= data["recall"]
    assert data["centre_error_m"]["median"] < 0.2
    # The circles hold the poles' points and leave the road free (per frame and mean). Measured:
    # objects 95 % and 72 % (frame 000001 misses two poles outright), ground 3.2 % of which
    # 1.0 % lies beyond 0.1 m of any non-ground point (before walls hugged: 7.1 % and 4.4 %).
    cover = data["point_cover"]
    assert cover["object_covered"] >= 0.8 and cover["ground_covered_beyond_bulge"] <= 0.02
    assert cover["ground_covered"] <= 0.05
    for frame in data["per_frame"]:
        assert frame["object_covered"] >= 0.7 and frame["ground_covered_beyond_bulge"] <= 0.02
    assert "ground" in result.output and "objects" in result.output


def test_semantickitti_ground_scores(shared_data: Path, tmp_path: Path) -> None:
    root = shared_data / "semantickitti_seq00"
    report = tmp_path / "ground.json"
    result = runner.invoke(
        app,
        ["eval", "ground", str(root / "velodyne"), "--labels", str(root / "labels"),
         "--protocol", "both", "--peer", "patchworkpp", "--json", str(report)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "left out of precision" in result.output  # the class lists are stated
    blocks = {b["protocol"]: b for b in json.loads(report.read_text())}
    assert set(blocks) == {"patchwork", "patchwork++"}
    for block in blocks.values():
        assert [f["name"] for f in block["frames"]] == ["000000", "000001"]
        assert set(block["mean"]) == {"precision", "recall", "f1"}
        assert "patchworkpp" in block["peers"]
        assert block["peers"]["patchworkpp"]["mean"]["f1"] > 0.95
    assert blocks["patchwork++"]["mean"]["f1"] >= 0.97
    assert blocks["patchwork"]["mean"]["f1"] >= 0.94
    assert min(f["precision"] for f in blocks["patchwork++"]["frames"]) >= 0.95


def test_bad_inputs_are_clear_errors(shared_data: Path, tmp_path: Path) -> None:
    root = shared_data / "semantickitti_seq00"
    result = runner.invoke(
        app, ["eval", "ground", str(root / "velodyne"), "--labels", str(root / "labels"),
              "--peer", "nope"],
    )  # fmt: skip
    assert result.exit_code == 2 and "nope" in result.output
    empty = tmp_path / "empty"
    empty.mkdir()
    (tmp_path / "p.jsonl").write_text('{"stamp": 0, "source": "a.bin", "obstacles": []}\n')
    result = runner.invoke(
        app, ["eval", "detections", str(tmp_path / "p.jsonl"), "--truth", str(empty)]
    )
    assert result.exit_code == 2 and "not a truth.json" in result.output


@pytest.mark.parametrize("protocol", ["patchwork"])
def test_ground_single_protocol_json_layout(
    shared_data: Path, tmp_path: Path, protocol: str
) -> None:
    root = shared_data / "semantickitti_seq00"
    report = tmp_path / "g.json"
    result = runner.invoke(
        app,
        ["eval", "ground", str(root / "velodyne" / "000000.bin"), "--labels", str(root / "labels"),
         "--protocol", protocol, "--peer", "open3d", "--json", str(report)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    block = json.loads(report.read_text())
    assert block["protocol"] == protocol and len(block["frames"]) == 1
    assert {"name", "precision", "recall", "f1"} <= set(block["frames"][0])
    assert block["peers"]["open3d"]["time_ms"]["median"] > 0.0
