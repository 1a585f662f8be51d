"""The `locomotion:` section of a robot YAML: mechanism, workspace, gait and limits (pydantic)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

LEG_NAMES: tuple[str, ...] = ("FRF", "FLF", "MRF", "MLF", "RRF", "RLF")

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Stroke(_Frozen):
    """Length range of one prismatic joint, metres."""

    min: float = Field(gt=0.0)
    max: float = Field(gt=0.0)

    @model_validator(mode="after")
    def _ordered(self) -> Stroke:
        if self.min >= self.max:
            raise ValueError(f"min ({self.min}) must be below max ({self.max})")
        return self


class LegMount(_Frozen):
    """Where a leg's U1 joint sits on the body (base_link, metres) and where its leg points."""

    hip_xy: Vec2
    yaw_deg: float = Field(ge=-180.0, le=180.0)


class Mechanism(_Frozen):
    """The parallel leg U1P1 + U2P2S2 + U3P3S3 (identical for all six legs)."""

    # U2, U3 on the body, in the leg frame L (x down along the neutral leg, z outward), metres.
    u2_l: Vec3
    u3_l: Vec3
    # S2, S3 on the leg link, in the foot frame F of eq. (19) (origin at the foot, x along the leg).
    s2_f: Vec3
    s3_f: Vec3
    p1: Stroke
    p2: Stroke
    p3: Stroke
    max_speed_m_s: float = Field(gt=0.0)  # ball-screw actuator speed limit


class Workspace(_Frozen):
    """Horizontal foot workspace annulus around each leg frame, eqs. (10)-(12), metres."""

    omega_min_m: float = Field(ge=0.0)
    omega_max_m: float = Field(gt=0.0)
    neutral_radius_m: float = Field(gt=0.0)

    @model_validator(mode="after")
    def _ordered(self) -> Workspace:
        if self.omega_min_m >= self.omega_max_m:
            raise ValueError(
                f"omega_min_m ({self.omega_min_m}) must be below omega_max_m ({self.omega_max_m})"
            )
        if not self.omega_min_m < self.neutral_radius_m < self.omega_max_m:
            raise ValueError(
                "neutral_radius_m must lie strictly between omega_min_m and omega_max_m"
            )
        return self


class GaitConfig(_Frozen):
    """Declarative gait table: each leg's swing interval as phases of the gait cycle in [0, 1]."""

    name: str = "tripod"
    swing: dict[str, Vec2]
    step_time_s: float = Field(gt=0.0)  # T_S: one walking stage (WS-I or WS-II)
    lift_height_m: float = Field(gt=0.0)  # semi-ellipse height of the swing foot
    stability_margin_m: float = Field(ge=0.0)  # delta_S, eqs. (9) and (15)
    foothold_reference: Literal["neutral", "start"] = "neutral"
    rate_hz: float = Field(default=1000.0, gt=0.0)  # the robot's 1 ms control cycle

    @field_validator("swing")
    @classmethod
    def _phases(cls, value: dict[str, Vec2]) -> dict[str, Vec2]:
        if set(value) != set(LEG_NAMES):
            raise ValueError(f"needs exactly the legs {', '.join(LEG_NAMES)}")
        for leg, (start, end) in value.items():
            if not 0.0 <= start < end <= 1.0:
                raise ValueError(f"{leg}: swing phases must satisfy 0 <= start < end <= 1")
        return value


class LocomotionConfig(_Frozen):
    """Octopus-III's locomotion model (paper §2 and §4); dimensions are estimates."""

    mass_kg: float = Field(gt=0.0)
    hip_height_m: float = Field(gt=0.0)  # U1 joint centres above the ground while walking
    cog_xy_m: Vec2 = (0.0, 0.0)  # centre of gravity in base_link (its vertical projection)
    legs: dict[str, LegMount]
    mechanism: Mechanism
    workspace: Workspace
    gait: GaitConfig

    @field_validator("legs")
    @classmethod
    def _six_legs(cls, value: dict[str, LegMount]) -> dict[str, LegMount]:
        if set(value) != set(LEG_NAMES):
            raise ValueError(f"needs exactly the legs {', '.join(LEG_NAMES)}")
        return value
