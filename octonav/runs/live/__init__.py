"""Live: Velodyne or Ouster UDP packets → scans → the shared per-frame pipeline → plans."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from octonav.runs.live.endpoint import VELODYNE_PORT, Endpoint, parse_endpoint
from octonav.runs.live.errors import EndpointError, LiveError, PortInUseError, ReplayError

if TYPE_CHECKING:
    from octonav.runs.live.runner import LiveOptions, LiveRun, LiveSummary, run_live

_RUNNER = ("LiveOptions", "LiveRun", "LiveSummary", "run_live")  # imported on first use


def __getattr__(name: str) -> Any:
    if name in _RUNNER:
        return getattr(importlib.import_module("octonav.runs.live.runner"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "VELODYNE_PORT",
    "Endpoint",
    "EndpointError",
    "LiveError",
    "LiveOptions",
    "LiveRun",
    "LiveSummary",
    "PortInUseError",
    "ReplayError",
    "parse_endpoint",
    "run_live",
]
