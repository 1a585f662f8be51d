"""Guess a recording's format from its path and open the matching source (as KISS-ICP does)."""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from octonav.sources.base import Source, SourceError
from octonav.sources.cloudfile import PointCloudFileSource
from octonav.sources.depthfile import DepthImageSource
from octonav.sources.kitti import KittiBinSource
from octonav.sources.ouster import OusterSource, bag_holds_ouster, is_ouster_pcap

# The bag and pcap readers pull in rosbags and velodyne_decoder (~0.1 s each): imported when a
# recording of theirs is opened, not for a PCD (`octonav detect cloud.pcd` starts faster).
_HEAVY = {"rosbag": "octonav.sources.rosbag:RosbagSource",
          "velodyne-pcap": "octonav.sources.pcap:VelodynePcapSource"}  # fmt: skip
_ORDER = ("rosbag", "kitti", "pointcloud", "depth", "velodyne-pcap", "ouster")
_LIGHT: dict[str, type[Source]] = {
    cls.name: cls for cls in (KittiBinSource, PointCloudFileSource, DepthImageSource, OusterSource)
}


def source_class(name: str) -> type[Source]:
    """The source class of kind `name` (imported on first use)."""
    if name in _LIGHT:
        return _LIGHT[name]
    module, _, attr = _HEAVY[name].partition(":")
    cls: type[Source] = getattr(importlib.import_module(module), attr)
    return cls


class _Sources(Mapping[str, type[Source]]):
    """Kind → source class, in the order formats are tried; classes imported when looked up."""

    def __getitem__(self, name: str) -> type[Source]:
        if name not in _ORDER:
            raise KeyError(name)
        return source_class(name)

    def __contains__(self, name: object) -> bool:
        return name in _ORDER  # without importing the class

    def __iter__(self) -> Iterator[str]:
        return iter(_ORDER)

    def __len__(self) -> int:
        return len(_ORDER)


SOURCES: Mapping[str, type[Source]] = _Sources()
BAG_OPTIONS = {"velodyne_model", "velodyne_calibration", "depth_scale"}
OUSTER_OPTIONS = {"meta", "returns"}
FILE_OPTIONS = {"period"}
DEPTH_OPTIONS = {"intrinsics", "depth_scale", "period"}


def guess_source(path: Path | str) -> type[Source]:
    """The source class for `path`: by suffix for files, by content for folders."""
    path = Path(path)
    if not path.exists():
        raise SourceError(f"{path}: no such file or folder")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return source_class("rosbag")
        suffixes = {p.suffix.lower() for p in path.iterdir() if p.is_file()}
        for name in ("kitti", "pointcloud", "depth", "velodyne-pcap"):
            if suffixes & set(source_class(name).suffixes):
                return source_class(name)
        raise SourceError(f"{path}: folder holds no recording octonav reads ({known()})")
    suffix = path.suffix.lower()
    if path.name == "metadata.yaml" or suffix in {".bag", ".mcap", ".db3"}:
        return source_class("rosbag")
    for name in _ORDER:
        if name not in ("rosbag", "ouster") and suffix in source_class(name).suffixes:
            return source_class(name)
    raise SourceError(f"{path}: unknown recording format {suffix!r} ({known()})")


def known() -> str:
    """The formats, for error messages."""
    return (
        "known: .bag, ROS2 bag folder or metadata.yaml, .mcap, KITTI .bin, .pcd, .ply, "
        "depth .png/.tif(f)/.pgm, Velodyne .pcap, Ouster .pcap + metadata JSON"
    )


def open_source(
    path: Path | str,
    *,
    topic: str | None = None,
    n_frames: int | None = None,
    skip: int = 0,
    start: float | None = None,
    end: float | None = None,
    kind: str | None = None,
    **options: Any,
) -> Source:
    """A `Source` for `path` (format guessed unless `kind`); use it as a context manager.

    `options` go to the source that accepts them (`intrinsics`, `depth_scale`, `period`,
    `velodyne_model`, `velodyne_calibration`, `meta`, `returns`); options for other formats are
    ignored. A `.pcap` is Ouster when metadata is given or beside it; a ROS1 bag of raw Ouster
    packets is read by ouster-sdk.
    """
    if kind is not None and kind not in SOURCES:
        raise SourceError(f"{path}: unknown source kind {kind!r} (known: {', '.join(SOURCES)})")
    cls = SOURCES[kind] if kind else guess_source(path)
    if (
        kind is None
        and cls.name == "velodyne-pcap"
        and is_ouster_pcap(Path(path), options.get("meta"))
    ):
        cls = OusterSource
    if kind is None and cls.name == "rosbag" and bag_holds_ouster(Path(path)):
        cls = OusterSource
    accepted = (
        BAG_OPTIONS - {"depth_scale"} if cls.name == "velodyne-pcap"
        else BAG_OPTIONS if cls.name == "rosbag"
        else OUSTER_OPTIONS if cls is OusterSource
        else DEPTH_OPTIONS if cls is DepthImageSource else FILE_OPTIONS
    )  # fmt: skip
    chosen = {k: v for k, v in options.items() if k in accepted and v is not None}
    return cls(path, topic=topic, n_frames=n_frames, skip=skip, start=start, end=end, **chosen)
