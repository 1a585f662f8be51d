"""Live: VLP-16 UDP packets → scans → the shared per-frame pipeline → plans, as they arrive."""

from octonav.runs.live.endpoint import VELODYNE_PORT, Endpoint, parse_endpoint
from octonav.runs.live.errors import EndpointError, LiveError, PortInUseError, ReplayError
from octonav.runs.live.runner import LiveOptions, LiveRun, LiveSummary, run_live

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
