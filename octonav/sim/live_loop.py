"""The closed loop through `live`: the simulator sends VLP-16 packets, live commands, it walks.

A `LiveRun` (KISS-ICP odometry in its worker, as `octonav live` runs) listens on 127.0.0.1.
The simulator renders one VLP-16 revolution every 0.1 s from the simulated robot's pose, packs
it into the sensor's own 1206-byte packets and sends them over UDP. It reads what live decides
from `commands.jsonl`, as a robot's driver would: each `walk` (direction in base_link, distance)
is walked by the robot's own tripod gait (`locomotion.walk_cycle`, the body following the gait's
1 kHz timeline), a `stop` halts it where it stands. The run ends when `live.json` says `reached`
(or another status in `until`), or at the timeout.

Time: live's clock is the host's (a scan is stamped when its packets arrive), so the simulator
runs on the host's clock too, in real time: the robot's position is the gait's at the wall time
elapsed since its walk began, and a revolution goes out every 0.1 s of wall time. A simulator
that falls behind sends fewer scans, never a robot out of step with live's plan schedule.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from octonav.config import RobotConfig, load_robot, load_sensor
from octonav.sim.scenario import Scenario
from octonav.sim.sensors import Lidar, pose_matrix
from octonav.sim.world import World, build_world

SCAN_PERIOD_S = 0.1  # a VLP-16 revolution at 600 rpm
LOCALHOST = "127.0.0.1"
TRUTH = "loop.json"  # the loop's own record beside live's outputs
LOG = "live.log"  # live's stderr and stdout


class LiveLoopError(RuntimeError):
    """The loop could not run (live did not start, or failed)."""


@dataclass
class _Motion:
    """One commanded plan cycle as the robot walks it: its start, the gait's body path."""

    began: float  # wall time (monotonic s) the robot started walking it
    origin: tuple[float, float]  # map x, y where it started
    times: np.ndarray  # (T,) s from `began`
    body_xy: np.ndarray  # (T, 2) m in the cycle's start base_link frame (heading kept)

    def position(self, now: float, yaw: float) -> tuple[float, float]:
        """Map x, y at wall time `now` (the end of the cycle once it is walked)."""
        tau = min(max(now - self.began, 0.0), float(self.times[-1]))
        bx = float(np.interp(tau, self.times, self.body_xy[:, 0]))
        by = float(np.interp(tau, self.times, self.body_xy[:, 1]))
        c, s = math.cos(yaw), math.sin(yaw)
        return self.origin[0] + c * bx - s * by, self.origin[1] + s * bx + c * by

    def done(self, now: float) -> bool:
        """The cycle has been walked."""
        return now - self.began >= float(self.times[-1])


class SimulatedRobot:
    """The robot in the simulated world: stands, walks `walk` commands by its gait, stops."""

    def __init__(self, robot: RobotConfig, start: tuple[float, float], yaw: float) -> None:
        from locomotion import LocomotionConfig, RobotModel, initial_state

        if robot.locomotion is None:
            raise LiveLoopError(f"robot '{robot.name}' has no locomotion section to walk with")
        self.model = RobotModel.from_config(LocomotionConfig.model_validate(robot.locomotion))
        self.state = initial_state(self.model)
        self.xy = (float(start[0]), float(start[1]))
        self.yaw = yaw  # the tripod gait keeps the heading
        self.motion: _Motion | None = None
        self.queued: dict[str, Any] | None = None  # a walk that arrived before this one ended
        self.walks = 0
        self.stops = 0
        self.gait_steps = 0

    def position(self, now: float) -> tuple[float, float]:
        """Map x, y at wall time `now`; starts a queued walk when the current one is walked."""
        if self.motion is not None and self.motion.done(now):
            self.xy = self.motion.position(now, self.yaw)
            ended = self.motion.began + float(self.motion.times[-1])
            self.motion = None
            if self.queued is not None:
                command, self.queued = self.queued, None
                self._walk(command, ended)
        if self.motion is None:
            return self.xy
        return self.motion.position(now, self.yaw)

    def command(self, record: dict[str, Any], now: float) -> None:
        """Obey one commands.jsonl line at wall time `now`."""
        kind = record.get("command")
        if kind == "walk":
            self.position(now)
            if self.motion is None:
                self._walk(record, now)
            else:  # the robot finishes the cycle it walks (the plan assumed its end), then this
                self.queued = record
        elif kind == "stop":
            from locomotion import initial_state

            self.xy = self.position(now)
            self.motion, self.queued = None, None
            self.state = initial_state(self.model)  # it stands, then steps off its neutral stance
            self.stops += 1

    def _walk(self, record: dict[str, Any], began: float) -> None:
        from locomotion import LocomotionError, walk_cycle

        try:
            motion = walk_cycle(self.model, self.state, float(record["direction_rad"]),
                                float(record["distance_m"]))  # fmt: skip
        except LocomotionError:  # live's own gait refused it too: the robot stands
            return
        self.state = motion.state
        self.walks += 1
        self.gait_steps += motion.gait_steps
        self.motion = _Motion(began, self.xy, np.asarray(motion.times), np.asarray(motion.body_xy))


class _Tail:
    """New complete lines of a JSON-lines file another thread appends to."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.offset = 0

    def read(self) -> list[dict[str, Any]]:
        """The lines completed since the last call."""
        try:
            with open(self.path, "rb") as handle:
                handle.seek(self.offset)
                data = handle.read()
        except FileNotFoundError:
            return []
        end = data.rfind(b"\n") + 1  # a line still being written waits for the next call
        self.offset += end
        return [json.loads(line) for line in data[:end].splitlines() if line.strip()]


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        value = json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):  # not written yet (it is atomic)
        return None
    return value if isinstance(value, dict) else None


@dataclass
class LoopResult:
    """How the loop ended, what live reported, and live's poses against the simulated truth."""

    status: str  # live.json's status at the end (reached, stopped, walking, blocked, waiting)
    reached: bool
    timed_out: bool
    seconds: float  # wall time from the first scan sent to the end
    time_to_reach_s: float | None  # first scan sent → the plan cycle that said reached for good
    scans_sent: int
    walked_m: float  # along the simulated truth
    final_truth: dict[str, float]  # odom frame (odom = the robot's start)
    final_error_m: float | None  # live.json's last pose against the final truth
    cycle_errors_m: list[float]  # each plan cycle's pose against the truth at its scan
    statuses: list[str]  # live.json's status each time it changed, as polled
    plan_statuses: list[str]  # plan.jsonl's status per plan cycle
    live: dict[str, Any]  # the final live.json
    robot: dict[str, int]  # walks, stops, gait steps the simulated robot did
    truth: list[dict[str, float]] = field(default_factory=list)  # wall time, x, y, yaw (odom)

    def report(self) -> dict[str, Any]:
        """`loop.json`: everything above."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _to_odom(
    xy: tuple[float, float], start: tuple[float, float], yaw0: float
) -> tuple[float, float]:
    dx, dy = xy[0] - start[0], xy[1] - start[1]
    c, s = math.cos(yaw0), math.sin(yaw0)
    return c * dx + s * dy, -s * dx + c * dy


def free_udp_port(host: str = LOCALHOST) -> int:
    """A UDP port nobody listens on now (the OS's choice; live binds it a moment later)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


def live_command(
    port: int, target: tuple[float, float], out: Path, *, duration_s: float, watchdog_s: float,
    odometry: str, robot: str, foxglove: str | None,
) -> list[str]:  # fmt: skip
    """`octonav live` as a child process of this Python, listening on 127.0.0.1:`port`."""
    command = [sys.executable, "-c", "from octonav.cli import main; main()", "live",
               "--velodyne", f"udp://{LOCALHOST}:{port}", "--target", f"{target[0]!r}",
               f"{target[1]!r}", "--out", str(out), "--duration", f"{duration_s:g}",
               "--watchdog", f"{watchdog_s:g}", "--odometry", odometry, "--robot", robot,
               "--quiet"]  # fmt: skip
    return command + (["--foxglove", foxglove] if foxglove is not None else [])


def _child_env() -> dict[str, str]:
    """This process's environment, with this octonav first on the child's path."""
    import octonav

    env = dict(os.environ)
    here = str(Path(octonav.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH", "")) if p)
    return env


def run_live_loop(
    scenario: Scenario, out: Path | str, *, robot: str = "octopus3", timeout_s: float = 60.0,
    until: tuple[str, ...] = ("reached",), watchdog_s: float = 0.3, odometry: str = "lidar",
    foxglove: str | None = None, seed: int = 0, start_timeout_s: float = 120.0,
) -> LoopResult:  # fmt: skip
    """Walk `scenario` with `octonav live` in the loop (see the module docstring).

    live runs as a child process (`octonav live --velodyne udp://127.0.0.1:PORT`, its KISS-ICP
    worker a process of its own), so that rendering the scans never competes with it for one
    interpreter. `out` gets live's outputs (obstacles.jsonl, plan.jsonl, commands.jsonl,
    live.json), its log `live.log` and `loop.json` (`LoopResult.report()`). The target is given
    to live in its odom frame, which starts at the robot's start pose. `timeout_s` counts from
    the first scan sent; `start_timeout_s` bounds live's start (imports, the odometry worker).
    The loop ends when live.json's status is in `until` and so were the last two plan cycles:
    the second was planned on the standing robot a cycle later, on a pose registered after it
    stopped (a busy machine leaves the background odometry some scans behind a walking robot,
    and a stale pose can say `reached` short of the target; the next cycle then walks on).
    """
    from octonav.runs.live import Endpoint
    from octonav.runs.live.endpoint import sending_socket
    from octonav.runs.live.outputs import COMMANDS, PLAN, SUMMARY
    from octonav.sinks.atomic import atomic_write_text
    from octonav.sinks.strict_json import dumps
    from octonav.sources.velodyne_packets import encode_scan

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name in (COMMANDS, PLAN, SUMMARY):  # a previous run's files would read as this one's
        (out / name).unlink(missing_ok=True)
    start, yaw0 = (float(scenario.start[0]), float(scenario.start[1])), scenario.yaw
    target = _to_odom((float(scenario.target[0]), float(scenario.target[1])), start, yaw0)
    world: World = build_world(scenario)
    lidar = Lidar()
    mount = load_sensor("vlp16").extrinsic
    walker = SimulatedRobot(load_robot(robot), start, yaw0)
    rng = np.random.default_rng(seed)
    port = free_udp_port()
    command = live_command(port, target, out, duration_s=start_timeout_s + timeout_s + 30.0,
                           watchdog_s=watchdog_s, odometry=odometry, robot=robot,
                           foxglove=foxglove)  # fmt: skip
    with open(out / LOG, "w") as log:
        child = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=_child_env())
        try:
            _await_start(child, out / COMMANDS, out / LOG, start_timeout_s)
            commands, plans = _Tail(out / COMMANDS), _Tail(out / PLAN)
            truth: list[dict[str, float]] = []
            statuses: list[str] = []
            plan_lines: list[dict[str, Any]] = []
            began = time.monotonic()
            tick, timed_out = 0, True
            with sending_socket(Endpoint(LOCALHOST, port)) as sock:
                while time.monotonic() - began < timeout_s and child.poll() is None:
                    pause = began + tick * SCAN_PERIOD_S - time.monotonic()
                    if pause > 0:
                        time.sleep(pause)
                    tick += 1
                    now = time.monotonic()
                    for record in commands.read():
                        walker.command(record, now)
                    plan_lines += plans.read()
                    x, y = walker.position(now)
                    base = pose_matrix(x, y, world.ground_height(x, y), walker.yaw)
                    scan = lidar.scan(world, base @ mount, now - began, rng=rng)
                    wall = time.time()
                    for _, data in encode_scan(scan):
                        with contextlib.suppress(ConnectionRefusedError):  # lost, as a sensor's
                            sock.send(data)
                    ox, oy = _to_odom((x, y), start, yaw0)
                    truth.append({"wall": wall, "x": ox, "y": oy, "yaw": walker.yaw - yaw0})
                    summary = _read_json(out / SUMMARY)
                    status = None if summary is None else summary.get("status")
                    if isinstance(status, str) and (not statuses or statuses[-1] != status):
                        statuses.append(status)
                    if status in until and _settled(plan_lines, until):
                        timed_out = False
                        break
            seconds = time.monotonic() - began
        finally:
            _end(child)
    if child.returncode not in (0, -signal.SIGINT):
        raise LiveLoopError(f"octonav live exited with {child.returncode}: {_tail_of(out / LOG)}")
    plan_lines += plans.read()
    final = _read_json(out / SUMMARY) or {}
    result = _result(final, truth, plan_lines, statuses, walker, seconds, timed_out)
    atomic_write_text(out / TRUTH, dumps(result.report(), indent=1) + "\n")
    return result


def live_status(plan_status: str) -> str:
    """live.json's `status` for a plan cycle's (circling, max_cycles... are `blocked`)."""
    return plan_status if plan_status in ("walking", "reached", "stopped") else "blocked"


def _settled(plan_lines: list[dict[str, Any]], until: tuple[str, ...]) -> bool:
    """The last two plan cycles both said a status in `until`."""
    last = plan_lines[-2:]
    return len(last) == 2 and all(live_status(str(line["status"])) in until for line in last)


def _tail_of(path: Path, lines: int = 5) -> str:
    text = path.read_text(errors="replace").strip().splitlines() if path.exists() else []
    return " | ".join(text[-lines:]) or "no output"


def _await_start(child: subprocess.Popen[Any], marker: Path, log: Path, timeout_s: float) -> None:
    """Wait until live has bound its socket and opened its outputs (`commands.jsonl` exists)."""
    deadline = time.monotonic() + timeout_s
    while not marker.exists():
        if child.poll() is not None:
            raise LiveLoopError(f"octonav live exited with {child.returncode}: {_tail_of(log)}")
        if time.monotonic() > deadline:
            raise LiveLoopError(f"octonav live did not start within {timeout_s:g} s")
        time.sleep(0.05)


def _end(child: subprocess.Popen[Any]) -> None:
    """SIGINT (live stops the robot, writes live.json and exits 0); killed if it hangs."""
    if child.poll() is None:
        child.send_signal(signal.SIGINT)
        try:
            child.wait(30.0)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait(5.0)


def _result(
    final: dict[str, Any], truth: list[dict[str, float]], plan_lines: list[dict[str, Any]],
    statuses: list[str], walker: SimulatedRobot, seconds: float, timed_out: bool,
) -> LoopResult:  # fmt: skip
    walls = np.array([row["wall"] for row in truth])
    xy = np.array([[row["x"], row["y"]] for row in truth]).reshape(-1, 2)
    errors = []
    for line in plan_lines:  # a plan cycle's pose against the truth at the scan it planned on
        k = int(np.argmin(np.abs(walls - line["stamp"]))) if len(walls) else -1
        if k >= 0 and abs(walls[k] - line["stamp"]) < SCAN_PERIOD_S:
            pose = line["pose"]
            errors.append(round(float(np.hypot(pose["x"] - xy[k, 0], pose["y"] - xy[k, 1])), 4))
    # The last run of `reached` cycles: a stale pose may have said it once before.
    settled = [line["status"] == "reached" for line in plan_lines]
    first = len(settled) - next((k for k, ok in enumerate(reversed(settled)) if not ok), 0)
    reached = [line["stamp"] for line in plan_lines[first:]] if any(settled) else []
    last = truth[-1] if truth else {"x": 0.0, "y": 0.0, "yaw": 0.0}
    pose = final.get("pose")
    error = (None if not isinstance(pose, dict) else
             round(float(np.hypot(pose["x"] - last["x"], pose["y"] - last["y"])), 4))  # fmt: skip
    walked = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0
    status = str(final.get("status", "waiting"))
    return LoopResult(
        status=status, reached=status == "reached", timed_out=timed_out,
        seconds=round(seconds, 3),
        time_to_reach_s=round(reached[0] - truth[0]["wall"], 3) if reached and truth else None,
        scans_sent=len(truth), walked_m=round(walked, 4),
        final_truth={k: round(float(last[k]), 4) for k in ("x", "y", "yaw")},
        final_error_m=error, cycle_errors_m=errors, statuses=statuses,
        plan_statuses=[str(line["status"]) for line in plan_lines], live=final,
        robot={"walks": walker.walks, "stops": walker.stops, "gait_steps": walker.gait_steps},
        truth=[{k: round(v, 4) for k, v in row.items()} for row in truth],
    )  # fmt: skip


__all__ = [
    "LiveLoopError",
    "LoopResult",
    "SimulatedRobot",
    "free_udp_port",
    "live_command",
    "run_live_loop",
]
