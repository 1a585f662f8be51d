"""Exceptions of the live loop and of replay."""

from __future__ import annotations


class LiveError(RuntimeError):
    """A live run that cannot start or continue; the message names the endpoint."""


class EndpointError(LiveError, ValueError):
    """A `udp://HOST:PORT` address that cannot be used."""


class PortInUseError(LiveError):
    """The UDP port is already bound by another process (or another socket of ours)."""


class ReplayError(LiveError):
    """A recording whose Velodyne packets cannot be replayed."""
