"""`octonav dump-config`: print the effective robot (or sensor) configuration as YAML."""

from __future__ import annotations

import typer
from rich.console import Console

from octonav import DEFAULT_ROBOT


def dump_config(
    robot: str | None = typer.Option(
        None, "--robot", help=f"Robot config name or YAML path (default: {DEFAULT_ROBOT})."
    ),
    sensor: str | None = typer.Option(
        None, "--sensor", help="Print this sensor config instead: a preset name or a YAML path."
    ),
) -> None:
    """Print the effective config (defaults filled in, `extends:` resolved) as YAML on stdout.

    Without options: the robot (octonav/presets/robots/octopus3.yaml). With --sensor NAME|PATH:
    that sensor set-up, as `detect`/`plan --config` would run it. Writes nothing else.
    """
    import yaml

    from octonav.config import ConfigError, load_robot, load_sensor
    from perception.errors import PerceptionError

    errors = Console(stderr=True)
    if robot is not None and sensor is not None:
        errors.print("[red]error:[/red] give --robot or --sensor, not both")
        raise typer.Exit(2)
    try:
        cfg = load_sensor(sensor) if sensor is not None else load_robot(robot or DEFAULT_ROBOT)
    except (ConfigError, PerceptionError) as exc:
        errors.print(f"[red]error:[/red] {exc}", highlight=False, soft_wrap=True)
        raise typer.Exit(2) from None
    typer.echo(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))


def register(app: typer.Typer) -> None:
    """Add `dump-config` to the CLI."""
    app.command("dump-config")(dump_config)
