"""Which sensor config a recording runs on: the user's `--config`, else its source's preset."""

from __future__ import annotations

from octonav.sources import Source
from octonav.sources.depthfile import DepthImageSource
from octonav.sources.kitti import KittiBinSource
from perception import PerceptionConfig


def default_preset(source: Source) -> str:
    """The sensor preset to use when `--config` is not given."""
    if isinstance(source, DepthImageSource) or getattr(source, "info", None) is not None:
        return "kinect-v1"
    return "kitti-hdl64" if isinstance(source, KittiBinSource) else "vlp16"


def load_perception(config: str | None, source: Source) -> PerceptionConfig:
    """The perception config: `--config` (preset or YAML), else the source's default preset."""
    from octonav.config import load_sensor

    return load_sensor(config or default_preset(source))
