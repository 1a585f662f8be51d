"""The robot configuration file: planner and locomotion sections, validated."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict

from locomotion.config import LocomotionConfig
from pipeline.config import ConfigError, load_model, resolve_named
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


def with_derived_capability(robot: RobotConfig) -> RobotConfig:
    """The robot with the planner's |w(θ)| derived from its locomotion model (issue 4, item 7)."""
    from locomotion import RobotModel, derive_capability

    if robot.locomotion is None:
        raise ConfigError(f"robot '{robot.name}': no locomotion section to derive |w(θ)| from")
    degrees, metres = derive_capability(RobotModel.from_config(robot.locomotion))
    table = [(float(d), float(m)) for d, m in zip(degrees, metres, strict=True)]
    planner = robot.planner.model_validate(
        robot.planner.model_dump() | {"walking_capability": table}
    )
    return robot.model_copy(update={"planner": planner})
