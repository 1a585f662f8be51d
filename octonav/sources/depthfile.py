"""16-bit / float depth images (PNG, TIFF, PGM) with pinhole intrinsics."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from octonav.sources.base import SourceError
from octonav.sources.files import FileSeriesSource

INTRINSIC_SUFFIXES = (".json", ".xml", ".txt")


class DepthImageSource(FileSeriesSource):
    """Depth images in metres through `perception.io.read_depth_image`, with their intrinsics.

    Intrinsics: `intrinsics` (an `Intrinsics`, a file, or `(fx, fy, cx, cy)`), else a file
    beside the image named like it (`frame.xml` for `frame_depth.tiff`), else the one
    intrinsics file (`.json`, `.xml`, `.txt`) in its folder.
    """

    name: ClassVar[str] = "depth"
    suffixes: ClassVar[tuple[str, ...]] = (".png", ".tif", ".tiff", ".pgm")
    frame_id: ClassVar[str] = "camera_depth_optical_frame"

    def __init__(
        self, path: Path | str, *, intrinsics: Any = None, depth_scale: float = 1000.0,
        period: float = 1 / 30, **window: Any,
    ) -> None:  # fmt: skip
        super().__init__(path, period=period, **window)
        self.intrinsics = intrinsics
        self.depth_scale = depth_scale

    def accepts(self, path: Path) -> bool:
        """Image files; in a folder with `*depth*` images, only those (not the RGB ones)."""
        if not super().accepts(path):
            return False
        folder = [p for p in path.parent.iterdir() if FileSeriesSource.accepts(self, p)]
        return "depth" in path.name.lower() or not any("depth" in p.name.lower() for p in folder)

    def _intrinsics_for(self, path: Path) -> Any:
        from perception.io import intrinsics_from_values, read_intrinsics

        if self.intrinsics is not None and not isinstance(self.intrinsics, str | Path):
            if isinstance(self.intrinsics, tuple | list):
                values = list(self.intrinsics)
                if len(values) not in (4, 6):
                    raise SourceError(f"--intrinsics: expected 'fx fy cx cy [width height]', "
                                      f"got {len(values)} numbers")  # fmt: skip
                size = {"width": values[4], "height": values[5]} if len(values) == 6 else {}
                return intrinsics_from_values(*values[:4], **size)
            return self.intrinsics
        if self.intrinsics is not None:
            return read_intrinsics(self.intrinsics)
        stem = path.stem.removesuffix("_depth").removesuffix("-depth")
        beside = [path.with_name(stem + suffix) for suffix in INTRINSIC_SUFFIXES]
        found = [p for p in beside if p.is_file()]
        if not found:
            found = [p for p in path.parent.iterdir() if p.suffix.lower() in INTRINSIC_SUFFIXES
                     and p.name.lower() != "readme.txt"]  # fmt: skip
            if len(found) != 1:
                raise SourceError(
                    f"{path}: no intrinsics for this depth image (give them with --intrinsics "
                    f"FILE or 'fx fy cx cy'; looked beside it for {stem}.json/.xml/.txt)"
                )
        return read_intrinsics(found[0])

    def read(self, path: Path) -> dict[str, Any]:
        """Depth and intrinsics of one image; a size mismatch is an error."""
        from perception.io import read_depth_image

        intrinsics = self._intrinsics_for(path)
        depth = read_depth_image(
            path, depth_scale=self.depth_scale, expected_shape=(intrinsics.height, intrinsics.width)
        )
        return {"depth": depth, "intrinsics": intrinsics}
