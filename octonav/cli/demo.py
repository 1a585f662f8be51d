"""`octonav demo`: walk a scenario in closed loop and write its results."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from octonav import DEFAULT_ROBOT

console = Console()


def demo(
    scenario: str = typer.Option(
        "experiment1",
        "--scenario",
        "-s",
        help="Scenario name in datasets/scenarios/ or a YAML path.",
    ),
    perception: str | None = typer.Option(
        None,
        "--perception",
        "-p",
        help="Override the scenario's perception: ideal, kinect or vlp16.",
    ),
    out: Path = typer.Option(Path("out/demo"), "--out", "-o", help="Results folder."),
    robot: str = typer.Option(DEFAULT_ROBOT, "--robot", help="Robot config name or YAML path."),
    capability: str = typer.Option(
        "paper",
        "--capability",
        help="Walking capability |w(θ)|: paper (Table 2 fit, the config's table) or derived "
        "(from the locomotion model).",
    ),
) -> None:
    """Walk a scenario (default: the paper's experiment 1) in closed loop.

    Reads a scenario YAML and the robot config; writes summary.json, plan.jsonl (one line per
    plan cycle) and trajectory.png (as the paper's Fig. 18) into --out.
    """
    from octonav.config import ConfigError, load_robot, with_derived_capability
    from octonav.runs.demo import run_demo
    from octonav.sim.scenario import load_scenario

    try:
        robot_cfg = load_robot(robot)
        if capability not in ("paper", "derived"):
            raise ConfigError(f"--capability: unknown value '{capability}' (paper, derived)")
        if capability == "derived":
            robot_cfg = with_derived_capability(robot_cfg)
        scen = load_scenario(scenario)
        if perception is not None and perception not in ("ideal", "kinect", "vlp16"):
            raise ConfigError(f"--perception: unknown mode '{perception}' (ideal, kinect, vlp16)")
        run = run_demo(scen, robot_cfg, out, perception=perception)  # type: ignore[arg-type]
    except ConfigError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    s = run.summary
    table = Table(title=f"octonav demo: {s['scenario']}", show_header=False)
    table.add_row(
        "status", f"[bold]{s['status']}[/bold]" + (f" ({s['reason']})" if s.get("reason") else "")
    )
    table.add_row("plan cycles", str(s["cycles"]))
    table.add_row("collided", str(s["collided"]))
    table.add_row("min clearance", f"{s['min_clearance_m']:.3f} m")
    table.add_row("final position", f"({s['path'][-1][0]:.3f}, {s['path'][-1][1]:.3f}) m")
    table.add_row("decision time", f"{s['timing_ms']['decision']['median']:.3f} ms median")
    for key in ("gait_steps", "min_stability_margin_m"):
        if key in s:
            table.add_row(key.replace("_", " "), str(s[key]))
    table.add_row("results", str(out))
    console.print(table)
    if not s["reached"]:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add `demo` to the CLI."""
    app.command("demo")(demo)
