"""octonav perception: depth images and LiDAR scans → ground plane, obstacle circles, labels."""

from perception.config import (
    CircleConfig,
    DepthConfig,
    GridConfig,
    GroundConfig,
    MountConfig,
    ObstacleConfig,
    PerceptionConfig,
    RangeConfig,
    config_from_dict,
    load_config,
)
from perception.detection import detect
from perception.errors import PerceptionError, SensorFileError
from perception.points import depth_to_points, transform_points
from perception.results import (
    LABEL_GROUND,
    LABEL_OBSTACLE,
    LABEL_OTHER,
    Detection,
    GroundPlane,
    HeightGrid,
    Intrinsics,
)

__all__ = [
    "LABEL_GROUND",
    "LABEL_OBSTACLE",
    "LABEL_OTHER",
    "CircleConfig",
    "DepthConfig",
    "Detection",
    "GridConfig",
    "GroundConfig",
    "GroundPlane",
    "HeightGrid",
    "Intrinsics",
    "MountConfig",
    "ObstacleConfig",
    "PerceptionConfig",
    "PerceptionError",
    "RangeConfig",
    "SensorFileError",
    "config_from_dict",
    "depth_to_points",
    "detect",
    "load_config",
    "transform_points",
]
