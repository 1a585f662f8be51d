"""Fixtures for the locomotion tests: the Octopus-III model from datasets/robots/octopus3.yaml."""

from __future__ import annotations

import pytest

from locomotion import RobotModel


@pytest.fixture(scope="session")
def model() -> RobotModel:
    """The robot model built from the shipped YAML."""
    return RobotModel.from_yaml()
