"""Which sensor config a recording runs on: the user's `--config`, else its source's preset."""

from __future__ import annotations

from octonav.sources import Source
from octonav.sources.depthfile import DepthImageSource
from octonav.sources.kitti import KittiBinSource
from octonav.sources.ouster import OusterSource
from perception import PerceptionConfig


def default_preset(source: Source) -> str:
    """The sensor preset to use when `--config` is not given."""
    if isinstance(source, OusterSource):  # OS-0-128 → os0, OS-1-32-G → os1, ...
        line = str(source.info.prod_line) if source.info is not None else ""
        family = line.replace("-", "").lower()[:3]
        return family if family in ("os0", "os1", "os2") else "os1"
    if isinstance(source, DepthImageSource) or getattr(source, "info", None) is not None:
        return "kinect-v1"
    return "kitti-hdl64" if isinstance(source, KittiBinSource) else "vlp16"


def load_perception(config: str | None, source: Source) -> PerceptionConfig:
    """The perception config: `--config` (preset or YAML), else the source's default preset."""
    from octonav.config import load_sensor

    return load_sensor(config or default_preset(source))
