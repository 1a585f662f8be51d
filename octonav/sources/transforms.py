"""A small TF buffer: static extrinsics and interpolated robot poses from /tf and Odometry."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from octonav.sources.msgtypes import stamp_seconds


def matrix_of(translation: Any, rotation: Any) -> np.ndarray:
    """4×4 matrix from a geometry_msgs Vector3/Point and Quaternion."""
    matrix = np.eye(4)
    quat = [rotation.x, rotation.y, rotation.z, rotation.w]
    if np.linalg.norm(quat) > 0:
        matrix[:3, :3] = Rotation.from_quat(quat).as_matrix()
    matrix[:3, 3] = translation.x, translation.y, translation.z
    return matrix


class TransformBuffer:
    """Transforms `parent ← child`; static ones chained, dynamic ones interpolated in time."""

    def __init__(self) -> None:
        self.static: dict[str, tuple[str, np.ndarray]] = {}
        self._dynamic: dict[tuple[str, str], list[tuple[float, np.ndarray]]] = defaultdict(list)

    def add_tf(self, msg: Any, *, static: bool) -> None:
        """Add every transform of a tf2_msgs/TFMessage."""
        for item in msg.transforms:
            parent = item.header.frame_id.lstrip("/")
            child = item.child_frame_id.lstrip("/")
            matrix = matrix_of(item.transform.translation, item.transform.rotation)
            if static:
                self.static[child] = (parent, matrix)
            else:
                self._dynamic[(parent, child)].append((stamp_seconds(item.header.stamp), matrix))

    def add_odometry(self, msg: Any) -> None:
        """Add the pose of a nav_msgs/Odometry as a dynamic transform."""
        parent = msg.header.frame_id.lstrip("/") or "odom"
        child = msg.child_frame_id.lstrip("/") or "base_link"
        pose = msg.pose.pose
        matrix = matrix_of(pose.position, pose.orientation)
        self._dynamic[(parent, child)].append((stamp_seconds(msg.header.stamp), matrix))

    def extrinsic(self, frame_id: str, *, base: str = "base_link") -> np.ndarray | None:
        """`base ← frame_id` from static transforms, or None when they do not connect."""
        frame_id = frame_id.lstrip("/")
        if frame_id == base:
            return np.eye(4)
        matrix, frame, seen = np.eye(4), frame_id, set()
        while frame in self.static and frame not in seen:
            seen.add(frame)
            parent, step = self.static[frame]
            matrix = step @ matrix
            if parent == base:
                return matrix
            frame = parent
        return None

    def pose(self, stamp: float, *, child: str = "base_link") -> np.ndarray | None:
        """`map|odom ← child` at `stamp`, interpolated (held at the ends); None without data."""
        for parent in ("map", "odom"):
            samples = self._dynamic.get((parent, child))
            if samples:
                return interpolate(samples, stamp)
        return None


def interpolate(samples: list[tuple[float, np.ndarray]], stamp: float) -> np.ndarray:
    """Pose at `stamp` from time-stamped 4×4 samples: linear in position, slerp in rotation."""
    samples = sorted(samples, key=lambda s: s[0])
    times = np.array([t for t, _ in samples])
    if len(samples) == 1 or stamp <= times[0]:
        return samples[0][1].copy()
    if stamp >= times[-1]:
        return samples[-1][1].copy()
    i = int(np.searchsorted(times, stamp))
    (t0, a), (t1, b) = samples[i - 1], samples[i]
    w = (stamp - t0) / (t1 - t0) if t1 > t0 else 0.0
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([a[:3, :3], b[:3, :3]]))
    out = np.eye(4)
    out[:3, :3] = slerp([w]).as_matrix()[0]
    out[:3, 3] = (1 - w) * a[:3, 3] + w * b[:3, 3]
    return out
