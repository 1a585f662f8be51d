"""octonav: sources → perception → planning → locomotion → sinks; the wiring and the CLI.

Kept light: importing a room (`octonav.sources`, `octonav.cli` …) imports only what it needs.
"""

DEFAULT_ROBOT = "octopus3"  # the shipped robot preset (octonav/presets/robots/octopus3.yaml)

__all__ = ["DEFAULT_ROBOT"]
