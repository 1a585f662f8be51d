"""The robot configuration file: planner and locomotion sections, validated."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict

from locomotion.config import LocomotionConfig
from pipeline.config import load_model, resolve_named
from planning.config import PlannerConfig

DEFAULT_ROBOT = "octopus3"


class RobotConfig(BaseModel):
    """One robot: its name, the §3 planner's parameters and the §4 mechanism."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    planner: PlannerConfig
    locomotion: LocomotionConfig | None = None


def load_robot(name_or_path: str | Path = DEFAULT_ROBOT) -> RobotConfig:
    """A robot config by name (`datasets/robots/<name>.yaml`) or by path."""
    return load_model(RobotConfig, resolve_named(name_or_path, "robots"))
