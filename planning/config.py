"""The direction planner's parameters (paper §3), validated."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RobotCircle(_Frozen):
    """One envelope circle of the robot, in base_link (x forward, y left), metres."""

    x: float
    y: float
    r: float = Field(gt=0.0)


class NavigatorConfig(_Frozen):
    """What the navigator adds to the paper's greedy optimiser."""

    enabled: bool = True
    stuck_cycles: int = Field(default=2, ge=1)
    progress_m: float = Field(default=0.10, gt=0.0)
    circling_cycles: int = Field(default=12, ge=2)
    route_resolution_m: float = Field(default=0.1, gt=0.0)
    route_margin_m: float = Field(default=0.10, ge=0.0)
    lookahead_m: float = Field(default=1.5, gt=0.0)
    route_candidates_deg: float = Field(default=15.0, gt=0.0, le=90.0)
    # When the straight line to the target is blocked and the route around is longer than
    # this many times the distance, the greedy optimiser is walking into a trap: route at once
    # (0 = only when stuck).
    detour_ratio: float = Field(default=1.25, ge=0.0)
    # Cycles the robot must be able to stand after a walk with every mover kept beyond d_min
    # (constant velocity): 1 lets a mover faster than its sidestep corner it along its lane.
    mover_stand_cycles: int = Field(default=2, ge=1)


class PlannerConfig(_Frozen):
    """Robot envelope, walking capability and the objective's parameters (eqs. 1–6)."""

    robot_circles: list[RobotCircle] = Field(min_length=1)
    walking_capability: list[tuple[float, float]] = Field(min_length=2)
    d_min: float = Field(default=0.05, ge=0.0)
    d_max: float = Field(default=0.20, gt=0.0)
    n_t: int = Field(default=15, ge=1)
    cycle_s: float = Field(default=2.5, gt=0.0)
    candidates_deg: list[float] = Field(min_length=1)
    include_target_direction: bool = True
    penalty: Literal["graded", "printed"] = "graded"
    direction_term: Literal["dot", "printed"] = "dot"
    target_tolerance_m: float = Field(default=0.10, gt=0.0)
    navigator: NavigatorConfig = NavigatorConfig()

    @field_validator("walking_capability")
    @classmethod
    def _capability_is_a_table(cls, table: list[tuple[float, float]]) -> list[tuple[float, float]]:
        angles = [a for a, _ in table]
        if any(not 0.0 <= a <= 180.0 for a in angles):
            raise ValueError("directions must lie in [0, 180] degrees (paper convention)")
        if any(b <= a for a, b in zip(angles, angles[1:], strict=False)):
            raise ValueError("directions must be strictly increasing")
        if angles[0] != 0.0 or angles[-1] != 180.0:
            raise ValueError("the table must cover 0 to 180 degrees")
        if any(m <= 0.0 for _, m in table):
            raise ValueError("distances per plan cycle must be positive")
        return table

    @field_validator("candidates_deg")
    @classmethod
    def _candidates_in_range(cls, candidates: list[float]) -> list[float]:
        if any(not 0.0 <= c < 360.0 for c in candidates):
            raise ValueError("candidate directions must lie in [0, 360) degrees (paper convention)")
        return candidates

    @model_validator(mode="after")
    def _distances_ordered(self) -> PlannerConfig:
        if self.d_min >= self.d_max:
            raise ValueError(f"d_min ({self.d_min}) must be smaller than d_max ({self.d_max})")
        return self
