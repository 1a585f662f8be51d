"""Fixtures for the locomotion tests: the Octopus-III model from datasets/robots/octopus3.yaml."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# `pytest` (unlike `python -m pytest`) leaves the repository root off sys.path, and then
# `tests/locomotion` would shadow the `locomotion` package as a namespace package.
_REPO = str(Path(__file__).resolve().parents[2])
if _REPO not in sys.path:
    sys.path.insert(0, _REPO)
    sys.modules.pop("locomotion", None)

from locomotion import RobotModel  # noqa: E402


@pytest.fixture(scope="session")
def model() -> RobotModel:
    """The robot model built from the shipped YAML."""
    return RobotModel.from_yaml()
