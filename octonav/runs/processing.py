"""The per-frame pipeline: perception → map-frame obstacles → planner → locomotion."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from octonav.runs.dead_reckoning import CommandedPath, compose
from octonav.runs.odometry import Odometry, PoseEstimate, pose_record
from octonav.runs.safety import navigator_stop, perception_failure
from octonav.sources import Frame
from perception.errors import PerceptionError

if TYPE_CHECKING:  # types only: the stages are imported when a pipeline needs them
    from locomotion import CycleMotion, GaitState, RobotModel
    from octonav.config import RobotConfig
    from perception import Detection, PerceptionConfig
    from perception.memory import ObstacleMemory
    from planning import CyclePlan, Navigator


@dataclass(frozen=True)
class FrameResult:
    """What one frame produced: obstacles (base_link and map), and a plan cycle when one ran."""

    frame: Frame
    detection: Detection
    obstacles_map: np.ndarray  # (M, 3) x, y, r in the plan frame: this frame's detections
    pose: tuple[float, float, float]  # robot x, y, yaw in the plan frame
    plan: CyclePlan | None = None  # on plan-cycle frames
    motion: CycleMotion | None = None  # when the cycle walked
    locomotion_error: str = ""
    timing_ms: dict[str, float] = field(default_factory=dict)
    decided_at: float = 0.0  # time.monotonic() when obstacles and plan were known (before the gait)
    memory: np.ndarray | None = None  # (K, 5) x, y, r, vx, vy: tracked obstacles the planner saw
    odometry: PoseEstimate | None = None  # where the pose came from (None: the frame's own)


def yaw_of(matrix: np.ndarray) -> float:
    """Heading (rad) of a 4×4 pose about z."""
    return math.atan2(matrix[1, 0], matrix[0, 0])


def circles_to_frame(circles: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """Circles `(M, 3+)` from base_link into the frame of `pose` (x, y, yaw)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.array(circles, dtype=np.float64).reshape(-1, circles.shape[-1] if circles.size else 3)
    bx, by = out[:, 0].copy(), out[:, 1].copy()
    out[:, 0], out[:, 1] = x + c * bx - s * by, y + s * bx + c * by
    return out


def detect_frame(frame: Frame, config: PerceptionConfig) -> Detection:
    """`perception.detect` on a frame: its points (x, y, z, intensity) or depth, its extrinsic."""
    from perception import detect

    if frame.points is not None:
        return detect(frame.points[:, :4], config, extrinsic=frame.extrinsic)
    if frame.depth is None:
        raise ValueError(f"{frame.source}: {frame.topic}: frame holds neither points nor depth")
    return detect(frame.depth, config, intrinsics=frame.intrinsics, extrinsic=frame.extrinsic)


def detect_record_and_labels(
    frame: Frame, config: PerceptionConfig
) -> tuple[dict[str, Any], np.ndarray]:
    """The JSON line and per-point labels of one frame."""
    detection = detect_frame(frame, config)
    return detection_record(frame, detection), detection.labels


def detection_record(frame: Frame, detection: Detection) -> dict[str, Any]:
    """The `octonav detect` JSON line of one frame."""
    ground = detection.ground
    return {
        "stamp": frame.stamp,
        "source": frame.source,
        "topic": frame.topic,
        "frame_id": "base_link",
        "status": detection.status,
        "message": detection.message,
        "obstacles": [
            {"x": x, "y": y, "r": r} for x, y, r in rounded(detection.circles, 3)
        ],
        "ground": None
        if ground is None
        else {"normal": [round(float(v), 6) for v in ground.normal],
              "offset": round(float(ground.offset), 6),
              "tilt_deg": round(ground.tilt_deg, 3), "height_m": round(ground.height_m, 4)},
        "timing_ms": {k: round(float(v), 3) for k, v in detection.timing_ms.items()},
    }  # fmt: skip


def rounded(rows: Any, columns: int | None = None, digits: int = 4) -> list[list[float]]:
    """Rows of an array as lists of Python floats rounded to `digits` (its first `columns`).

    One numpy pass, not a `round()` per value: a plan line of 200 circles cost ~6 ms of the
    live loop's time in Python. numpy rounds x·10ᵈ half to even, `round()` the exact binary
    value: they agree but on a few exact decimal ties (a 10⁻⁴ difference, never more).
    """
    values = np.asarray(rows, dtype=np.float64)
    values = values.reshape(-1, values.shape[-1] if values.ndim > 1 else (columns or 1))
    if columns is not None:
        values = values[:, :columns]
    return np.round(values, digits).tolist()  # type: ignore[no-any-return]


def _planned_obstacles(result: FrameResult) -> np.ndarray:
    """What the planner saw: the memory `(K, 5)` when kept, else this frame's circles."""
    return result.obstacles_map[:, :3] if result.memory is None else result.memory


class Pipeline:
    """One code path for `plan` and `live`: call `process(frame)` per frame, in time order.

    The robot pose comes from the frame (`/tf` or Odometry: `map ← base_link`, else
    `odom ← base_link`, so map and odom coincide when a recording has only one of them),
    else it stays at `start` (a sensor that did not move). The planner runs once per plan
    cycle (`planner.cycle_s` of frame time); each cycle's direction is walked by the tripod
    gait (`locomotion.walk_cycle`) when the robot config has a locomotion section.
    """

    def __init__(
        self, robot: RobotConfig, perception_config: PerceptionConfig,
        target: tuple[float, float] | None,
        frame: str = "odom", *, start: tuple[float, float, float] = (0.0, 0.0, 0.0),
        max_cycles: int = 100, walk: bool = True, memory: bool = False,
        odometry: Odometry | None = None,
    ) -> None:  # fmt: skip
        if frame not in ("map", "odom"):
            raise ValueError(f"plan frame must be 'map' or 'odom', not {frame!r}")
        self.robot = robot
        self.config = perception_config
        self.frame = frame
        self.start = start
        self.navigator: Navigator | None = None
        self.target = target
        self.model: RobotModel | None = None
        self.gait: GaitState | None = None
        self.next_plan: float | None = None
        # Tracks give ids and velocities across frames; the memory keeps what left the view,
        # wall chains in a static layer (not tracked one circle at a time).
        self.tracker = self._new_memory() if memory else None
        self.odometry = odometry  # None: the frame's pose as the source gave it
        self.last_pose = start
        self.last_stamp: float | None = None  # of the previous frame: a frame older is stale
        self.had_pose = False  # a pose was seen: a frame without one has lost odometry
        # The walks commanded (frame clock): a pose registered on an older scan is brought up
        # to the frame by the motion commanded since that scan.
        self.commanded = CommandedPath()
        # When a cycle's command reaches the robot, in the frames' clock: None = at the frame's
        # stamp (a recording); live sets the host clock (its plan takes a while under load).
        self.command_clock: Callable[[], float] | None = None
        # False: the robot does not walk these commands (a replayed recording walks its own):
        # a lagging pose is used as registered.
        self.dead_reckoning = True
        if target is not None:
            from planning import Navigator

            self.navigator = Navigator(robot.planner, np.asarray(target, float), max_cycles)
        if target is not None and walk and robot.locomotion:
            from locomotion import LocomotionConfig, RobotModel, initial_state

            self.model = RobotModel.from_config(LocomotionConfig.model_validate(robot.locomotion))
            self.gait = initial_state(self.model)

    def _new_memory(self) -> ObstacleMemory:
        # imported here: `detect` and memory-less runs need no tracker (scipy; start-up)
        from perception.memory import ObstacleMemory, static_config_for

        return ObstacleMemory(static=static_config_for(self.config))

    def pose_of(self, frame: Frame) -> tuple[float, float, float]:
        """Robot x, y, yaw in the plan frame."""
        if frame.pose is None:
            return self.start
        return float(frame.pose[0, 3]), float(frame.pose[1, 3]), yaw_of(frame.pose)

    def remember(
        self, frame: Frame, obstacles: np.ndarray, pose: tuple[float, float, float]
    ) -> np.ndarray:
        """This frame's circles folded into the map-frame memory: `(K, 5)` x, y, r, vx, vy."""
        if self.tracker is None:
            return np.column_stack([obstacles[:, :3], np.zeros((len(obstacles), 2))])
        from perception.memory import observe, view_of

        extrinsic = self.config.extrinsic if frame.extrinsic is None else frame.extrinsic
        intrinsics = frame.intrinsics if frame.depth is not None else None
        view = view_of(self.config, extrinsic, intrinsics=intrinsics)
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        sensor_xy = np.array([x + c * extrinsic[0, 3] - s * extrinsic[1, 3],
                              y + s * extrinsic[0, 3] + c * extrinsic[1, 3]])  # fmt: skip
        try:
            return observe(self.tracker, view, obstacles[:, :3], sensor_xy, yaw, frame.stamp)
        except PerceptionError:  # time went back (a looped or re-stamped source): start afresh
            self.tracker = self._new_memory()
            return observe(self.tracker, view, obstacles[:, :3], sensor_xy, yaw, frame.stamp)

    def process(self, frame: Frame) -> FrameResult:
        """Perceive, and on plan-cycle frames plan and walk."""
        clock = time.perf_counter
        t0 = clock()
        estimate, registered, lost = None, None, ""
        if self.odometry is not None:
            mount = self.config.extrinsic if frame.extrinsic is None else frame.extrinsic
            registered = self.odometry.estimate(frame, mount)
            estimate = self.fresh(registered, frame)
            lost = estimate.failure
            frame = replace(frame, pose=estimate.pose)
        t_odo = clock()
        detection = detect_frame(frame, self.config)
        t1 = clock()
        # Without a pose this frame, its circles are placed at the last known pose but not
        # remembered: a guessed pose would smear the map.
        pose = self.last_pose if lost else self.pose_of(frame)
        self.last_pose = pose
        obstacles = circles_to_frame(detection.circles, pose)
        failure = self.failure(frame, detection)
        failure = lost or failure  # odometry failed: the robot stops rather than walk on a guess
        if failure is not None and self.next_plan is not None and frame.stamp < self.next_plan:
            self.next_plan = None  # never keep walking a plan made before perception failed
        due = self.next_plan is None or frame.stamp >= self.next_plan - 1e-9
        # No registration yet (the worker has the first scans): no plan, the robot waits.
        due = due and not (estimate is not None and estimate.waiting)
        navigator = self.navigator if due else None
        plan = motion = None
        error = ""
        timing = {"perception": (t1 - t_odo) * 1e3}
        transform_s = clock() - t1
        decided_at = 0.0
        if navigator is not None and failure is not None:
            # A stop needs no map: it is decided before the memory update (the tracker's
            # time), which then runs as on any frame.
            t2 = clock()
            plan = navigator_stop(navigator, self.robot.planner, self.target, failure)
            timing["planning"] = (clock() - t2) * 1e3
            decided_at = time.monotonic()
        t_map = clock()
        remembered = (np.column_stack([obstacles[:, :3], np.zeros((len(obstacles), 2))])
                      if lost else self.remember(frame, obstacles, pose))  # fmt: skip
        timing["transform"] = (transform_s + clock() - t_map) * 1e3
        if estimate is not None:
            timing["odometry"] = (t_odo - t0) * 1e3
        if plan is None:
            decided_at = time.monotonic()
        if navigator is not None:
            t2 = clock()
            if (
                plan is None
                and failure is None
                and registered is not None
                and (self.command_clock is not None)
            ):
                # Live: plan on where the robot is as the command goes out (it walked on while
                # this scan was perceived), not where it was at the scan.
                estimate = self.fresh(registered, frame, at=self.command_clock())
                failure = estimate.failure or None
                if estimate.pose is not None:
                    pose = (float(estimate.pose[0, 3]), float(estimate.pose[1, 3]),
                            yaw_of(estimate.pose))  # fmt: skip
            if plan is None:
                if failure is None:
                    plan = navigator.step(np.array(pose[:2]), pose[2], remembered)
                else:  # fail-safe: no switch walks blind (nor on a guessed pose)
                    plan = navigator_stop(navigator, self.robot.planner, self.target, failure)
                timing["planning"] = (clock() - t2) * 1e3
                decided_at = time.monotonic()
            t3 = clock()
            model, gait, decision = self.model, self.gait, plan.decision
            if model is not None and gait is not None and decision is not None and plan.distance_m:
                from locomotion import LocomotionError, walk_cycle

                heading = decision.heading - pose[2]
                try:
                    motion = walk_cycle(model, gait, heading, plan.distance_m)
                    self.gait = motion.state
                except LocomotionError as exc:
                    error = str(exc)
                timing["locomotion"] = (clock() - t3) * 1e3
            commanded = frame.stamp if self.command_clock is None else self.command_clock()
            if motion is not None:
                self.commanded.walk(commanded, motion.times, motion.body_xy)
            else:  # a cycle that walks nothing stops the robot (live sends `stop`)
                self.commanded.halt(commanded)
            # One replanning rule (plan, batch, live, closed loop): the next cycle starts when the
            # gait has walked this one; a cycle that walks nothing lasts `planner.cycle_s`. A
            # stopped robot plans again on the next good frame, not a plan cycle later.
            self.next_plan = (
                None if failure else frame.stamp + cycle_duration(plan, motion, self.robot.planner)
            )
        # After this frame's decision (a frame that plans nothing decides once its obstacles
        # are known): a pending route search goes on, one bounded share a frame, and the scan
        # goes to the odometry worker. Neither delays what the frame decided.
        if not due and self.navigator is not None and self.navigator.searching:
            t_search = clock()
            self.navigator.advance_search()
            timing["route_search"] = (clock() - t_search) * 1e3
        if self.odometry is not None:
            t_hand = clock()
            self.odometry.hand_over()
            if estimate is not None:
                timing["odometry"] += (clock() - t_hand) * 1e3
        timing["total"] = (clock() - t0) * 1e3
        return FrameResult(
            frame,
            detection,
            obstacles,
            pose,
            plan,
            motion,
            error,
            timing,
            decided_at,
            remembered,
            estimate,
        )

    def fresh(
        self, estimate: PoseEstimate, frame: Frame, *, at: float | None = None
    ) -> PoseEstimate:
        """`estimate` (registered on scan `estimate.scan`) brought up to `at` (default the
        frame's stamp) by the motion commanded since, or an odometry failure when it is older
        than `max_lag_s` or that motion longer than `max_predicted_m`."""
        if estimate.pose is None or estimate.stamp is None or self.odometry is None:
            return estimate
        at = frame.stamp if at is None else at
        lag_s = max(at - estimate.stamp, 0.0)
        lag = replace(estimate, lag_s=lag_s,
                      lag_scans=max(frame.index - (estimate.scan or 0), 0))  # fmt: skip
        config = self.odometry.config
        body = self.commanded.between(estimate.stamp, at) if self.dead_reckoning else np.zeros(2)
        fresh = replace(lag, pose=compose(estimate.pose, body),
                        predicted_m=float(np.hypot(*body)))  # fmt: skip
        why = ""
        if lag_s > config.max_lag_s:
            why = f"{lag_s:.2f} s ({lag.lag_scans} scans) old (> {config.max_lag_s:g} s)"
        elif fresh.predicted_m > config.max_predicted_m:
            why = (f"{fresh.predicted_m:.2f} m of commanded motion behind "
                   f"(> {config.max_predicted_m:g} m)")  # fmt: skip
        self.odometry.note(fresh, lagged=bool(why))
        if why:
            failure = f"odometry failed: the newest registered pose is {why}: not walking on it"
            return replace(fresh, pose=None, failure=failure)
        return fresh

    def halt(self, stamp: float) -> None:
        """The robot was told to stop at `stamp` (a watchdog or perception stop in live)."""
        self.commanded.halt(stamp)

    def failure(self, frame: Frame, detection: Any) -> str | None:
        """Why this frame must not be walked on (perception, a stale frame, lost odometry)."""
        previous, self.last_stamp = self.last_stamp, frame.stamp
        self.had_pose, lost = self.had_pose or frame.pose is not None, self.had_pose
        if previous is not None and frame.stamp < previous - 1e-9:
            return f"stale frame: stamp {frame.stamp:.6f} s is older than the last {previous:.6f} s"
        if frame.pose is None and lost:
            return "odometry lost: this frame has no pose, earlier frames had one"
        return perception_failure(detection)

    @staticmethod
    def plan_record(result: FrameResult) -> dict[str, Any]:
        """The `plan.jsonl` line of a plan-cycle frame."""
        plan = result.plan
        if plan is None:
            raise ValueError(f"plan_record: frame at {result.frame.stamp} s ran no plan cycle")
        decision = plan.decision
        heading = None if decision is None or decision.index < 0 else decision.heading
        return {
            "stamp": result.frame.stamp,
            "cycle": plan.cycle,
            "status": plan.status,
            "mode": plan.mode,
            "reason": plan.reason,
            "perception": getattr(result.detection, "status", None),
            "pose": {
                "x": result.pose[0],
                "y": result.pose[1],
                "yaw": result.pose[2],
                "predicted_m": _predicted(result),
            },
            **pose_fields(result),
            "direction_rad": heading,
            "direction_base_link_rad": None if heading is None else heading - result.pose[2],
            "distance_m": plan.distance_m,
            "goal": [float(v) for v in plan.goal],
            "path": rounded(plan.steps, 2),
            "obstacles": rounded(_planned_obstacles(result)),
            "gait_steps": None if result.motion is None else result.motion.gait_steps,
            "locomotion_error": result.locomotion_error or None,
        }


def _predicted(result: FrameResult) -> float:
    estimate = result.odometry
    return 0.0 if estimate is None else round(estimate.predicted_m, 4)


def pose_fields(result: FrameResult) -> dict[str, Any]:
    """`pose_source` (recording, lidar, none; frame = the source's own), odometry failure and,
    for lidar, `odometry`: the scan the pose was registered on, its lag, the motion predicted."""
    estimate = result.odometry
    record = pose_record(estimate) or {"source": "frame"}
    out = {"pose_source": record["source"], "odometry_failure": record.get("failure")}
    if "scan" in record:
        out["odometry"] = {k: record[k] for k in ("scan", "lag_scans", "lag_s", "predicted_m")}
    return out


def cycle_duration(plan: Any, motion: Any, planner: Any) -> float:
    """How long a plan cycle lasts: its gait's walk, else its time-steps, else `cycle_s`."""
    if motion is not None and len(motion.times):
        return float(motion.times[-1])
    if plan is not None and len(plan.steps):
        return float(len(plan.steps) * plan.step_s)
    return float(planner.cycle_s)
