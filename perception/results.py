"""Frozen result types of the perception stage: intrinsics, ground plane, height grid, detection."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from perception.errors import PerceptionError

LABEL_OTHER = np.uint8(0)
LABEL_GROUND = np.uint8(1)
LABEL_OBSTACLE = np.uint8(2)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole camera intrinsics in pixels (image `width` × `height`)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise PerceptionError(
                f"intrinsics: image size {self.width}x{self.height} is not positive"
            )
        if not (self.fx > 0 and self.fy > 0):
            raise PerceptionError(
                f"intrinsics: focal lengths fx={self.fx}, fy={self.fy} must be > 0"
            )

    @property
    def matrix(self) -> np.ndarray:
        """The 3×3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class GroundPlane:
    """A plane `normal · p + offset = 0` in base_link; `normal` is unit length and points up."""

    normal: np.ndarray
    offset: float
    inlier_fraction: float = 0.0

    @property
    def tilt_deg(self) -> float:
        """Angle between the plane normal and base_link's +z, degrees."""
        return float(np.degrees(np.arccos(np.clip(self.normal[2], -1.0, 1.0))))

    @property
    def height_m(self) -> float:
        """z (m) of the plane under base_link's origin: the floor at the robot's feet."""
        return float(-self.offset / self.normal[2]) if self.normal[2] > 1e-9 else float("nan")

    def height_of(self, points: np.ndarray) -> np.ndarray:
        """Signed height (m) of `(N, 3+)` points above the plane."""
        return points[:, :3] @ self.normal.astype(points.dtype) + np.asarray(
            self.offset, dtype=points.dtype
        )


@dataclass(frozen=True)
class HeightGrid:
    """Robot-centred 2.5D grid in base_link: per cell mean/min/max z (m) and point count.

    Arrays are indexed `[ix, iy]`; cell `(ix, iy)` spans
    `x_min + ix·resolution … + resolution` and likewise in y. Empty cells hold NaN heights.
    """

    resolution: float
    x_min: float
    y_min: float
    mean: np.ndarray
    min: np.ndarray
    max: np.ndarray
    count: np.ndarray
    obstacle: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))

    @property
    def shape(self) -> tuple[int, int]:
        """Cells along x and y."""
        return (int(self.count.shape[0]), int(self.count.shape[1]))

    @property
    def empty(self) -> np.ndarray:
        """Boolean mask of cells without any point."""
        return self.count == 0

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x and y (m) of every cell centre, each shaped like the grid (read-only, shared)."""
        return _cell_centres(self.shape, self.x_min, self.y_min, self.resolution)


@lru_cache(maxsize=8)
def _cell_centres(
    shape: tuple[int, int], x_min: float, y_min: float, resolution: float
) -> tuple[np.ndarray, np.ndarray]:
    # One pair per grid geometry: detection asks for them four times a frame.
    xs = x_min + (np.arange(shape[0]) + 0.5) * resolution
    ys = y_min + (np.arange(shape[1]) + 0.5) * resolution
    grid = np.meshgrid(xs, ys, indexing="ij")
    for array in grid:
        array.setflags(write=False)
    return grid[0], grid[1]


@dataclass(frozen=True)
class Detection:
    """Result of `perception.detect`: circles `(M, 3)` x, y, r in base_link and all by-products."""

    circles: np.ndarray
    ground: GroundPlane | None
    status: str
    labels: np.ndarray
    grid: HeightGrid
    timing_ms: dict[str, float]
    message: str = ""

    @property
    def ok(self) -> bool:
        """True when a ground plane was found and obstacles were extracted."""
        return self.status == "ok"
