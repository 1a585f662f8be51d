"""The `octonav` command line: one typer app, one module per command in this package."""

from __future__ import annotations

import importlib
import pkgutil

import typer

app = typer.Typer(
    name="octonav",
    help="Sensor data to footholds for the hexapod Octopus-III: perception, direction planning "
    "(paper §3) and tripod-gait locomotion (paper §4).",
    rich_markup_mode="rich",
    no_args_is_help=True,
    add_completion=False,
)


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"octonav {version('octonav')}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """octonav: depth images and LiDAR scans to the 18 joint lengths of a walking hexapod."""


def _register_commands() -> None:
    # Every public module here is one command exposing register(app); `_`-modules are helpers.
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(app)


_register_commands()


def main() -> None:
    """Console-script entry point."""
    app()
