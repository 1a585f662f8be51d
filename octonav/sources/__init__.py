"""Recordings in, `Frame`s out: ROS bags, KITTI .bin, PCD/PLY, depth images, Velodyne and Ouster."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from octonav.sources.errors import FrameError, SourceError, UnsupportedSourceError

if TYPE_CHECKING:
    from octonav.sources.base import Frame, Source
    from octonav.sources.registry import SOURCES, guess_source, open_source

# The readers pull in rosbags, scipy and the decoders: imported on first use, so that the CLI
# starts without them (`octonav --help`).
_LAZY = {
    "Frame": "octonav.sources.base",
    "Source": "octonav.sources.base",
    "SOURCES": "octonav.sources.registry",
    "guess_source": "octonav.sources.registry",
    "open_source": "octonav.sources.registry",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "SOURCES",
    "Frame",
    "FrameError",
    "Source",
    "SourceError",
    "UnsupportedSourceError",
    "guess_source",
    "open_source",
]
