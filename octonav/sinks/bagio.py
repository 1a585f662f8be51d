"""Writers for standard ROS messages into ROS1 `.bag` and ROS2 (sqlite3, mcap) bags."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from scipy.spatial.transform import Rotation

from octonav.sources.msgtypes import build, defaults_of, header, stamp_msg, typestore_for

BagFormat = Literal["ros1", "sqlite3", "mcap"]
POINTFIELD_TYPES: dict[str, int] = {
    "i1": 1, "u1": 2, "i2": 3, "u2": 4, "i4": 5, "u4": 6, "f4": 7, "f8": 8,
}  # fmt: skip
DEFAULT_FIELDS = ("x", "y", "z", "intensity", "ring", "time")


class BagWriteError(RuntimeError):
    """A bag that cannot be written; the message names the file and topic."""


def guess_format(path: Path | str) -> BagFormat:
    """`.bag` → ros1, `.mcap` → an mcap rosbag2 folder, anything else → a sqlite3 one."""
    suffix = Path(path).suffix
    return "ros1" if suffix == ".bag" else "mcap" if suffix == ".mcap" else "sqlite3"


def _xyzw(matrix: np.ndarray) -> np.ndarray:
    m = np.asarray(matrix, dtype=float)
    if m[2, 2] == 1.0 and m[0, 2] == m[1, 2] == 0.0:  # a rotation about z only: closed form
        half = 0.5 * np.arctan2(m[1, 0], m[0, 0])
        return np.array([0.0, 0.0, np.sin(half), np.cos(half)])
    return Rotation.from_matrix(m[:3, :3]).as_quat()


def pose_msg(store: Any, matrix: np.ndarray) -> Any:
    """geometry_msgs/Pose of a 4×4 matrix."""
    q = _xyzw(matrix)
    t = np.asarray(matrix, dtype=float)[:3, 3]
    position = build(store, "geometry_msgs/msg/Point", x=t[0], y=t[1], z=t[2])
    orientation = build(store, "geometry_msgs/msg/Quaternion", x=q[0], y=q[1], z=q[2], w=q[3])
    return build(store, "geometry_msgs/msg/Pose", position=position, orientation=orientation)


def pose_matrix(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """A 4×4 matrix for a ground pose (x, y, yaw)."""
    matrix = np.eye(4)
    matrix[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    matrix[:3, 3] = x, y, z
    return matrix


def as_structured(points: np.ndarray, names: Sequence[str] = DEFAULT_FIELDS) -> np.ndarray:
    """An `(N, k)` float array as a structured float32 array named by `names`."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float32))
    if points.shape[1] > len(names):
        raise ValueError(f"{points.shape[1]} columns but only {len(names)} field names")
    dtype = np.dtype([(name, "<f4") for name in names[: points.shape[1]]])
    out = np.empty(len(points), dtype=dtype)
    for index, name in enumerate(dtype.names or ()):
        out[name] = points[:, index]
    return out


def pointcloud2_msg(
    store: Any, stamp: float, cloud: np.ndarray, *, frame_id: str, is_bigendian: bool = False
) -> Any:
    """sensor_msgs/PointCloud2 of a structured array (layout and shape kept) or `(N, k)`."""
    if cloud.dtype.names is None:
        cloud = as_structured(cloud)
    height, width = (1, cloud.size) if cloud.ndim <= 1 else cloud.shape[:2]
    fields = []
    for name in cloud.dtype.names or ():
        base, offset = cloud.dtype.fields[name][:2]  # type: ignore[index]
        count = int(np.prod(base.shape)) if base.shape else 1
        code = POINTFIELD_TYPES[base.base.str[1:]]
        fields.append(
            build(
                store,
                "sensor_msgs/msg/PointField",
                name=name,
                offset=offset,
                datatype=code,
                count=count,
            )
        )
    data = np.ascontiguousarray(cloud).view(np.uint8).reshape(-1)
    return build(
        store,
        "sensor_msgs/msg/PointCloud2",
        header=header(store, stamp, frame_id),
        height=height,
        width=width,
        fields=fields,
        is_bigendian=is_bigendian,
        point_step=cloud.dtype.itemsize,
        row_step=cloud.dtype.itemsize * width,
        data=data.copy(),
        is_dense=not bool(np.isnan(cloud[cloud.dtype.names[0]]).any()),  # type: ignore[index]
    )


def image_msg(store: Any, stamp: float, depth: np.ndarray, *, frame_id: str, encoding: str) -> Any:
    """sensor_msgs/Image of a depth image in metres, stored as 16UC1 (mm) or 32FC1 (m)."""
    if encoding == "16UC1":
        pixels = np.nan_to_num(np.asarray(depth) * 1000.0, nan=0, posinf=0).round().astype("<u2")
    elif encoding == "32FC1":
        pixels = np.asarray(depth, dtype="<f4")
    else:
        raise ValueError(f"unsupported depth encoding {encoding!r} (16UC1 or 32FC1)")
    height, width = pixels.shape
    return build(
        store,
        "sensor_msgs/msg/Image",
        header=header(store, stamp, frame_id),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=0,
        step=width * pixels.itemsize,
        data=np.ascontiguousarray(pixels).view(np.uint8).reshape(-1).copy(),
    )


def camera_info_msg(store: Any, stamp: float, intrinsics: Any, *, frame_id: str) -> Any:
    """sensor_msgs/CameraInfo of a pinhole `Intrinsics` (width, height, fx, fy, cx, cy)."""
    fx, fy, cx, cy = intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
    k = np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1], dtype=np.float64)
    p = np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], dtype=np.float64)
    return build(
        store,
        "sensor_msgs/msg/CameraInfo",
        header=header(store, stamp, frame_id),
        height=intrinsics.height,
        width=intrinsics.width,
        distortion_model="plumb_bob",
        d=np.zeros(5),
        k=k,
        r=np.eye(3).reshape(-1),
        p=p,
    )


def velodyne_scan_msg(
    store: Any, stamp: float, packets: Sequence[tuple[float, bytes]], *, frame_id: str
) -> Any:
    """velodyne_msgs/VelodyneScan of `(stamp, 1206-byte payload)` packets."""
    kind = "velodyne_msgs/msg/VelodynePacket"
    msgs = [
        build(store, kind, stamp=stamp_msg(store, t), data=np.frombuffer(data, np.uint8).copy())
        for t, data in packets
    ]
    return build(
        store, "velodyne_msgs/msg/VelodyneScan", header=header(store, stamp, frame_id), packets=msgs
    )


def tf_msg(store: Any, stamp: float, transforms: Sequence[tuple[str, str, np.ndarray]]) -> Any:
    """tf2_msgs/TFMessage of `(parent, child, 4×4 parent ← child)` transforms."""
    items = []
    for parent, child, matrix in transforms:
        q = _xyzw(matrix)
        t = np.asarray(matrix, dtype=float)[:3, 3]
        transform = build(
            store,
            "geometry_msgs/msg/Transform",
            translation=build(store, "geometry_msgs/msg/Vector3", x=t[0], y=t[1], z=t[2]),
            rotation=build(store, "geometry_msgs/msg/Quaternion", x=q[0], y=q[1], z=q[2], w=q[3]),
        )
        items.append(
            build(
                store,
                "geometry_msgs/msg/TransformStamped",
                header=header(store, stamp, parent),
                child_frame_id=child,
                transform=transform,
            )
        )
    return build(store, "tf2_msgs/msg/TFMessage", transforms=items)


def odometry_msg(
    store: Any, stamp: float, matrix: np.ndarray, *, frame_id: str, child_frame_id: str
) -> Any:
    """nav_msgs/Odometry with the pose `frame_id ← child_frame_id` (twist zero)."""
    pose = build(store, "geometry_msgs/msg/PoseWithCovariance", pose=pose_msg(store, matrix))
    return build(
        store,
        "nav_msgs/msg/Odometry",
        header=header(store, stamp, frame_id),
        child_frame_id=child_frame_id,
        pose=pose,
    )


def marker_array_msg(
    store: Any, stamp: float, circles: np.ndarray, *, frame_id: str, height: float = 0.5
) -> Any:
    """visualization_msgs/MarkerArray: a DELETEALL, then one cylinder per circle `(x, y, r)`."""
    kind, types = "visualization_msgs/msg/Marker", store.types
    common = {"header": header(store, stamp, frame_id), "ns": "obstacles"}
    markers = [build(store, kind, action=3, **common)]
    common["color"] = build(store, "std_msgs/msg/ColorRGBA", r=1.0, g=0.3, b=0.1, a=0.8)
    common["type"], common["action"] = 3, 0
    up = types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    point, pose, vector = (
        types[f"geometry_msgs/msg/{name}"] for name in ("Point", "Pose", "Vector3")
    )
    defaults = defaults_of(store, kind)
    fresh = [name for name, value in defaults.items() if isinstance(value, list | np.ndarray)]
    rows = np.asarray(circles, dtype=float).reshape(-1, np.shape(circles)[-1] or 3)[:, :3]
    for index, (x, y, r) in enumerate(rows.tolist()):
        fields = {**defaults, **common, **{name: defaults[name].copy() for name in fresh}}
        fields["id"] = index
        fields["pose"] = pose(position=point(x=x, y=y, z=height / 2), orientation=up)
        fields["scale"] = vector(x=2 * r, y=2 * r, z=height)
        markers.append(types[kind](**fields))
    return build(store, "visualization_msgs/msg/MarkerArray", markers=markers)


def path_msg(store: Any, stamp: float, poses: np.ndarray, *, frame_id: str) -> Any:
    """nav_msgs/Path through `(K, 3)` ground poses `x, y, yaw` (or `(K, 2)` points)."""
    poses = np.asarray(poses, dtype=float).reshape(-1, np.shape(poses)[-1] or 3)
    stamped = [
        build(
            store,
            "geometry_msgs/msg/PoseStamped",
            header=header(store, stamp, frame_id),
            pose=pose_msg(store, pose_matrix(p[0], p[1], p[2] if len(p) > 2 else 0.0)),
        )
        for p in poses
    ]
    return build(store, "nav_msgs/msg/Path", header=header(store, stamp, frame_id), poses=stamped)


class BagWriter:
    """Write messages into a ROS1 `.bag` or a ROS2 bag folder (sqlite3 or mcap storage)."""

    def __init__(self, path: Path | str, *, fmt: BagFormat | None = None) -> None:
        self.path = Path(path)
        self.fmt: BagFormat = fmt or guess_format(self.path)
        self.store = typestore_for(ros1=self.fmt == "ros1")
        self._connections: dict[str, Any] = {}
        self._markers: dict[tuple[str, float], Any] = {}
        self._writer: Any = None

    def __enter__(self) -> BagWriter:
        if self.fmt == "ros1":
            self._writer = Writer1(self.path)
        else:
            plugin = StoragePlugin.MCAP if self.fmt == "mcap" else StoragePlugin.SQLITE3
            self._writer = Writer2(self.path, version=9, storage_plugin=plugin)
        try:
            self._writer.open()
        except Exception as exc:
            raise BagWriteError(f"{self.path}: cannot create bag: {exc}") from exc
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._writer.close()

    def _connection(self, topic: str, msgtype: str, msgdef: tuple[str, str] | None = None) -> Any:
        if topic not in self._connections:
            kwargs: dict[str, Any] = {"typestore": self.store}
            if msgdef is not None and msgdef[0]:
                kwargs = {
                    "msgdef": msgdef[0],
                    ("md5sum" if self.fmt == "ros1" else "rihs01"): msgdef[1],
                }
            self._connections[topic] = self._writer.add_connection(topic, msgtype, **kwargs)
        connection = self._connections[topic]
        if connection.msgtype != msgtype:
            raise BagWriteError(f"{self.path}: topic {topic} already holds {connection.msgtype}")
        return connection

    def write(self, topic: str, stamp: float, msg: Any, *, log_time: float | None = None) -> None:
        """Serialise `msg` (from `self.store`) onto `topic` at `log_time` (default: `stamp`)."""
        msgtype = msg.__msgtype__
        data = (
            self.store.serialize_ros1(msg, msgtype)
            if self.fmt == "ros1"
            else self.store.serialize_cdr(msg, msgtype)
        )
        self.write_raw(topic, msgtype, stamp if log_time is None else log_time, data)

    def write_raw(
        self, topic: str, msgtype: str, time: float, data: bytes | memoryview, *,
        msgdef: tuple[str, str] | None = None,
    ) -> None:  # fmt: skip
        """Write already serialised bytes (e.g. copied from an input bag of the same format)."""
        connection = self._connection(topic, msgtype, msgdef)
        self._writer.write(connection, int(round(time * 1e9)), data)

    def pointcloud(self, topic: str, stamp: float, cloud: np.ndarray, *, frame_id: str) -> None:
        """Write a PointCloud2 (see `pointcloud2_msg`)."""
        self.write(topic, stamp, pointcloud2_msg(self.store, stamp, cloud, frame_id=frame_id))

    def depth(
        self, topic: str, stamp: float, depth: np.ndarray, intrinsics: Any, *, frame_id: str,
        encoding: str = "16UC1", info_topic: str | None = None,
    ) -> None:  # fmt: skip
        """Write a depth Image and its CameraInfo (`<topic>/../camera_info` unless given)."""
        info_topic = info_topic or topic.rsplit("/", 1)[0] + "/camera_info"
        self.write(topic, stamp, image_msg(self.store, stamp, depth, frame_id=frame_id,
                                           encoding=encoding))  # fmt: skip
        self.write(info_topic, stamp, camera_info_msg(self.store, stamp, intrinsics,
                                                      frame_id=frame_id))  # fmt: skip

    def velodyne_scan(
        self, topic: str, stamp: float, packets: Sequence[tuple[float, bytes]], *, frame_id: str
    ) -> None:
        """Write a VelodyneScan."""
        self.write(topic, stamp, velodyne_scan_msg(self.store, stamp, packets, frame_id=frame_id))

    def tf(
        self, stamp: float, transforms: Sequence[tuple[str, str, np.ndarray]], *,
        static: bool = False,
    ) -> None:  # fmt: skip
        """Write a TFMessage on /tf or /tf_static."""
        self.write("/tf_static" if static else "/tf", stamp, tf_msg(self.store, stamp, transforms))

    def odometry(
        self, topic: str, stamp: float, matrix: np.ndarray, *, frame_id: str = "odom",
        child_frame_id: str = "base_link",
    ) -> None:  # fmt: skip
        """Write an Odometry."""
        msg = odometry_msg(self.store, stamp, matrix, frame_id=frame_id,
                           child_frame_id=child_frame_id)  # fmt: skip
        self.write(topic, stamp, msg)

    def markers(
        self, topic: str, stamp: float, circles: np.ndarray, *, frame_id: str, height: float = 0.5
    ) -> None:
        """Write a MarkerArray of obstacle cylinders (serialised by `octonav.sinks.markers`)."""
        from octonav.sinks.markers import MARKER_ARRAY, MarkerSerializer

        key = (frame_id, height)
        if key not in self._markers:
            self._markers[key] = MarkerSerializer(self.store, ros1=self.fmt == "ros1",
                                                  frame_id=frame_id, height=height)  # fmt: skip
        self.write_raw(topic, MARKER_ARRAY, stamp, self._markers[key].serialize(stamp, circles))

    def path_plan(self, topic: str, stamp: float, poses: np.ndarray, *, frame_id: str) -> None:
        """Write a nav_msgs/Path."""
        self.write(topic, stamp, path_msg(self.store, stamp, poses, frame_id=frame_id))


def write_velodyne_pcap(
    path: Path | str, packets: Sequence[tuple[float, bytes]], *, port: int = 2368
) -> None:
    """A libpcap capture of Velodyne UDP payloads (Ethernet/IPv4/UDP to `port`)."""
    import struct

    out = [struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, 1)]
    for stamp, payload in packets:
        udp = struct.pack(">HHHH", 2368, port, 8 + len(payload), 0) + payload
        ip = struct.pack(">BBHHHBBH4s4s", 0x45, 0, 20 + len(udp), 0, 0, 64, 17, 0,
                         bytes([192, 168, 1, 201]), bytes([255, 255, 255, 255]))  # fmt: skip
        frame = b"\xff" * 6 + b"\x60\x76\x88\x00\x00\x00" + b"\x08\x00" + ip + udp
        seconds, micros = int(stamp), int(round((stamp - int(stamp)) * 1e6))
        out.append(struct.pack("<IIII", seconds, micros, len(frame), len(frame)) + frame)
    Path(path).write_bytes(b"".join(out))


def write_frames(
    path: Path | str, frames: Sequence[Any], *, fmt: BagFormat | None = None,
    topic: str | None = None, encoding: str = "16UC1",
) -> Path:  # fmt: skip
    """Record `Frame`s as PointCloud2 or depth Image + CameraInfo, with /tf_static and /tf."""
    path = Path(path)
    with BagWriter(path, fmt=fmt) as bag:
        static_done = False
        for frame in frames:
            if frame.extrinsic is not None and not static_done:
                bag.tf(frame.stamp, [("base_link", frame.frame_id, frame.extrinsic)], static=True)
                static_done = True
            if frame.pose is not None:
                bag.tf(frame.stamp, [("odom", "base_link", frame.pose)])
            if frame.points is not None:
                names = frame.meta.get("fields", DEFAULT_FIELDS)
                cloud = as_structured(frame.points, names)
                bag.pointcloud(topic or "/points", frame.stamp, cloud, frame_id=frame.frame_id)
            else:
                bag.depth(topic or "/camera/depth/image_raw", frame.stamp, frame.depth,
                          frame.intrinsics, frame_id=frame.frame_id, encoding=encoding)  # fmt: skip
    return path
