"""ROS1 `.bag`, ROS2 bag folders (sqlite3, mcap) and bare `.mcap` files through AnyReader."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from rosbags.highlevel import AnyReader

from octonav.sources.base import Frame, FrameError, Loader, Source, SourceError
from octonav.sources.errors import UnsupportedSourceError as Unsupported
from octonav.sources.msgtypes import stamp_seconds, typestore_for
from octonav.sources.pointcloud2 import check_layout, decode_pointcloud2
from octonav.sources.transforms import TransformBuffer
from octonav.sources.velodyne import ScanDecoding, VelodyneSettings, decode_velodyne_scan
from octonav.sources.velodyne_cdr import parse_scan

CLOUD = "sensor_msgs/msg/PointCloud2"
SCAN = "velodyne_msgs/msg/VelodyneScan"
IMAGE = "sensor_msgs/msg/Image"
INFO = "sensor_msgs/msg/CameraInfo"
TF = "tf2_msgs/msg/TFMessage"
ODOM = "nav_msgs/msg/Odometry"
SENSOR_TYPES = (CLOUD, SCAN, IMAGE)
DEPTH_ENCODINGS = {"16UC1": ("<u2", 1e-3), "mono16": ("<u2", 1e-3), "32FC1": ("<f4", 1.0)}
KNOWN_UNSUPPORTED = {
    "ouster_ros/msg/PacketMsg": "raw Ouster packets",
    "ouster_sensor_msgs/msg/PacketMsg": "raw Ouster packets",
    "sensor_msgs/msg/LaserScan": "2D laser scans",
    "sensor_msgs/msg/CompressedImage": "compressed images",
}


def bag_paths(path: Path) -> list[Path]:
    """The path AnyReader wants: the `.bag`, the `.mcap`, or the rosbag2 folder."""
    if path.name == "metadata.yaml" or path.suffix == ".db3":
        return [path.parent]
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise SourceError(f"{path}: folder has no metadata.yaml (not a ROS2 bag)")
    return [path]


class RosbagSource(Source):
    """Frames from a PointCloud2, VelodyneScan or depth Image topic, with /tf and Odometry."""

    name: ClassVar[str] = "rosbag"
    suffixes: ClassVar[tuple[str, ...]] = (".bag", ".mcap", ".db3", ".yaml")

    def __init__(
        self, path: Path | str, *, velodyne_model: str | None = None,
        velodyne_calibration: Path | str | None = None, depth_scale: float | None = None,
        **window: Any,
    ) -> None:  # fmt: skip
        super().__init__(path, **window)
        self.depth_scale = depth_scale  # units per metre of 16-bit depth images (default 1000)
        self.fast = True  # VelodyneScan read from its bytes with numpy (False: deserialised)
        self.reader: AnyReader | None = None
        self.tf = TransformBuffer()
        self.connection: Any = None
        self.info: Any = None
        # The model from the packets' factory bytes unless given; packets checked, never fatal.
        settings = VelodyneSettings(model=velodyne_model, calibration=velodyne_calibration)
        self.velodyne = ScanDecoding(settings)

    @property
    def ros1(self) -> bool:
        """True for a ROS1 bag."""
        return self.path.suffix == ".bag"

    def open(self) -> None:
        """Open the bag, choose the sensor topic, read transforms and CameraInfo."""
        store = typestore_for(ros1=self.ros1)
        try:
            self.reader = AnyReader(bag_paths(self.path), default_typestore=store)
            self.reader.open()
        except SourceError:
            raise
        except Exception as exc:
            self.reader = None
            raise SourceError(
                f"{self.path}: cannot open bag ({type(exc).__name__}: {exc})"
            ) from None
        have = self.reader.typestore.fielddefs
        self.reader.typestore.register({k: v for k, v in store.fielddefs.items() if k not in have})
        self.connection = self._choose_topic()
        self._read_context()

    def close(self) -> None:
        """Close the bag."""
        if self.reader is not None:
            self.reader.close()
            self.reader = None

    def topics(self) -> dict[str, str]:
        """Topic → message type, for every connection in the bag."""
        if self.reader is None:
            raise SourceError(f"{self.path}: not open (use the source in a `with` block)")
        return {c.topic: c.msgtype for c in self.reader.connections}

    def _listing(self) -> str:
        found = ", ".join(f"{t} [{m}]" for t, m in sorted(self.topics().items()))
        return f"topics found: {found or 'none'}"

    def _choose_topic(self) -> Any:
        if self.reader is None:
            raise SourceError(f"{self.path}: not open (use the source in a `with` block)")
        conns = self.reader.connections
        if self.topic is not None:
            chosen = [c for c in conns if c.topic == self.topic]
            if not chosen:
                raise SourceError(f"{self.path}: no topic {self.topic}; {self._listing()}")
            if chosen[0].msgtype not in SENSOR_TYPES:
                raise Unsupported(
                    f"{self.path}: topic {self.topic} holds {chosen[0].msgtype}, not one of "
                    f"{', '.join(SENSOR_TYPES)}; {self._listing()}"
                )
            return chosen[0]
        for msgtype in (CLOUD, SCAN):
            for conn in conns:
                if conn.msgtype == msgtype:
                    return conn
        for conn in conns:
            if conn.msgtype == IMAGE and self._first_encoding(conn) in DEPTH_ENCODINGS:
                return conn
        odd = sorted(
            {KNOWN_UNSUPPORTED[c.msgtype] for c in conns if c.msgtype in KNOWN_UNSUPPORTED}
        )
        what = f"{' and '.join(odd)} are not supported" if odd else "nothing octonav can read"
        raise Unsupported(
            f"{self.path}: no PointCloud2, VelodyneScan or depth Image topic ({what}); "
            f"{self._listing()}"
        )

    def _first(self, conn: Any) -> Any:
        if self.reader is None:
            raise SourceError(f"{self.path}: not open (use the source in a `with` block)")
        for c, _, raw in self.reader.messages(connections=[conn]):
            return self.reader.deserialize(raw, c.msgtype)
        return None

    def _first_encoding(self, conn: Any) -> str | None:
        msg = self._first(conn)
        return None if msg is None else msg.encoding

    def _read_context(self) -> None:
        if self.reader is None:
            raise SourceError(f"{self.path}: not open (use the source in a `with` block)")
        conns = self.reader.connections
        context = [c for c in conns if c.msgtype in (TF, ODOM)]
        for conn, _, raw in self.reader.messages(connections=context) if context else ():
            msg = self.reader.deserialize(raw, conn.msgtype)
            if conn.msgtype == ODOM:
                self.tf.add_odometry(msg)
            else:
                self.tf.add_tf(msg, static=conn.topic.endswith("tf_static"))
        if self.connection.msgtype == CLOUD:
            first = self._first(self.connection)
            if first is not None:
                check_layout(first, where=f"{self.path}: {self.connection.topic}")
        if self.connection.msgtype == IMAGE:
            self.info = self._camera_info()

    def _camera_info(self) -> Any:
        if self.reader is None:
            raise SourceError(f"{self.path}: not open (use the source in a `with` block)")
        topic = self.connection.topic
        infos = [c for c in self.reader.connections if c.msgtype == INFO]
        namespace = topic.rsplit("/", 1)[0]
        same = [c for c in infos if c.topic.rsplit("/", 1)[0] == namespace]
        chosen = same or (infos if len(infos) == 1 else [])
        if not chosen:
            raise SourceError(
                f"{self.path}: depth topic {topic} has no sensor_msgs/CameraInfo "
                f"(expected {namespace}/camera_info); {self._listing()}"
            )
        from perception import Intrinsics

        msg = self._first(chosen[0])
        k = np.asarray(getattr(msg, "k", getattr(msg, "K", None)), dtype=float)
        if msg is None or k[0] <= 0:
            raise SourceError(f"{self.path}: {chosen[0].topic}: CameraInfo has no intrinsics")
        return Intrinsics(
            width=int(msg.width), height=int(msg.height), fx=k[0], fy=k[4], cx=k[2], cy=k[5]
        )

    def duration(self) -> float | None:
        """Bag length in seconds."""
        return None if self.reader is None else (self.reader.duration or 0) * 1e-9

    def describe(self) -> dict[str, Any]:
        """Bag, topic and type."""
        extra: dict[str, Any] = {}
        if self.connection is not None and self.connection.msgtype == SCAN:
            extra = {"sensor_model": self.velodyne.model, **self.velodyne.stats.as_dict()}
        return {
            **super().describe(),
            "topic": self.connection.topic,
            "type": self.connection.msgtype,
            **extra,
        }

    def items(self) -> Iterator[tuple[float, Loader]]:
        """Messages of the sensor topic, deserialised only when loaded."""
        if self.reader is None:
            raise SourceError(f"{self.path}: not open (use the source in a `with` block)")
        start_ns = self.reader.start_time
        topic, msgtype = self.connection.topic, self.connection.msgtype
        last = start_ns
        try:
            for index, (conn, time_ns, raw) in enumerate(
                self.reader.messages(connections=[self.connection])
            ):
                last = time_ns
                yield (time_ns - start_ns) * 1e-9, self._loader(conn, time_ns, raw, index)
        except (SourceError, GeneratorExit):
            raise
        except Exception as exc:
            raise SourceError(
                f"{self.path}: {topic} [{msgtype}]: bag unreadable after t={last * 1e-9:.3f} s "
                f"({type(exc).__name__}: {exc}; truncated?)"
            ) from None

    def _loader(self, conn: Any, time_ns: int, raw: bytes, index: int) -> Loader:
        def load() -> Frame:
            if self.reader is None:
                raise SourceError(f"{self.path}: not open (use the source in a `with` block)")
            where = f"{self.path}: {conn.topic} at t={time_ns * 1e-9:.3f} s"
            meta: dict[str, Any] = {"bag_time": time_ns * 1e-9}
            scan = parse_scan(raw, ros1=self.ros1) if conn.msgtype == SCAN and self.fast else None
            if scan is not None:  # packets straight from the bytes: no message per packet
                cloud = self.velodyne.decode(scan.packets, scan.stamps, where=where)
                return self._frame(conn, scan.stamp or time_ns * 1e-9, scan.frame_id,
                                   index, meta, points=cloud)  # fmt: skip
            try:
                msg: Any = self.reader.deserialize(raw, conn.msgtype)
            except Exception as exc:
                raise FrameError(f"{where}: cannot deserialise {conn.msgtype}: {exc}") from None
            stamp = stamp_seconds(msg.header.stamp) or time_ns * 1e-9
            frame_id = msg.header.frame_id.lstrip("/")
            points = depth = None
            if conn.msgtype == CLOUD:
                points, meta["fields"] = decode_pointcloud2(msg, where=where)
            elif conn.msgtype == SCAN:
                points = decode_velodyne_scan(msg, self.velodyne, where=where)
            else:
                depth = decode_depth(msg, where=where, depth_scale=self.depth_scale)
            return self._frame(conn, stamp, frame_id, index, meta, points=points, depth=depth)

        return load

    def _frame(
        self, conn: Any, stamp: float, frame_id: str, index: int, meta: dict[str, Any],
        *, points: np.ndarray | None = None, depth: np.ndarray | None = None,
    ) -> Frame:  # fmt: skip
        frame_id = frame_id.lstrip("/")
        return Frame(
            stamp=stamp, source=str(self.path), topic=conn.topic, frame_id=frame_id,
            points=points, depth=depth, intrinsics=self.info,
            extrinsic=self.tf.extrinsic(frame_id), pose=self.tf.pose(stamp),
            index=index, meta=meta,
        )  # fmt: skip

    def raw_messages(self) -> Iterator[tuple[Any, int, bytes]]:
        """Every message of the bag, raw: `(connection, bag time ns, bytes)`."""
        if self.reader is None:
            raise SourceError(f"{self.path}: not open (use the source in a `with` block)")
        yield from self.reader.messages()


def decode_depth(msg: Any, *, where: str, depth_scale: float | None = None) -> np.ndarray:
    """A depth Image (16UC1 mm or 32FC1 m) as `(H, W)` float32 metres, invalid → NaN.

    `depth_scale`: units per metre of 16-bit images (default 1000, i.e. millimetres).
    """
    if msg.encoding not in DEPTH_ENCODINGS:
        raise SourceError(f"{where}: depth encoding {msg.encoding!r} not supported (16UC1, 32FC1)")
    if msg.is_bigendian:
        raise SourceError(f"{where}: big-endian depth images are not supported")
    dtype, scale = DEPTH_ENCODINGS[msg.encoding]
    if depth_scale is not None and dtype == "<u2":
        scale = 1.0 / depth_scale
    size = np.dtype(dtype).itemsize
    data = np.frombuffer(memoryview(msg.data), np.uint8)
    if data.size < msg.step * msg.height or msg.step < msg.width * size:
        raise FrameError(
            f"{where}: Image data is {data.size} bytes, expected {msg.step * msg.height}"
        )
    rows = data[: msg.step * msg.height].reshape(msg.height, msg.step)[:, : msg.width * size]
    depth = np.ascontiguousarray(rows).view(dtype).astype(np.float32) * np.float32(scale)
    depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
    return depth
