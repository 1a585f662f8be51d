"""Locomotion's exceptions; messages name the leg, the time and the violated limit."""

from __future__ import annotations


class LocomotionError(ValueError):
    """A locomotion request that cannot be carried out (bad input, no feasible step)."""


class UnreachableError(LocomotionError):
    """A foot position the leg cannot reach, or a joint length outside its stroke."""
