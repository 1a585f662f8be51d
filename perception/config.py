"""Validated perception configuration (pydantic), read from a sensor YAML file."""

from __future__ import annotations

from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from perception.errors import PerceptionError

# body axes (x forward, y left, z up) <- camera optical axes (x right, y down, z forward)
BODY_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MountConfig(_Frozen):
    """Sensor pose in base_link: translation (m) and roll/pitch/yaw (deg, fixed axes x-y-z)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    optical_frame: bool = Field(
        False, description="input points use camera optical axes (x right, y down, z forward)"
    )

    def matrix(self) -> np.ndarray:
        """4×4 transform base_link ← sensor (points in the sensor's data frame)."""
        roll, pitch, yaw = np.radians(self.rpy_deg)
        cr, sr, cp, sp, cy, sy = (
            np.cos(roll),
            np.sin(roll),
            np.cos(pitch),
            np.sin(pitch),
            np.cos(yaw),
            np.sin(yaw),
        )
        rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        rotation = rz @ ry @ rx
        if self.optical_frame:
            rotation = rotation @ BODY_FROM_OPTICAL
        out = np.eye(4)
        out[:3, :3] = rotation
        out[:3, 3] = self.xyz
        return out


class RangeConfig(_Frozen):
    """Valid sensor range (m): depth along the optical axis for images, distance for LiDAR."""

    min_m: float = Field(0.0, ge=0.0)
    max_m: float = Field(100.0, gt=0.0)

    @model_validator(mode="after")
    def _ordered(self) -> RangeConfig:
        if self.min_m >= self.max_m:
            raise ValueError(f"min_m ({self.min_m}) must be < max_m ({self.max_m})")
        return self


class DepthConfig(_Frozen):
    """Depth-image decoding: raw units per metre for integer images (Kinect mm: 1000, TUM: 5000)."""

    depth_scale: float = Field(1000.0, gt=0.0)
    stride: int = Field(
        1, ge=1, le=8, description="grid statistics from every stride-th pixel (labels: all)"
    )


class GridConfig(_Frozen):
    """The robot-centred 2.5D height grid: cell size and extent in base_link (m)."""

    resolution_m: float = Field(0.1, gt=0.0)
    x_range_m: tuple[float, float] = (-10.0, 10.0)
    y_range_m: tuple[float, float] = (-10.0, 10.0)
    max_cells: int = Field(4_000_000, gt=0)

    @model_validator(mode="after")
    def _extent(self) -> GridConfig:
        for key, (lo, hi) in (("x_range_m", self.x_range_m), ("y_range_m", self.y_range_m)):
            if lo >= hi:
                raise ValueError(f"{key}: lower bound {lo} must be < upper bound {hi}")
        nx = (self.x_range_m[1] - self.x_range_m[0]) / self.resolution_m
        ny = (self.y_range_m[1] - self.y_range_m[0]) / self.resolution_m
        if nx * ny > self.max_cells:
            raise ValueError(f"resolution_m: {nx:.0f}×{ny:.0f} cells exceed max_cells")
        return self


class GroundConfig(_Frozen):
    """RANSAC ground plane and the local ground-height refinement.

    Planes are searched within `search_tilt_deg` and `height_tolerance_m`, wide enough to see
    a floor that a wrong mount tilts or shifts; the one found is the ground only within
    `max_tilt_deg` and `max_height_m` of the mount's floor (else status `no_ground`).
    """

    distance_threshold_m: float = Field(0.08, gt=0.0, description="plane inlier band (m)")
    obstacle_cell_threshold_m: float | None = Field(
        None, gt=0.0, description="tighter ground band in obstacle cells (wall bases); null = same"
    )
    hypotheses: int = Field(
        64, ge=1, description="RANSAC planes in the first batch (drawn and scored at once)"
    )
    confidence: float = Field(
        0.999, gt=0.0, lt=1.0, description="batches follow until P(an all-ground triple) ≥ this"
    )
    max_hypotheses: int = Field(2048, ge=1, description="cap on the planes drawn in all")
    sample_points: int = Field(2048, ge=16, description="points scored per hypothesis")
    max_tilt_deg: float = Field(
        5.0, gt=0.0, le=90.0, description="the ground's normal within this of base_link +z"
    )
    max_height_m: float | None = Field(
        0.15, gt=0.0, description="|ground z at the feet - expected_height_m| within this (m)"
    )
    search_tilt_deg: float = Field(
        30.0, gt=0.0, lt=90.0, description="planes fitted up to this tilt (walls never)"
    )
    expected_height_m: float | None = Field(0.0, description="ground z under base_link (m)")
    height_tolerance_m: float | None = Field(
        0.5, gt=0.0, description="planes fitted within this of expected_height_m (m); null = any"
    )
    min_inlier_fraction: float = Field(0.05, gt=0.0, lt=1.0)
    fallback_to_expected: bool = Field(
        True, description="no plane found: obstacles from expected_height_m (status no_ground)"
    )
    refine_iterations: int = Field(2, ge=0)
    local_window_m: float = Field(
        0.0, ge=0.0, description="terrain-following window (m); 0 = a single plane"
    )
    max_slope_deg: float = Field(20.0, gt=0.0, lt=90.0, description="terrain slope allowed")
    terrain_passes: int = Field(2, ge=1, le=2, description="terrain smoothing passes")
    local_planes: bool = Field(
        False, description="terrain following: a least-squares plane per cell (LiDAR)"
    )
    fit_band_m: float = Field(0.2, gt=0.0, description="points within this fit the cell planes")
    follow_cell_minimum: bool = Field(
        False, description="terrain following: ground-like cells take their own lowest z"
    )
    seed: int = 0


class ObstacleConfig(_Frozen):
    """Which cells are obstacles and which clusters are kept."""

    min_height_m: float = Field(0.1, gt=0.0, description="above ground to be an obstacle (m)")
    max_height_m: float = Field(1.5, gt=0.0, description="overhang limit above ground (m)")
    min_points_per_cell: int = Field(2, ge=1)
    min_cluster_cells: int = Field(3, ge=1)
    connectivity: Literal[4, 8] = 8

    @model_validator(mode="after")
    def _band(self) -> ObstacleConfig:
        if self.min_height_m >= self.max_height_m:
            raise ValueError(f"min_height_m ({self.min_height_m}) must be < max_height_m")
        return self


class CircleConfig(_Frozen):
    """Circle envelopes: arc fit for compact clusters, chains for elongated ones."""

    fit: Literal["taubin", "enclosing"] = "taubin"
    max_radius_m: float = Field(0.6, gt=0.0, description="larger clusters become chains")
    margin_m: float = Field(0.0, ge=0.0, description="added to every radius (m)")
    subcells: int = Field(
        1, ge=1, le=8, description="arc samples per cell side (LiDAR grids: 4; dense depth: 1)"
    )
    max_arc_radius_ratio: float = Field(
        1.5, gt=1.0, description="arc fit rejected beyond ratio × bounding radius"
    )


class PerceptionConfig(_Frozen):
    """Everything `perception.detect` needs for one sensor set-up."""

    name: str = "custom"
    mount: MountConfig = MountConfig()
    range: RangeConfig = RangeConfig()
    depth: DepthConfig = DepthConfig()
    grid: GridConfig = GridConfig()
    ground: GroundConfig = GroundConfig()
    obstacles: ObstacleConfig = ObstacleConfig()
    circles: CircleConfig = CircleConfig()

    @property
    def extrinsic(self) -> np.ndarray:
        """4×4 base_link ← sensor."""
        return self.mount.matrix()

    def with_updates(self, **sections: dict[str, Any]) -> PerceptionConfig:
        """A copy with some section fields replaced, validated: `with_updates(grid={...})`."""
        data = self.model_dump()
        for key, values in sections.items():
            if key not in data:
                raise PerceptionError(f"config: unknown section '{key}'")
            data[key] = {**data[key], **values} if isinstance(values, dict) else values
        return config_from_dict(data, source=f"{self.name} (updated)")


def format_validation_error(error: ValidationError, source: str) -> str:
    """One line per problem: `file: key.path: message`."""
    lines = []
    for item in error.errors():
        key = ".".join(str(part) for part in item["loc"]) or "<root>"
        lines.append(f"{source}: {key}: {item['msg']}")
    return "\n".join(lines)


def config_from_dict(data: Any, *, source: str = "<dict>") -> PerceptionConfig:
    """Validate a mapping; errors name the source and the key."""
    try:
        return PerceptionConfig.model_validate(data)
    except ValidationError as exc:
        raise PerceptionError(format_validation_error(exc, source)) from None


def read_yaml_mapping(entry: Path | Traversable, *, label: str | None = None) -> dict[str, Any]:
    """A YAML file's top-level mapping; a missing file, bad YAML or a non-mapping names the file.

    A sensor file may wrap its keys in one `perception:` section; it is unwrapped.
    """
    label = label or str(entry)
    if not entry.is_file():
        raise PerceptionError(f"{label}: no such file")
    try:
        data = yaml.safe_load(entry.read_text())
    except yaml.YAMLError as exc:
        raise PerceptionError(f"{label}: not valid YAML: {exc}") from None
    if isinstance(data, dict) and "perception" in data and len(data) == 1:
        data = data["perception"]
    if not isinstance(data, dict):
        raise PerceptionError(f"{label}: expected a mapping at the top level")
    return data


def load_config(path: str | Path) -> PerceptionConfig:
    """A sensor YAML file (named presets are resolved by the wiring, `octonav.config`)."""
    path = Path(path)
    data = read_yaml_mapping(path)
    if "extends" in data:  # presets live in the wiring; perception knows none of them
        raise PerceptionError(f"{path}: extends: load it with octonav.config.load_sensor")
    return config_from_dict(data, source=str(path))
