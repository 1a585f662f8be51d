"""A live view over the Foxglove WebSocket protocol (foxglove-sdk), in standard Foxglove schemas.

Frames: the plan frame (`odom` or `map`), `base_link`, the sensor's own. Topics and schemas:
- `/tf` FrameTransforms: plan frame ← base_link (the pose), base_link ← sensor (the mount);
- `/octonav/scan` PointCloud: the scan (sensor frame, x y z float32);
- `/octonav/ground` PointCloud: the points perception took as ground (sensor frame);
- `/octonav/ground_plane` SceneUpdate: the fitted plane, a thin 4 m square in base_link;
- `/octonav/grid` Grid: the height grid in base_link, fields `height` (max z, NaN empty) and
  `obstacle` (1 = an obstacle cell), columns along x;
- `/octonav/obstacles` SceneUpdate: this frame's obstacle circles as cylinders (plan frame);
- `/octonav/tracks` SceneUpdate: the tracked obstacles the planner saw, velocity arrows;
- `/octonav/direction` SceneUpdate: the chosen direction, an arrow as long as the cycle walks;
- `/octonav/path` PosesInFrame: the planned path, the cycle's time-steps (plan frame);
- `/octonav/pose` PoseInFrame: the robot pose (plan frame);
- `/octonav/joints` JointStates: the 18 prismatic lengths (m) at the frame's time in the gait;
- `/octonav/plan` JSON: the plan.jsonl line of each plan cycle.
"""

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
TF, GROUND, GROUND_PLANE, GRID = "/tf", "/octonav/ground", "/octonav/ground_plane", "/octonav/grid"
TRACKS, DIRECTION, PATH, JOINTS = (
    "/octonav/tracks",
    "/octonav/direction",
    "/octonav/path",
    "/octonav/joints",
)
BASE_LINK = "base_link"
OBSTACLE_HEIGHT_M = 1.0  # the cylinders drawn for circles (the planner's obstacles have no height)
PLANE_SIZE_M = 4.0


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


def _quaternion(matrix: np.ndarray) -> tuple[float, float, float, float]:
    """x, y, z, w of a 3×3 rotation (Shepperd's method: stable for every rotation)."""
    m = np.asarray(matrix, dtype=np.float64)
    trace = float(np.trace(m))
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        return ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4)
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-12))
    q = [0.0, 0.0, 0.0]
    q[i], q[j], q[k] = s / 4, (m[j, i] + m[i, j]) / s, (m[k, i] + m[i, k]) / s
    return q[0], q[1], q[2], (m[k, j] - m[j, k]) / s


def _pose(x: float, y: float, z: float, yaw: float) -> Any:
    from foxglove.messages import Pose, Quaternion, Vector3

    turn = Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=turn)


def _cloud(stamp: Any, frame_id: str, xyz: np.ndarray) -> Any:
    """A foxglove.PointCloud of `(N, 3)` points, x y z float32."""
    from foxglove.messages import PackedElementField, PackedElementFieldNumericType, PointCloud

    data = np.ascontiguousarray(xyz[:, :3], dtype="<f4")
    f32 = PackedElementFieldNumericType.Float32
    fields = [PackedElementField(name=n, offset=4 * i, type=f32) for i, n in enumerate("xyz")]
    return PointCloud(timestamp=stamp, frame_id=frame_id, pose=_pose(0, 0, 0, 0),
                      point_stride=12, fields=fields, data=data.tobytes())  # fmt: skip


def _rgba(r: float, g: float, b: float, a: float = 1.0) -> Any:
    from foxglove.messages import Color

    return Color(r=r, g=g, b=b, a=a)


def _cylinders(circles: np.ndarray, colour: Any) -> list[Any]:
    from foxglove.messages import CylinderPrimitive, Vector3

    return [CylinderPrimitive(pose=_pose(float(c[0]), float(c[1]), OBSTACLE_HEIGHT_M / 2, 0.0),
                              size=Vector3(x=2 * float(c[2]), y=2 * float(c[2]),
                                           z=OBSTACLE_HEIGHT_M), color=colour)
            for c in circles]  # fmt: skip


def _arrow(x: float, y: float, z: float, heading: float, length: float, colour: Any) -> Any:
    from foxglove.messages import ArrowPrimitive

    head = min(0.25, 0.4 * length)
    return ArrowPrimitive(pose=_pose(x, y, z, heading), shaft_length=max(length - head, 1e-3),
                          shaft_diameter=0.04, head_length=head, head_diameter=0.12,
                          color=colour)  # fmt: skip


def _as_circles(array: Any, columns: int) -> np.ndarray:
    values = np.asarray(array, dtype=np.float64)
    return values.reshape(-1, values.shape[-1] if values.size else columns)


class FoxgloveView:
    """Serves each processed frame on the channels above (the module docstring).

    `mount` (base_link ← sensor, 4×4) places the sensor frame when the frames carry no
    extrinsic of their own (live): without it the scan is still served, in its own frame.
    """

    def __init__(
        self, address: str, *, frame: str = "odom", mount: np.ndarray | None = None
    ) -> None:
        import foxglove
        from foxglove.channels import (
            FrameTransformsChannel,
            GridChannel,
            JointStatesChannel,
            PointCloudChannel,
            PoseInFrameChannel,
            PosesInFrameChannel,
            SceneUpdateChannel,
        )

        host, port = parse_address(address)
        self.frame = frame
        self.mount = None if mount is None else np.asarray(mount, dtype=np.float64)
        self.server = foxglove.start_server(name="octonav", host=host, port=port)
        self.port = self.server.port
        self.tf = FrameTransformsChannel(TF)
        self.scan = PointCloudChannel(SCAN)
        self.ground = PointCloudChannel(GROUND)
        self.ground_plane = SceneUpdateChannel(GROUND_PLANE)
        self.grid = GridChannel(GRID)
        self.obstacles = SceneUpdateChannel(OBSTACLES)
        self.tracks = SceneUpdateChannel(TRACKS)
        self.direction = SceneUpdateChannel(DIRECTION)
        self.path = PosesInFrameChannel(PATH)
        self.pose = PoseInFrameChannel(POSE)
        self.joints = JointStatesChannel(JOINTS)
        self.plan = foxglove.Channel(PLAN, message_encoding="json")
        self._motion: tuple[float, Any] | None = None  # the gait being walked: its start, motion

    def publish(self, result: Any, plan_line: dict[str, Any] | None = None) -> None:
        """One frame's view (and its plan cycle, when one ran)."""
        frame = result.frame
        stamp = _stamp(frame.stamp)
        log_time = int(round(frame.stamp * 1e9))
        sensor_frame = frame.frame_id or "sensor"
        # A message is built only for a channel someone subscribed to: with no client the view
        # costs next to nothing per frame (the obstacles alone are 20 ms of Python objects).
        if self.tf.has_sinks():
            self._transforms(result, stamp, sensor_frame, log_time)
        if frame.points is not None and self.scan.has_sinks():
            self.scan.log(_cloud(stamp, sensor_frame, frame.points), log_time=log_time)
        detection = getattr(result, "detection", None)
        if detection is not None:
            self._perception(detection, frame, stamp, sensor_frame, log_time)
        self._obstacles(result, stamp, log_time)
        plan = getattr(result, "plan", None)
        if plan is not None:
            self._plan(result, plan, stamp, log_time)
        if self.joints.has_sinks():
            self._joints(result, frame.stamp, stamp, log_time)
        x, y, yaw = result.pose
        from foxglove.messages import PoseInFrame

        if self.pose.has_sinks():
            self.pose.log(PoseInFrame(timestamp=stamp, frame_id=self.frame,
                                      pose=_pose(x, y, 0.0, yaw)), log_time=log_time)  # fmt: skip
        if plan_line is not None and self.plan.has_sinks():
            self.plan.log(json.dumps(plan_line).encode(), log_time=log_time)

    def _transforms(self, result: Any, stamp: Any, sensor_frame: str, log_time: int) -> None:
        from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3

        def transform(parent: str, child: str, matrix: np.ndarray) -> Any:
            t = [float(v) for v in matrix[:3, 3]]
            qx, qy, qz, qw = _quaternion(matrix[:3, :3])
            return FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=child,
                                  translation=Vector3(x=t[0], y=t[1], z=t[2]),
                                  rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))  # fmt: skip

        x, y, yaw = result.pose
        planar = np.eye(4)
        planar[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
        planar[:2, 3] = (x, y)
        transforms = [transform(self.frame, BASE_LINK, planar)]
        extrinsic = getattr(result.frame, "extrinsic", None)
        mount = self.mount if extrinsic is None else np.asarray(extrinsic, dtype=np.float64)
        if mount is not None and sensor_frame != BASE_LINK:
            transforms.append(transform(BASE_LINK, sensor_frame, mount))
        self.tf.log(FrameTransforms(transforms=transforms), log_time=log_time)

    def _perception(
        self, detection: Any, frame: Any, stamp: Any, sensor_frame: str, log_time: int
    ) -> None:
        from foxglove.messages import CubePrimitive, SceneEntity, SceneUpdate, Vector3

        labels = np.asarray(getattr(detection, "labels", np.zeros(0)))
        points = frame.points
        if points is not None and len(labels) == len(points) and self.ground.has_sinks():
            ground = points[labels == 1]  # perception.LABEL_GROUND
            self.ground.log(_cloud(stamp, sensor_frame, ground), log_time=log_time)
        plane = getattr(detection, "ground", None)
        if plane is not None and plane.normal[2] > 1e-6 and self.ground_plane.has_sinks():
            normal = np.asarray(plane.normal, dtype=np.float64)
            # A rotation taking +z to the normal (about the axis z × n).
            axis = np.cross([0.0, 0.0, 1.0], normal)
            angle = math.atan2(float(np.linalg.norm(axis)), float(normal[2]))
            axis = axis / (np.linalg.norm(axis) or 1.0)
            half = angle / 2
            from foxglove.messages import Pose, Quaternion

            pose = Pose(position=Vector3(x=0.0, y=0.0, z=float(plane.height_m)),
                        orientation=Quaternion(x=float(axis[0] * math.sin(half)),
                                               y=float(axis[1] * math.sin(half)), z=0.0,
                                               w=math.cos(half)))  # fmt: skip
            cube = CubePrimitive(pose=pose, size=Vector3(x=PLANE_SIZE_M, y=PLANE_SIZE_M, z=0.005),
                                 color=_rgba(0.3, 0.8, 0.3, 0.3))  # fmt: skip
            entity = SceneEntity(timestamp=stamp, frame_id=BASE_LINK, id="ground", cubes=[cube])
            self.ground_plane.log(SceneUpdate(entities=[entity]), log_time=log_time)
        grid = getattr(detection, "grid", None)
        if grid is not None and grid.count.size and self.grid.has_sinks():
            self.grid.log(self._grid(grid, stamp), log_time=log_time)

    def _grid(self, grid: Any, stamp: Any) -> Any:
        """foxglove.Grid: columns along base_link x, rows along y; `height` f32, `obstacle` u8."""
        from foxglove.messages import (
            Grid,
            PackedElementField,
            PackedElementFieldNumericType,
            Vector2,
        )

        nx, ny = grid.shape
        cell = np.zeros((ny, nx), dtype=[("height", "<f4"), ("obstacle", "u1")])
        cell["height"] = np.asarray(grid.max, dtype=np.float32).T  # NaN where empty
        obstacle = np.asarray(grid.obstacle)
        if obstacle.shape == (nx, ny):
            cell["obstacle"] = obstacle.T
        kinds = PackedElementFieldNumericType
        fields = [PackedElementField(name="height", offset=0, type=kinds.Float32),
                  PackedElementField(name="obstacle", offset=4, type=kinds.Uint8)]  # fmt: skip
        return Grid(timestamp=stamp, frame_id=BASE_LINK,
                    pose=_pose(float(grid.x_min), float(grid.y_min), 0.0, 0.0),
                    column_count=nx, cell_size=Vector2(x=grid.resolution, y=grid.resolution),
                    row_stride=nx * cell.itemsize, cell_stride=cell.itemsize, fields=fields,
                    data=cell.tobytes())  # fmt: skip

    def _obstacles(self, result: Any, stamp: Any, log_time: int) -> None:
        from foxglove.messages import SceneEntity, SceneUpdate

        if self.obstacles.has_sinks():
            seen = _as_circles(result.obstacles_map, 3)
            entity = SceneEntity(timestamp=stamp, frame_id=self.frame, id="obstacles",
                                 cylinders=_cylinders(seen, _rgba(0.9, 0.3, 0.2, 0.8)))  # fmt: skip
            self.obstacles.log(SceneUpdate(entities=[entity]), log_time=log_time)
        memory = getattr(result, "memory", None)
        if memory is None or not self.tracks.has_sinks():
            return
        tracks = _as_circles(memory, 5)
        moving = tracks[np.hypot(tracks[:, 3], tracks[:, 4]) > 0.05] if tracks.shape[1] >= 5 else []
        arrows = [_arrow(float(t[0]), float(t[1]), OBSTACLE_HEIGHT_M, math.atan2(t[4], t[3]),
                         float(np.hypot(t[3], t[4])), _rgba(1.0, 0.8, 0.1))
                  for t in moving]  # fmt: skip
        entity = SceneEntity(timestamp=stamp, frame_id=self.frame, id="tracks",
                             cylinders=_cylinders(tracks, _rgba(0.2, 0.5, 0.9, 0.5)),
                             arrows=arrows)  # fmt: skip
        self.tracks.log(SceneUpdate(entities=[entity]), log_time=log_time)

    def _plan(self, result: Any, plan: Any, stamp: Any, log_time: int) -> None:
        from foxglove.messages import PosesInFrame, SceneEntity, SceneUpdate

        x, y, yaw = result.pose
        decision = plan.decision
        arrows = []
        if decision is not None and getattr(decision, "index", 0) >= 0:
            length = max(float(plan.distance_m), 0.2)
            arrows = [_arrow(x, y, 0.3, float(decision.heading), length, _rgba(0.1, 0.9, 0.2))]
        entity = SceneEntity(timestamp=stamp, frame_id=self.frame, id="direction", arrows=arrows)
        if self.direction.has_sinks():
            self.direction.log(SceneUpdate(entities=[entity]), log_time=log_time)
        steps = np.asarray(plan.steps, dtype=np.float64).reshape(-1, 2)
        heading = float(decision.heading) if decision is not None else yaw
        poses = [_pose(x, y, 0.0, heading)] + [_pose(float(a), float(b), 0.0, heading)
                                               for a, b in steps]  # fmt: skip
        if self.path.has_sinks():
            self.path.log(PosesInFrame(timestamp=stamp, frame_id=self.frame, poses=poses),
                          log_time=log_time)  # fmt: skip
        motion = getattr(result, "motion", None)
        if motion is not None:
            self._motion = (float(result.frame.stamp), motion)

    def _joints(self, result: Any, seconds: float, stamp: Any, log_time: int) -> None:
        """The gait's 18 lengths at this frame's time into the cycle being walked (held after)."""
        from foxglove.messages import JointState, JointStates

        if self._motion is None:
            return
        began, motion = self._motion
        times = np.asarray(motion.times)
        if not len(times):
            return
        k = int(np.clip(np.searchsorted(times, seconds - began), 0, len(times) - 1))
        joints = np.asarray(motion.joints)
        a, b = max(k - 1, 0), min(k + 1, len(times) - 1)
        dt = float(times[b] - times[a])
        velocity = (joints[b] - joints[a]) / dt if dt > 0 else np.zeros(joints.shape[1])
        states = [JointState(name=str(name), position=float(joints[k, i]),
                             velocity=float(velocity[i]))
                  for i, name in enumerate(motion.joint_names)]  # fmt: skip
        self.joints.log(JointStates(timestamp=stamp, joints=states), log_time=log_time)

    def close(self) -> None:
        """Stop serving."""
        self.server.stop()


__all__ = ["FoxgloveView", "parse_address"]
