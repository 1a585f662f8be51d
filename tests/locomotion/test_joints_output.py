"""octonav/sinks/joints.py: joints.csv columns and values, joints.png, atomic writes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from locomotion import RobotModel, initial_state, walk_cycle
from octonav.sinks.joints import plot_joints, write_joints_csv


def test_csv_and_plot(model: RobotModel, tmp_path: Path) -> None:
    motion = walk_cycle(model, initial_state(model), math.radians(30.0), 0.3)
    csv = write_joints_csv(tmp_path / "joints.csv", motion.times, motion.joints, motion.joint_names)
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:4] == ["time_s", "FRF_p1", "FRF_p2", "FRF_p3"] and len(header) == 19
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (len(motion.times), 19)
    assert np.allclose(data[:, 0], motion.times, atol=5e-4)
    assert np.allclose(data[:, 1:], motion.joints, atol=1e-6)
    png = plot_joints(tmp_path / "joints.png", motion.times, motion.joints, motion.joint_names)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["joints.csv", "joints.png"]


def test_shape_mismatch_leaves_no_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"joints must be \(T, 18\)"):
        write_joints_csv(tmp_path / "joints.csv", np.zeros(5), np.zeros((5, 17)), ["a"] * 18)
    assert not any(tmp_path.iterdir())
