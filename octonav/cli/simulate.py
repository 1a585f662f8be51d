"""`octonav simulate`: walk a scenario with simulated sensors and record a ROS bag + truth."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from octonav import DEFAULT_ROBOT

console = Console()


def simulate(
    scenario: str = typer.Argument(
        ..., help="Scenario name in datasets/scenarios/ or a YAML path."
    ),
    out: Path = typer.Option(..., "--out", "-o", help="`.bag` = ROS1; a folder = ROS 2."),
    storage: str | None = typer.Option(
        None, "--storage", help="ROS 2 storage: sqlite3 (default) or mcap."
    ),
    perception: str | None = typer.Option(
        None,
        "--perception",
        "-p",
        help="Sensor the robot navigates by: kinect or vlp16 (default: the scenario's, "
        "kinect when it is ideal). Both sensors are recorded.",
    ),  # fmt: skip
    max_cycles: int | None = typer.Option(
        None, "--max-cycles", min=1, help="Stop after this many plan cycles (short samples)."
    ),
    seed: int = typer.Option(0, "--seed", help="Sensor-noise seed."),
    robot: str = typer.Option(DEFAULT_ROBOT, "--robot", help="Robot config name or YAML path."),
    rate_hz: float | None = typer.Option(
        None,
        "--rate-hz",
        help="Frame rate of every recorded sensor (default: VLP-16 10 Hz, Kinect 30 Hz).",
    ),
    sensors: str = typer.Option(
        "kinect,vlp16", "--sensors", help="Sensors to record, comma-separated: kinect, vlp16."
    ),
    duration: float | None = typer.Option(
        None, "--duration", min=0.0, help="Record only the walk's first SECONDS (short samples)."
    ),
    no_pose: bool = typer.Option(
        False, "--no-pose", help="Leave /tf odom → base_link out (for odometry tests)."
    ),
    live: bool = typer.Option(
        False,
        "--live",
        help="Close the loop through `octonav live` instead of recording: "
        "VLP-16 packets over UDP from the robot's pose, live's commands walked, in real time; "
        "--out is then the folder for live's outputs and loop.json.",
    ),  # fmt: skip
    timeout: float = typer.Option(
        120.0, "--timeout", min=1.0, help="--live: give up after SECONDS of simulated walk."
    ),
    foxglove: str | None = typer.Option(
        None,
        "--foxglove",
        help="--live: live serves its view to the Foxglove app at [HOST:]PORT.",
    ),  # fmt: skip
) -> None:
    """Walk SCENARIO in closed loop and record what the robot's drivers would.

    Each sensor is recorded at its real rate (VLP-16 10 Hz, Kinect 30 Hz; or --rate-hz) along
    the walked path: depth Image (16UC1, mm) + CameraInfo, PointCloud2 (x y z intensity ring),
    VelodyneScan raw VLP-16 packets, /tf odom → base_link and /tf_static base_link → sensors,
    and `<stem>.truth.json` beside the bag: the robot pose and the obstacles in the map frame
    at every frame time.
    """
    from octonav.config import ConfigError, load_robot
    from octonav.sim.recording import RecordingError, is_storage, record_walk
    from octonav.sim.scenario import load_scenario
    from octonav.sim.sensing import is_sensor_mode

    if live:
        _live_loop(scenario, out, robot=robot, seed=seed, timeout=timeout, foxglove=foxglove)
        return
    try:
        robot_cfg = load_robot(robot)
        scen = load_scenario(scenario)
        mode = perception or (scen.perception if scen.perception != "ideal" else "kinect")
        if not is_sensor_mode(mode):
            raise ConfigError(f"--perception: unknown mode '{mode}' (kinect, vlp16)")
        if storage is not None and not is_storage(storage):
            raise ConfigError(f"--storage: unknown storage '{storage}' (sqlite3, mcap)")
        if max_cycles is not None:
            scen = scen.model_copy(update={"max_cycles": max_cycles})
        chosen = tuple(s.strip() for s in sensors.split(",") if s.strip())
        summary = record_walk(scen, robot_cfg, out, mode=mode, storage=storage, seed=seed,
                              rate_hz=rate_hz, sensors=chosen, pose=not no_pose,
                              duration_s=duration)  # fmt: skip
    except (ConfigError, RecordingError) as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    console.print(
        f"recorded {summary.frames} frames ({summary.fmt}) to {summary.bag}; "
        f"truth in {summary.truth}; walk ended: {summary.status}"
    )


def _live_loop(
    scenario: str, out: Path, *, robot: str, seed: int, timeout: float, foxglove: str | None
) -> None:
    """`simulate --live`: the closed loop through `octonav live` (octonav.sim.live_loop)."""
    from octonav.config import ConfigError, load_robot
    from octonav.sim.live_loop import TRUTH, LiveLoopError, run_live_loop
    from octonav.sim.scenario import load_scenario

    try:
        load_robot(robot)
        scen = load_scenario(scenario)
        if out.exists() and not out.is_dir():
            raise ConfigError(f"{out}: --out must be a folder with --live, not a file")
        if foxglove is not None:
            from octonav.sinks.foxglove_view import parse_address

            parse_address(foxglove)
        result = run_live_loop(scen, out, robot=robot, seed=seed, timeout_s=timeout,
                               foxglove=foxglove)  # fmt: skip
    except (ConfigError, ValueError) as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    except LiveLoopError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(1) from None
    reach = "—" if result.time_to_reach_s is None else f"{result.time_to_reach_s:.1f} s"
    error = "—" if result.final_error_m is None else f"{100 * result.final_error_m:.1f} cm"
    console.print(
        f"live says {result.status} after {result.seconds:.1f} s (reached at {reach}); walked "
        f"{result.walked_m:.2f} m; live's pose {error} from the truth; "
        f"{result.live.get('odometry', {}).get('scans_registered', 0)} scans registered; "
        f"outputs in {out} ({TRUTH})" + ("" if not result.timed_out else "; timed out")
    )


def register(app: typer.Typer) -> None:
    """Add `simulate` to the CLI."""
    app.command("simulate")(simulate)
