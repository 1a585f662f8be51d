"""PCD and PLY point clouds (a file or a folder of them)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from octonav.sources.files import FileSeriesSource, as_points


class PointCloudFileSource(FileSeriesSource):
    """`(N, 3)` points per file, through `perception.io.read_point_cloud` (NaNs dropped)."""

    name: ClassVar[str] = "pointcloud"
    suffixes: ClassVar[tuple[str, ...]] = (".pcd", ".ply")

    def read(self, path: Path) -> dict[str, Any]:
        """Points of one file."""
        from perception.io import read_point_cloud

        return {"points": as_points(read_point_cloud(path))}
