"""The robot config model (planner + mechanism): apart from octonav.config, whose sensor loading
(`octonav detect`) then starts without importing the planner and locomotion packages."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from locomotion.config import LocomotionConfig
from planning.config import PlannerConfig


class RobotConfig(BaseModel):
    """One robot: its name, the §3 planner's parameters and the §4 mechanism."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    planner: PlannerConfig
    locomotion: LocomotionConfig | None = None


__all__ = ["RobotConfig"]
