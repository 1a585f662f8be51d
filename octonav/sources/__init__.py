"""Recordings in, `Frame`s out: ROS bags, KITTI .bin, PCD/PLY, depth images, Velodyne pcap."""

from octonav.sources.base import Frame, FrameError, Source, SourceError, UnsupportedSourceError
from octonav.sources.registry import SOURCES, guess_source, open_source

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
