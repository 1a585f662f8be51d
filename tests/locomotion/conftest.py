"""Fixtures for the locomotion tests: the Octopus-III model from the shipped robot preset."""

from __future__ import annotations

import pytest

from locomotion import RobotModel
from octonav.config import load_robot


@pytest.fixture(scope="session")
def model() -> RobotModel:
    """The robot model built from the shipped YAML."""
    locomotion = load_robot().locomotion
    assert locomotion is not None
    return RobotModel.from_config(locomotion)
