"""Scenario files: start, target, obstacles of several shapes, perception mode."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

from octonav.config import ConfigError, load_scenario_file

PerceptionMode = Literal["ideal", "kinect", "vlp16"]


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Cylinder(_Frozen):
    """A vertical cylinder (the paper's circle obstacle); moves on a line at (vx, vy) m/s."""

    shape: Literal["cylinder"] = "cylinder"
    x: float
    y: float
    r: float = Field(gt=0.0)
    vx: float = 0.0
    vy: float = 0.0
    height: float = Field(default=1.0, gt=0.0)

    def circles_at(self, t: float) -> NDArray[np.float64]:
        """Its circle `(1, 5)` at time t."""
        return np.array([[self.x + self.vx * t, self.y + self.vy * t, self.r, self.vx, self.vy]])


class Box(_Frozen):
    """A box of size l × w × h, centred at x, y, turned by yaw_deg."""

    shape: Literal["box"]
    x: float
    y: float
    yaw_deg: float = 0.0
    size: tuple[float, float, float]

    @model_validator(mode="after")
    def _positive_size(self) -> Box:
        if min(self.size) <= 0.0:
            raise ValueError("size: every dimension must be positive")
        return self

    def circles_at(self, t: float) -> NDArray[np.float64]:
        """A chain of circles enveloping the box's footprint."""
        length, width, _ = self.size
        yaw = np.radians(self.yaw_deg)
        axis = np.array([np.cos(yaw), np.sin(yaw)])
        if width > length:
            length, width = width, length
            axis = np.array([-axis[1], axis[0]])
        return _chain(np.array([self.x, self.y]), axis, length, width)


class Wall(_Frozen):
    """A straight wall from start to end."""

    shape: Literal["wall"]
    start: tuple[float, float]
    end: tuple[float, float]
    thickness: float = Field(default=0.1, gt=0.0)
    height: float = Field(default=1.0, gt=0.0)

    @model_validator(mode="after")
    def _has_length(self) -> Wall:
        if self.start == self.end:
            raise ValueError("end: a wall needs distinct start and end points")
        return self

    def circles_at(self, t: float) -> NDArray[np.float64]:
        """A chain of circles enveloping the wall's footprint."""
        a, b = np.array(self.start), np.array(self.end)
        length = float(np.hypot(*(b - a)))
        return _chain((a + b) / 2.0, (b - a) / length, length, self.thickness)


def _chain(
    centre: NDArray[np.float64], axis: NDArray[np.float64], length: float, width: float
) -> NDArray[np.float64]:
    """Circles along `axis` that together cover a length × width rectangle."""
    n = max(1, int(np.ceil(length / max(width, 0.2))))
    pitch = length / n
    radius = float(np.hypot(pitch / 2.0, width / 2.0))
    offsets = (np.arange(n) - (n - 1) / 2.0) * pitch
    xy = centre[None, :] + offsets[:, None] * axis[None, :]
    return np.column_stack([xy, np.full(n, radius), np.zeros(n), np.zeros(n)])


def _shape_of(value: object) -> str:
    if isinstance(value, dict):
        return str(value.get("shape", "cylinder"))
    return str(getattr(value, "shape", "cylinder"))


Obstacle = Annotated[
    Annotated[Cylinder, Tag("cylinder")]
    | Annotated[Box, Tag("box")]
    | Annotated[Wall, Tag("wall")],
    Discriminator(_shape_of),
]


class Scenario(_Frozen):
    """A walk: start and heading, target, obstacles in the map frame, how they are perceived."""

    name: str
    start: tuple[float, float] = (0.0, 0.0)
    yaw_deg: float = 90.0
    target: tuple[float, float]
    obstacles: list[Obstacle] = []
    perception: PerceptionMode = "ideal"
    max_cycles: int = Field(default=100, ge=1)
    ground: Literal["flat", "sloped", "rough"] = "flat"
    slope_deg: float = 0.0
    description: str = ""
    reference_path: list[tuple[float, float]] | None = None  # a recorded path to compare with

    @property
    def yaw(self) -> float:
        """Robot heading in the map (radians)."""
        return float(np.radians(self.yaw_deg))

    def circles_at(self, t: float = 0.0) -> NDArray[np.float64]:
        """Every obstacle as map-frame circles `(M, 5)`: x, y, r, vx, vy (ideal perception)."""
        if not self.obstacles:
            return np.zeros((0, 5))
        return np.vstack([o.circles_at(t) for o in self.obstacles])


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A scenario by preset name (`experiment1` … shipped with octonav) or by path."""
    return load_scenario_file(name_or_path, Scenario)


__all__ = ["Box", "ConfigError", "Cylinder", "Scenario", "Wall", "load_scenario"]
