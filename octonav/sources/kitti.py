"""KITTI Velodyne `.bin` scans (a file or a folder of them)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from octonav.sources.files import FileSeriesSource, as_points


class KittiBinSource(FileSeriesSource):
    """`(N, 4)` x, y, z, reflectance per `.bin` file, through `perception.io.read_kitti_bin`."""

    name: ClassVar[str] = "kitti"
    suffixes: ClassVar[tuple[str, ...]] = (".bin",)
    frame_id: ClassVar[str] = "velodyne"

    def read(self, path: Path) -> dict[str, Any]:
        """Points of one scan."""
        from perception.io import read_kitti_bin

        return {"points": as_points(read_kitti_bin(path))}
