"""Where the robot is: the recording's /tf or Odometry, KISS-ICP LiDAR odometry, or nothing."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from octonav.runs.observability import horizontal_observability

log = logging.getLogger(__name__)

MODES = ("auto", "recording", "lidar", "none")
RECORDING, LIDAR, NONE = "recording", "lidar", "none"
READY_S = 120.0  # longest start of the odometry worker process (imports, on a busy machine)


class OdometryError(ValueError):
    """A mode that cannot work on this source (unknown, lidar on depth, no /tf pose)."""


@dataclass(frozen=True)
class OdometryConfig:
    """KISS-ICP settings and the checks that turn a bad registration into a failure."""

    voxel_size_m: float = 0.5
    min_range_m: float = 0.5
    max_range_m: float = 100.0
    # Points below this height in base_link (base_link sits on the ground) are left out: the
    # rings a LiDAR draws on a flat floor move with the sensor and pull ICP toward standing still.
    min_height_m: float = 0.25
    min_points: int = 300  # fewer points above the floor: nothing to register against
    # Below this the scan pins horizontal motion down along one direction only (a bare
    # corridor, a long wall: `horizontal_observability`); ICP would slide along it unseen
    # (10.9 m of an 11.5 m corridor walk lost, metres along a wall with doors). Such a scan
    # is left out: the pose is the last registration plus the commanded motion, within
    # max_lag_s and max_predicted_m (a doorway's few scans); before any registration it is
    # a failure. Simulated halls and yards give 0.62-0.99, the scans in a doorway down to
    # 0.11, a bare corridor 0.0, a wall with doors across the way 0.004-0.055.
    min_observability: float = 0.08
    max_step_m: float = 1.0  # a larger jump between two scans is a diverged registration
    max_turn_deg: float = 30.0  # ... as is a larger turn
    threads: int = 1  # KISS-ICP's registration threads: one core stays free for the receiver
    # How old the newest registered pose may be (its scan's stamp to the frame's) and how far
    # the motion commanded since may move it before a plan refuses it as an odometry failure.
    # Within both, the prediction's error is the gait's slip over that walk, not the age (on
    # the loaded 2-core test machine the niced worker lags 0.5-2 s, walking 0.1-0.35 m). Past
    # them the worker is stalled or the robot would walk blind on dead reckoning: it stops.
    max_lag_s: float = 3.0
    max_predicted_m: float = 0.75  # one plan cycle's walk


@dataclass(frozen=True)
class PoseEstimate:
    """`odom ← base_link` (4×4) of one frame, where it came from, or why there is none."""

    pose: np.ndarray | None
    source: str  # recording | lidar | none
    failure: str = ""  # why lidar odometry could not place this frame
    scan: int | None = None  # index of the scan the pose was registered on (lidar)
    stamp: float | None = None  # ... and its stamp (s)
    lag_scans: int = 0  # scans between that one and the frame the pose is used for
    lag_s: float = 0.0  # ... and the time between them
    predicted_m: float = 0.0  # how far the commanded motion since that scan moved the pose
    left_out: str = ""  # why this scan was not registered (the previous pose holds)

    @property
    def waiting(self) -> bool:
        """LiDAR odometry has registered nothing yet (not failed either): no pose to walk on."""
        return self.source == LIDAR and self.pose is None and not self.failure


def pose_record(estimate: PoseEstimate | None) -> dict[str, Any] | None:
    """The `odometry` field of plan.jsonl / obstacles.jsonl lines."""
    if estimate is None:
        return None
    pose = estimate.pose
    out: dict[str, Any] = {"source": estimate.source}
    if pose is not None:
        out.update(x=round(float(pose[0, 3]), 5), y=round(float(pose[1, 3]), 5),
                   yaw=round(math.atan2(pose[1, 0], pose[0, 0]), 6))  # fmt: skip
    if estimate.failure:
        out["failure"] = estimate.failure
    if estimate.scan is not None:
        out.update(scan=estimate.scan, lag_scans=estimate.lag_scans, lag_s=round(estimate.lag_s, 4),
                   predicted_m=round(estimate.predicted_m, 4))  # fmt: skip
    return out


class LidarOdometry:
    """KISS-ICP on each scan (sensor frame); poses as `odom ← base_link`, odom = the first scan."""

    def __init__(self, config: OdometryConfig | None = None, *, seed: int = 0) -> None:
        from kiss_icp.config import KISSConfig
        from kiss_icp.kiss_icp import KissICP

        self.config = config or OdometryConfig()
        kiss = KISSConfig()
        kiss.data.deskew = False  # most sources give no per-point times
        kiss.data.min_range = self.config.min_range_m
        kiss.data.max_range = self.config.max_range_m
        kiss.mapping.voxel_size = self.config.voxel_size_m
        kiss.registration.max_num_threads = self.config.threads
        self.icp = KissICP(kiss)
        self.mount: np.ndarray | None = None  # base_link ← sensor of the first scan
        self.scans = 0  # registered
        self.degenerate = 0  # left out: they pin motion down along one direction only
        self.left_out = 0  # ... since the last registration
        self.failures = 0
        self.last_failure = ""
        # KISS-ICP keeps the first point of each voxel; shuffled, that is not always the same
        # sensor-relative spot (which biases a slow robot's registrations toward zero motion).
        self.rng = np.random.default_rng(seed)

    def update(self, points: np.ndarray, mount: np.ndarray) -> PoseEstimate:
        """Register one scan `(N, 3+)` in the sensor frame with `mount` = base_link ← sensor."""
        if self.mount is None:
            self.mount = np.asarray(mount, dtype=np.float64)
        xyz = np.asarray(points[:, :3], dtype=np.float64)
        xyz = xyz[np.isfinite(xyz).all(axis=1)]
        base = xyz @ self.mount[:3, :3].T + self.mount[:3, 3]  # base_link: z is the height
        above = base[:, 2] >= self.config.min_height_m
        xyz = np.ascontiguousarray(xyz[above])
        if len(xyz) < self.config.min_points:
            return self._fail(
                f"odometry failed: {len(xyz)} LiDAR points above the floor (< "
                f"{self.config.min_points}): a featureless scene gives no pose"
            )
        seen = horizontal_observability(base[above])
        if seen < self.config.min_observability:
            why = (f"the scan pins motion down along one direction only (observability "
                   f"{seen:.2f} < {self.config.min_observability:g}: a bare corridor or a "
                   f"long wall)")  # fmt: skip
            if not self.scans:
                return self._fail(f"odometry failed: {why}; no registration to go on from")
            self.degenerate += 1
            self.left_out += 1
            return PoseEstimate(None, LIDAR, left_out=why)
        before = self.icp.last_pose.copy()
        per_scan = self.icp.last_delta.copy()
        if self.left_out:  # constant velocity across the scans left out, as KISS-ICP predicts
            self.icp.last_delta = np.linalg.matrix_power(per_scan, self.left_out + 1)
        xyz = xyz[self.rng.permutation(len(xyz))]
        self.icp.register_frame(xyz, np.zeros(len(xyz)))
        if self.left_out:  # its delta spans them all: predict the next scan from one scan's
            self.icp.last_delta, self.left_out = per_scan, 0
        step = np.linalg.inv(before) @ self.icp.last_pose
        moved = float(np.linalg.norm(step[:3, 3]))
        turned = math.degrees(math.acos(np.clip((np.trace(step[:3, :3]) - 1) / 2, -1.0, 1.0)))
        if self.scans and (moved > self.config.max_step_m or turned > self.config.max_turn_deg):
            self.icp.last_pose, self.icp.last_delta = before, np.eye(4)
            return self._fail(
                f"odometry failed: registration jumped {moved:.2f} m, {turned:.1f}° in one scan"
            )
        self.scans += 1
        return PoseEstimate(self.mount @ self.icp.last_pose @ np.linalg.inv(self.mount), LIDAR)

    def _fail(self, why: str) -> PoseEstimate:
        self.failures += 1
        self.last_failure = why
        self.icp.last_delta = np.eye(4)  # the robot stops: predict no motion for the next scan
        return PoseEstimate(None, LIDAR, why)

    def report(self) -> dict[str, Any]:
        """live.json's `odometry` block."""
        return {"source": LIDAR, "scans_registered": self.scans, "failures": self.failures,
                "last_failure": self.last_failure or None,
                "scans_degenerate": self.degenerate}  # fmt: skip


def is_depth_source(source: Any) -> bool:
    """True when the source gives depth images, not LiDAR points."""
    from octonav.sources.depthfile import DepthImageSource
    from octonav.sources.rosbag import IMAGE, RosbagSource

    if isinstance(source, DepthImageSource):
        return True
    return isinstance(source, RosbagSource) and source.connection.msgtype == IMAGE


def recording_pose_frames(source: Any) -> list[str]:
    """The `parent ← base_link` transforms (map, odom) the recording carries."""
    tf = getattr(source, "tf", None)
    dynamic = getattr(tf, "_dynamic", {})
    return [parent for parent in ("map", "odom") if dynamic.get((parent, "base_link"))]


def resolve_mode(mode: str, source: Any, *, where: str = "") -> str:
    """The mode to run (`recording`, `lidar`, `none`) for `source`, or an OdometryError."""
    where = where or str(getattr(source, "path", "source"))
    if mode not in MODES:
        raise OdometryError(f"--odometry: unknown mode {mode!r} ({', '.join(MODES)})")
    depth = is_depth_source(source)
    has_pose = bool(recording_pose_frames(source))
    if mode == LIDAR and depth:
        raise OdometryError(
            f"{where}: --odometry lidar needs LiDAR points, this is a depth source "
            "(use --odometry recording or none)"
        )
    if mode == RECORDING and not has_pose:
        raise OdometryError(
            f"{where}: --odometry recording: /tf has no odom → base_link (nor map → base_link) "
            "and no nav_msgs/Odometry"
        )
    if mode != "auto":
        return mode
    if has_pose:
        return RECORDING
    if not depth:
        return LIDAR
    log.warning("%s: no /tf or Odometry pose and a depth source: planning without a pose", where)
    return NONE


WORKER_NICE = 10  # the worker's niceness: ~1/10 of a core's share against each normal process


def _lower_priority() -> None:
    """Make this process yield to the receiver and the plan (they come first on a small
    machine; odometry may lag a scan). Not SCHED_IDLE: on a machine kept busy by others that
    would starve it outright and leave the pose many scans behind. A real-time live run's
    policy is not inherited: the worker is an ordinary process at niceness WORKER_NICE."""
    from octonav.runs.live.scheduling import ordinary

    ordinary(WORKER_NICE)


def _serve(conn: Any, config: OdometryConfig | None) -> None:
    """The worker process: register each scan handed over, send back its estimate and counters.

    A job is (shared-memory name, points, mount): the scan's x y z (float32) sit in the shared
    block, so handing a scan over never waits for this low-priority process to read a pipe.
    """
    from multiprocessing import shared_memory

    _lower_priority()
    odometry = LidarOdometry(config)
    blocks: dict[str, Any] = {}
    conn.send("ready")
    try:
        while True:
            try:
                job = conn.recv()
            except (EOFError, OSError):  # the parent went away
                return
            if job is None:
                return
            name, n, mount = job
            if name not in blocks:
                for old in blocks.values():
                    old.close()
                blocks = {name: shared_memory.SharedMemory(name=name)}
            xyz = np.ndarray((n, 3), dtype=np.float32, buffer=blocks[name].buf).copy()
            estimate = odometry.update(xyz, mount)
            conn.send((estimate, odometry.report()))
    finally:
        for old in blocks.values():
            old.close()


class OdometryWorker:
    """LidarOdometry in a child process (KISS-ICP holds the GIL for tens of ms per scan, which
    would stall a receiving thread): `submit` never waits; a scan arriving while the previous
    one registers is left out (newest wins), and `latest` is the newest registered pose.

    The worker runs niced (`WORKER_NICE`): the receiver and the plan win the CPU; the pose may
    lag a scan. Scans go over shared memory: handing one over never waits on the worker.
    """

    def __init__(self, config: OdometryConfig | None = None) -> None:
        import multiprocessing

        context = multiprocessing.get_context("spawn")  # no fork of a threaded process
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_serve, args=(child, config), daemon=True,
                                       name="octonav-odometry")  # fmt: skip
        self.process.start()
        child.close()
        self.block: Any = None  # the shared block scans are copied into (grown as needed)
        # Wait for the worker's imports: odom is the first scan, so none may be left out.
        if not self.conn.poll(READY_S) or self.conn.recv() != "ready":
            self.process.kill()
            raise OdometryError(f"odometry worker did not start within {READY_S:g} s")
        self.busy = False
        self.latest = PoseEstimate(None, LIDAR)  # odom = the first scan: the start, until then
        self.counters: dict[str, Any] = {"source": LIDAR, "scans_registered": 0, "failures": 0,
                                         "last_failure": None}  # fmt: skip
        self.skipped = 0
        self.inflight: tuple[int | None, float | None] = (None, None)  # scan index, stamp

    def poll(self) -> None:
        """Take every finished estimate (non-blocking), marked with the scan it came from."""
        while self.busy and self.conn.poll():
            estimate, self.counters = self.conn.recv()
            scan, stamp = self.inflight
            if not estimate.left_out:  # a scan left out keeps the previous registration
                self.latest = replace(estimate, scan=scan, stamp=stamp)
            self.busy = False

    def newest(self) -> PoseEstimate:
        """The newest registered pose (taking what finished), or the failure of a dead worker."""
        self.poll()
        if not self.busy and not self.process.is_alive():
            self.latest = PoseEstimate(None, LIDAR, "odometry failed: the odometry worker died")
        return self.latest

    def _buffer(self, n: int) -> Any:
        from multiprocessing import shared_memory

        need = max(n, 1) * 3 * 4
        if self.block is None or self.block.size < need:
            if self.block is not None:
                self.block.close()
                self.block.unlink()
            # Room for half as many points again: a denser scene does not re-allocate at once.
            self.block = shared_memory.SharedMemory(create=True, size=need + need // 2)
        return self.block

    def submit(
        self, points: np.ndarray, mount: np.ndarray, *, scan: int | None = None,
        stamp: float | None = None,
    ) -> PoseEstimate:  # fmt: skip
        """Hand a scan (its index and stamp) to the worker if it is free; the newest estimate."""
        self.poll()
        if self.busy:
            self.skipped += 1
        elif self.process.is_alive():
            n = len(points)
            block = self._buffer(n)  # the worker is idle: it is not reading the block now
            np.ndarray((n, 3), dtype=np.float32, buffer=block.buf)[:] = points[:, :3]
            self.conn.send((block.name, n, np.asarray(mount, dtype=np.float64)))
            self.busy, self.inflight = True, (scan, stamp)
        else:
            self.latest = PoseEstimate(None, LIDAR, "odometry failed: the odometry worker died")
        return self.latest

    def close(self) -> None:
        """Stop the worker and free the shared block."""
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.process.join(timeout=2.0)
        if self.process.is_alive():
            self.process.kill()
        self.conn.close()
        if self.block is not None:
            self.block.close()
            self.block.unlink()
            self.block = None


class Odometry:
    """One per run: `estimate(frame, mount)` gives each frame's pose from the chosen source.

    `background` (live) registers LiDAR scans in a worker process: each frame gets the newest
    registered pose (one scan behind, a few cm at walking speed) and the plan never waits.
    """

    def __init__(
        self, mode: str, config: OdometryConfig | None = None, *, background: bool = False
    ) -> None:
        if mode not in (RECORDING, LIDAR, NONE):
            raise OdometryError(f"odometry: resolve the mode first, not {mode!r}")
        self.mode = mode
        self.config = config or OdometryConfig()
        self.used: dict[str, Any] = {}  # the last pose a frame used: its scan, lag, prediction
        self.max_lag_s = 0.0
        self.lag_failures = 0
        self.worker = OdometryWorker(config) if mode == LIDAR and background else None
        self.lidar = LidarOdometry(config) if mode == LIDAR and not background else None
        self.previous = PoseEstimate(None, LIDAR)  # the newest registration (lidar, in-line)
        self._pending: tuple[np.ndarray, np.ndarray, int | None, float | None] | None = None

    def close(self) -> None:
        """Stop a background worker."""
        if self.worker is not None:
            self.worker.close()

    def estimate(self, frame: Any, mount: np.ndarray) -> PoseEstimate:
        """This frame's pose (`odom ← base_link`) or, for lidar, a failure saying why not."""
        if self.worker is not None and frame.points is not None:
            # The scan goes to the worker after this frame's decision (`hand_over`): copying it
            # there costs ~0.5 ms the plan need not wait for, and the pose a frame uses is the
            # newest registration of an earlier scan either way.
            self.hand_over()  # one a frame took but never handed over (it failed before)
            self._pending = (frame.points, mount, getattr(frame, "index", None),
                             getattr(frame, "stamp", None))  # fmt: skip
            return self.worker.newest()
        if self.lidar is not None:
            if frame.points is None:
                return self.lidar._fail(f"{frame.source}: odometry failed: frame has no points")
            estimate = self.lidar.update(frame.points, mount)
            if estimate.left_out:  # the previous registration holds (dead reckoning from it)
                return self.previous
            self.previous = replace(estimate, scan=getattr(frame, "index", None),
                                    stamp=getattr(frame, "stamp", None))  # fmt: skip
            return self.previous
        if self.mode == RECORDING:
            return PoseEstimate(frame.pose, RECORDING, "" if frame.pose is not None else
                                "odometry failed: no /tf pose at this frame's time")  # fmt: skip
        return PoseEstimate(None, NONE)

    def hand_over(self) -> None:
        """Give the background worker the scan `estimate` took last (left out if it is busy)."""
        if self._pending is not None and self.worker is not None:
            points, mount, scan, stamp = self._pending
            self._pending = None
            self.worker.submit(points, mount, scan=scan, stamp=stamp)

    def note(self, estimate: PoseEstimate, *, lagged: bool = False) -> None:
        """A frame used `estimate` (lagged: refused as too old): counted for `report`."""
        if estimate.scan is None:
            return
        self.used = {"registered_scan": estimate.scan, "lag_scans": estimate.lag_scans,
                     "lag_s": round(estimate.lag_s, 4),
                     "predicted_m": round(estimate.predicted_m, 4)}  # fmt: skip
        self.max_lag_s = max(self.max_lag_s, estimate.lag_s)
        self.lag_failures += lagged

    def report(self) -> dict[str, Any]:
        """Source, scans registered, failures; for lidar the pose's scan and lag."""
        if self.worker is not None:
            self.worker.poll()
            out = {**self.worker.counters, "scans_left_out": self.worker.skipped}
        elif self.lidar is not None:
            out = self.lidar.report()
        else:
            return {"source": self.mode, "scans_registered": 0, "failures": 0,
                    "last_failure": None}  # fmt: skip
        lag = {"max_lag_s": round(self.max_lag_s, 4), "lag_failures": self.lag_failures,
               "lag_bound_s": self.config.max_lag_s,
               "predicted_bound_m": self.config.max_predicted_m}  # fmt: skip
        return {**out, **self.used, **lag}


__all__ = [
    "MODES",
    "LidarOdometry",
    "Odometry",
    "OdometryConfig",
    "OdometryError",
    "OdometryWorker",
    "PoseEstimate",
    "is_depth_source",
    "pose_record",
    "recording_pose_frames",
    "resolve_mode",
]
