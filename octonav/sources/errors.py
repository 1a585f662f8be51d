"""The sources' exceptions (light: the CLI imports them before any reader)."""

from __future__ import annotations


class SourceError(RuntimeError):
    """A recording that cannot be read; the message names the file (and topic, time)."""


class UnsupportedSourceError(SourceError):
    """A recording holding nothing octonav can turn into points or depth."""


class FrameError(SourceError):
    """One frame that cannot be decoded; it is reported and skipped."""


__all__ = ["FrameError", "SourceError", "UnsupportedSourceError"]
