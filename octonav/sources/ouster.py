"""Ouster LiDAR recordings through ouster-sdk: a `.pcap` with its metadata JSON, or a ROS1 bag of
raw packets (`ouster_ros/PacketMsg`, metadata on its `metadata` topic)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from octonav.sources.base import Frame, Loader, Source, SourceError

RETURNS = ("first", "both")
PACKET_TYPES = ("ouster_ros/msg/PacketMsg", "ouster_sensor_msgs/msg/PacketMsg")
PEEK_PACKETS = 200  # payloads looked at to tell Velodyne from Ouster and check the metadata


def metadata_beside(path: Path) -> Path | None:
    """The metadata JSON named like the pcap (`rec.json` for `rec.pcap`), if there is one."""
    beside = path.with_suffix(".json")
    return beside if beside.is_file() else None


def pcap_payload_sizes(path: Path, limit: int = PEEK_PACKETS) -> set[int]:
    """UDP payload sizes of the first `limit` packets of a libpcap capture."""
    from velodyne_decoder.util import iter_pcap

    sizes: set[int] = set()
    try:
        for k, (_, payload) in enumerate(iter_pcap(str(path))):
            sizes.add(len(payload))
            if k + 1 >= limit:
                break
    except (OSError, ValueError) as exc:
        raise SourceError(f"{path}: cannot read pcap ({exc})") from None
    return sizes


def is_ouster_pcap(path: Path, meta: Path | str | None = None) -> bool:
    """True for a pcap to read as Ouster: metadata given or beside it, or no Velodyne packets.

    An Ouster-looking pcap without metadata is an error that says where it was looked for.
    """
    if meta is not None or metadata_beside(path) is not None:
        return True
    sizes = pcap_payload_sizes(path)
    if 1206 in sizes or not sizes:
        return False
    raise SourceError(
        f"{path}: no Velodyne packets ({', '.join(map(str, sorted(sizes)))}-byte UDP payloads); "
        f"an Ouster pcap needs its metadata JSON: none beside it ({path.with_suffix('.json').name})"
        ", give --meta FILE"
    )


def bag_holds_ouster(path: Path) -> bool:
    """True for a ROS1 bag whose only sensor data are raw Ouster packets."""
    if path.suffix != ".bag" or not path.is_file():
        return False
    from rosbags.rosbag1 import Reader

    try:
        with Reader(path) as reader:
            types = {c.msgtype for c in reader.connections}
    except Exception:  # the bag source reports unreadable bags in its own words
        return False
    sensors = {"sensor_msgs/msg/PointCloud2", "velodyne_msgs/msg/VelodyneScan",
               "sensor_msgs/msg/Image"}  # fmt: skip
    return bool(types & set(PACKET_TYPES)) and not types & sensors


@contextmanager
def _rosbags_unpatched() -> Iterator[None]:
    # ouster-sdk's bag source replaces rosbags' AnyReader and rosbag2 Reader `__init__` for the
    # whole process, with a route that fails on rosbags 0.11 (`MCAPFile`): every .mcap opened
    # later (a batch worker, a test session) would break. Its readers are built in its
    # constructor, and for the ROS1 bags and pcaps we give it the patch calls the originals:
    # put them back when it returns.
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    saved = AnyReader.__init__, Reader.__init__
    try:
        yield
    finally:
        AnyReader.__init__, Reader.__init__ = saved  # type: ignore[method-assign]


def ouster_sdk() -> Any:
    """The `ouster.sdk` module; a clear SourceError when it is not installed."""
    try:
        from ouster import sdk
    except ImportError:
        raise SourceError(
            "Ouster sources need ouster-sdk: pip install --no-deps ouster-sdk==1.0.1 "
            "(it pins an old rosbags; ./setup.sh installs it)"
        ) from None
    return sdk


def read_metadata(path: Path | str) -> Any:
    """An ouster-sdk `SensorInfo` from a metadata JSON; a bad file is a one-line SourceError."""
    core = ouster_sdk().core

    path = Path(path)
    if not path.is_file():
        raise SourceError(f"--meta {path}: no such file")
    try:
        text = path.read_text()
        json.loads(text)
        return core.SensorInfo(text)
    except Exception as exc:
        reason = " ".join(str(exc).split())[:200]
        raise SourceError(f"--meta {path}: not Ouster sensor metadata ({reason})") from None


def describe_info(info: Any) -> str:
    """`OS-1-32-G sn 992101000280, LEGACY, 1024x10` for messages."""
    fmt = info.format
    return (f"{info.prod_line} sn {info.sn}, {fmt.udp_profile_lidar}, "
            f"{fmt.columns_per_frame} columns × {fmt.pixels_per_column} beams")  # fmt: skip


class OusterSource(Source):
    """One frame per Ouster revolution: first returns (or both), `(N, 8)` as Velodyne's columns.

    Columns: x y z (m, sensor frame, z up) reflectivity time (s from the frame's first column)
    column ring (0 = lowest beam) return_type (0 first, 1 second).
    """

    name: ClassVar[str] = "ouster"
    suffixes: ClassVar[tuple[str, ...]] = (".pcap", ".bag")

    def __init__(
        self, path: Path | str, *, meta: Path | str | None = None, returns: str = "first",
        **window: Any,
    ) -> None:  # fmt: skip
        super().__init__(path, **window)
        if returns not in RETURNS:
            raise SourceError(f"--returns {returns!r}: expected first or both")
        self.meta = None if meta is None else Path(meta)
        self.returns = returns
        self.info: Any = None
        self._source: Any = None
        self._lut: Any = None

    def open(self) -> None:
        """Check the metadata against the packets, then open ouster-sdk's source."""
        sdk = ouster_sdk()
        core, open_source = sdk.core, sdk.open_source

        meta = self.meta
        if self.path.suffix.lower() == ".pcap":
            meta = meta or metadata_beside(self.path)
            if meta is None:
                is_ouster_pcap(self.path)  # raises the missing-metadata error
                raise SourceError(f"{self.path}: an Ouster pcap needs its metadata JSON (--meta)")
            info = read_metadata(meta)
            size = core.PacketFormat(info).lidar_packet_size
            sizes = pcap_payload_sizes(self.path)
            if size not in sizes:
                raise SourceError(
                    f"{self.path}: metadata {meta} is another sensor's ({describe_info(info)}: "
                    f"{size}-byte lidar packets; the capture holds "
                    f"{', '.join(map(str, sorted(sizes))) or 'no'}-byte payloads)"
                )
        elif meta is not None:
            read_metadata(meta)
        try:
            kwargs: dict[str, Any] = {} if meta is None else {"meta": [str(meta)]}
            with _rosbags_unpatched():
                self._source = open_source(str(self.path), **kwargs)
        except Exception as exc:
            reason = " ".join(str(exc).split())[:300]
            raise SourceError(f"{self.path}: ouster-sdk cannot open it ({reason})") from None
        self.info = self._source.sensor_info[0]
        self._lut = core.XYZLut(self.info)

    def close(self) -> None:
        """Close ouster-sdk's source."""
        if self._source is not None:
            self._source.close()
            self._source = None

    def describe(self) -> dict[str, Any]:
        """Path, sensor and return mode."""
        sensor = None if self.info is None else describe_info(self.info)
        return {**super().describe(), "sensor": sensor, "returns": self.returns}

    def items(self) -> Iterator[tuple[float, Loader]]:
        """Decoded frames (ouster-sdk batches the packets; each loader wraps one frame)."""
        if self._source is None:
            raise SourceError(f"{self.path}: source used outside its `with` block")
        first: float | None = None
        count = 0
        try:
            for index, frames in enumerate(self._source):
                frame = frames[0]
                if frame is None:
                    continue
                stamps = np.asarray(frame.timestamp, dtype=np.int64)
                valid = stamps[stamps > 0]
                stamp = float(valid[0]) * 1e-9 if valid.size else index * 0.1
                first = stamp if first is None else first
                count += 1
                points = frame_points(frame, self._lut, returns=self.returns)
                yield stamp - first, self._ready(index, stamp, points)
        except SourceError:
            raise
        except Exception as exc:
            reason = " ".join(str(exc).split())[:300]
            raise SourceError(f"{self.path}: Ouster packets unreadable ({reason})") from None
        if count == 0:
            raise SourceError(
                f"{self.path}: no complete Ouster frame (metadata {describe_info(self.info)}: "
                "is it this sensor's?)"
            )

    def _ready(self, index: int, stamp: float, points: NDArray[np.float32]) -> Loader:
        def load() -> Frame:
            return Frame(
                stamp=stamp, source=str(self.path), topic="", frame_id="os_sensor",
                points=points, index=index, meta={"sensor": self.info.prod_line},
            )  # fmt: skip

        return load


def frame_points(frame: Any, lut: Any, *, returns: str = "first") -> NDArray[np.float32]:
    """`(N, 8)` float32 points of one LidarFrame (see `OusterSource`), returns with range > 0."""
    fields = ["RANGE"] + (["RANGE2"] if returns == "both" and frame.has_field("RANGE2") else [])
    h, w = frame.h, frame.w
    stamps = np.asarray(frame.timestamp, dtype=np.int64)
    valid_stamps = stamps[stamps > 0]
    t0 = valid_stamps.min() if valid_stamps.size else 0
    column_time = np.where(stamps > 0, (stamps - t0) * 1e-9, 0.0)
    rows, cols = np.mgrid[0:h, 0:w]
    out = []
    for kind, name in enumerate(fields):
        rng = np.asarray(frame.field(name))
        xyz = np.asarray(lut(rng)).reshape(h, w, 3)
        strength = "REFLECTIVITY" if kind == 0 else "REFLECTIVITY2"
        intensity = (np.asarray(frame.field(strength), dtype=np.float32)
                     if frame.has_field(strength) else np.zeros((h, w), np.float32))  # fmt: skip
        keep = rng > 0
        out.append(np.column_stack([
            xyz[keep], intensity[keep], column_time[cols[keep]], cols[keep], h - 1 - rows[keep],
            np.full(int(keep.sum()), kind),
        ]))  # fmt: skip
    points = np.concatenate(out).astype(np.float32) if out else np.zeros((0, 8), np.float32)
    return points[np.isfinite(points[:, :3]).all(axis=1)]
