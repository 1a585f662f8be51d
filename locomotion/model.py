"""Octopus-III's robot model: body, leg frames, workspace annulus, parallel-leg geometry, limits."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import NDArray

from locomotion.config import LEG_NAMES, LocomotionConfig
from locomotion.gait import GaitTable

Array = NDArray[np.float64]


def _leg_frame(yaw: float) -> Array:
    """base_link <- L rotation: x_L points down, z_L outward along `yaw`, y_L = z_L x x_L."""
    x_l = np.array([0.0, 0.0, -1.0])
    z_l = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    y_l = np.cross(z_l, x_l)
    return np.column_stack([x_l, y_l, z_l])


@dataclass(frozen=True, eq=False)
class RobotModel:
    """Arrays describing the robot; leg order FRF, FLF, MRF, MLF, RRF, RLF throughout."""

    config: LocomotionConfig
    leg_names: tuple[str, ...]
    hips: Array  # (6, 3) U1 centres in base_link, m (z = 0: base_link sits at the hip plane)
    leg_frames: Array  # (6, 3, 3) base_link <- L rotations
    neutral_feet: Array  # (6, 2) neutral footholds in base_link, m
    cog_xy: Array  # (2,) CoG projection in base_link, m
    hip_height_m: float
    omega_min_m: float
    omega_max_m: float
    u2_l: Array
    u3_l: Array
    s2_f: Array
    s3_f: Array
    strokes: Array  # (3, 2) [min, max] of p1, p2, p3, m
    max_speed_m_s: float
    gait: GaitTable
    step_time_s: float
    lift_height_m: float
    stability_margin_m: float
    rate_hz: float
    foothold_reference: str

    def __repr__(self) -> str:
        return f"RobotModel({self.config.gait.name} gait, {len(self.leg_names)} legs)"

    @classmethod
    def from_config(cls, cfg: LocomotionConfig) -> RobotModel:
        """Build the model from a validated `locomotion:` section."""
        yaws = np.radians([cfg.legs[name].yaw_deg for name in LEG_NAMES])
        hips_xy = np.array([cfg.legs[name].hip_xy for name in LEG_NAMES], dtype=float)
        outward = np.column_stack([np.cos(yaws), np.sin(yaws)])
        mech = cfg.mechanism
        return cls(
            config=cfg,
            leg_names=LEG_NAMES,
            hips=np.column_stack([hips_xy, np.zeros(6)]),
            leg_frames=np.stack([_leg_frame(y) for y in yaws]),
            neutral_feet=hips_xy + cfg.workspace.neutral_radius_m * outward,
            cog_xy=np.array(cfg.cog_xy_m, dtype=float),
            hip_height_m=cfg.hip_height_m,
            omega_min_m=cfg.workspace.omega_min_m,
            omega_max_m=cfg.workspace.omega_max_m,
            u2_l=np.array(mech.u2_l, dtype=float),
            u3_l=np.array(mech.u3_l, dtype=float),
            s2_f=np.array(mech.s2_f, dtype=float),
            s3_f=np.array(mech.s3_f, dtype=float),
            strokes=np.array([[s.min, s.max] for s in (mech.p1, mech.p2, mech.p3)]),
            max_speed_m_s=mech.max_speed_m_s,
            gait=GaitTable.from_phases(cfg.gait.swing, LEG_NAMES, name=cfg.gait.name),
            step_time_s=cfg.gait.step_time_s,
            lift_height_m=cfg.gait.lift_height_m,
            stability_margin_m=cfg.gait.stability_margin_m,
            rate_hz=cfg.gait.rate_hz,
            foothold_reference=cfg.gait.foothold_reference,
        )

    @classmethod
    def from_yaml(cls, path: Path | str) -> RobotModel:
        """Read a robot YAML's `locomotion:` section (raises pydantic's ValidationError if bad)."""
        data = yaml.safe_load(Path(path).read_text())
        return cls.from_config(LocomotionConfig.model_validate(data["locomotion"]))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 18 joint names `FRF_p1, FRF_p2, FRF_p3, FLF_p1, ...`."""
        return tuple(f"{leg}_p{j}" for leg in self.leg_names for j in (1, 2, 3))

    def feet_in_leg_frames(self, feet_b: Array) -> Array:
        """Feet (..., 6, 3) in base_link -> (..., 6, 3) in their leg frames L."""
        rel = np.moveaxis(feet_b - self.hips, -2, 0)  # (6, ..., 3)
        shape = rel.shape
        local = np.matmul(rel.reshape(6, -1, 3), self.leg_frames)  # rows times base<-L = L coords
        return np.moveaxis(local.reshape(shape), 0, -2)

    def feet_from_leg_frames(self, feet_l: Array) -> Array:
        """Feet (..., 6, 3) in their leg frames -> base_link."""
        return np.einsum("lij,...lj->...li", self.leg_frames, feet_l) + self.hips

    def feet_span(self) -> tuple[float, float]:
        """Fore-aft and lateral extent of the neutral footholds, m."""
        ext = self.neutral_feet.max(axis=0) - self.neutral_feet.min(axis=0)
        return float(ext[0]), float(ext[1])
