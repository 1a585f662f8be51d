"""Exceptions raised by the perception stage."""

from __future__ import annotations


class PerceptionError(ValueError):
    """Sensor data or configuration the perception stage cannot use; the message says what."""


class SensorFileError(PerceptionError):
    """A sensor file that is missing, truncated or not in the expected format."""
