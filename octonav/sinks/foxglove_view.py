"""A live view over the Foxglove WebSocket protocol (foxglove-sdk): scan, obstacles, plan, pose."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

SCAN, OBSTACLES, POSE, PLAN = (
    "/octonav/scan",
    "/octonav/obstacles",
    "/octonav/pose",
    "/octonav/plan",
)


def parse_address(address: str) -> tuple[str, int]:
    """`[HOST:]PORT` → (host, port); host defaults to 127.0.0.1."""
    host, _, port = address.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"--foxglove {address!r}: expected [HOST:]PORT") from None
    if not 0 <= number <= 65535:
        raise ValueError(f"--foxglove {address!r}: port must lie in 0..65535")
    return host or "127.0.0.1", number


def _stamp(seconds: float) -> Any:
    from foxglove.messages import Timestamp

    sec = int(math.floor(seconds))
    return Timestamp(sec=sec, nsec=int(round((seconds - sec) * 1e9)) % 1_000_000_000)


def _pose(x: float, y: float, z: float, yaw: float) -> Any:
    from foxglove.messages import Pose, Quaternion, Vector3

    turn = Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=turn)


class FoxgloveView:
    """Serves each processed frame: the scan (sensor frame), obstacle cylinders and the
    robot pose (plan frame, standard Foxglove schemas) and the plan line as JSON."""

    def __init__(self, address: str, *, frame: str = "odom") -> None:
        import foxglove
        from foxglove.channels import PointCloudChannel, PoseInFrameChannel, SceneUpdateChannel

        host, port = parse_address(address)
        self.frame = frame
        self.server = foxglove.start_server(name="octonav", host=host, port=port)
        self.port = self.server.port
        self.scan = PointCloudChannel(SCAN)
        self.obstacles = SceneUpdateChannel(OBSTACLES)
        self.pose = PoseInFrameChannel(POSE)
        self.plan = foxglove.Channel(PLAN, message_encoding="json")

    def publish(self, result: Any, plan_line: dict[str, Any] | None = None) -> None:
        """One frame's view (and its plan cycle, when one ran)."""
        from foxglove.messages import (
            CylinderPrimitive,
            PackedElementField,
            PackedElementFieldNumericType,
            PointCloud,
            PoseInFrame,
            SceneEntity,
            SceneUpdate,
            Vector3,
        )  # fmt: skip

        frame = result.frame
        stamp = _stamp(frame.stamp)
        log_time = int(frame.stamp * 1e9)
        if frame.points is not None:
            xyz = np.ascontiguousarray(frame.points[:, :3], dtype="<f4")
            f32 = PackedElementFieldNumericType.Float32
            fields = [PackedElementField(name=n, offset=4 * i, type=f32)
                      for i, n in enumerate("xyz")]  # fmt: skip
            self.scan.log(PointCloud(timestamp=stamp, frame_id=frame.frame_id or "sensor",
                                     pose=_pose(0, 0, 0, 0), point_stride=12, fields=fields,
                                     data=xyz.tobytes()), log_time=log_time)  # fmt: skip
        x, y, yaw = result.pose
        circles = result.memory if result.memory is not None else result.obstacles_map
        cylinders = [CylinderPrimitive(pose=_pose(float(c[0]), float(c[1]), 0.5, 0.0),
                                       size=Vector3(x=2 * float(c[2]), y=2 * float(c[2]), z=1.0))
                     for c in np.asarray(circles).reshape(-1, circles.shape[-1] or 3)]  # fmt: skip
        entity = SceneEntity(timestamp=stamp, frame_id=self.frame, id="obstacles",
                             cylinders=cylinders)  # fmt: skip
        self.obstacles.log(SceneUpdate(entities=[entity]), log_time=log_time)
        self.pose.log(PoseInFrame(timestamp=stamp, frame_id=self.frame,
                                  pose=_pose(x, y, 0.0, yaw)), log_time=log_time)  # fmt: skip
        if plan_line is not None:
            self.plan.log(json.dumps(plan_line).encode(), log_time=log_time)

    def close(self) -> None:
        """Stop serving."""
        self.server.stop()


__all__ = ["FoxgloveView", "parse_address"]
