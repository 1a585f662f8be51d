"""`octonav dump-config`: print the effective robot configuration as YAML."""

from __future__ import annotations

import typer
import yaml
from rich.console import Console

from octonav.config import DEFAULT_ROBOT, ConfigError, load_robot


def dump_config(
    robot: str = typer.Option(DEFAULT_ROBOT, "--robot", help="Robot config name or YAML path."),
) -> None:
    """Print the effective robot config (defaults filled in) as YAML on stdout.

    Reads datasets/robots/<robot>.yaml (or the given path); writes nothing.
    """
    try:
        cfg = load_robot(robot)
    except ConfigError as exc:
        Console(stderr=True).print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    typer.echo(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))


def register(app: typer.Typer) -> None:
    """Add `dump-config` to the CLI."""
    app.command("dump-config")(dump_config)
