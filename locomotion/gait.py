"""Declarative gait table (tripod by default) and the stance the robot stands in between steps."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from locomotion.errors import LocomotionError

Array = NDArray[np.float64]

_ROMAN = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII")


@dataclass(frozen=True, eq=False)
class Stage:
    """One walking stage (WS-I, WS-II, ...): a phase interval and which legs swing in it."""

    name: str
    start: float  # gait-cycle phase in [0, 1]
    end: float
    swing: NDArray[np.bool_]  # (6,) True where the leg swings during this stage

    @property
    def support(self) -> NDArray[np.bool_]:
        """(6,) True where the leg supports the body during this stage."""
        return ~self.swing


@dataclass(frozen=True, eq=False)
class GaitTable:
    """Each leg's swing interval as gait-cycle phases; the stages follow from the boundaries."""

    name: str
    leg_names: tuple[str, ...]
    swing_phases: Array  # (6, 2) [start, end] in [0, 1]
    stages: tuple[Stage, ...]

    @classmethod
    def from_phases(
        cls, swing: Mapping[str, Sequence[float]], leg_names: Sequence[str], *, name: str = "gait"
    ) -> GaitTable:
        """Build the stages; every leg must swing over exactly one stage and >= 3 legs support."""
        phases = np.array([swing[leg] for leg in leg_names], dtype=float)
        bounds = np.unique(np.concatenate([[0.0, 1.0], phases.ravel()]))
        stages = []
        for k, (start, end) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
            swinging = (phases[:, 0] <= start) & (phases[:, 1] >= end)
            stages.append(Stage(f"WS-{_ROMAN[k % 8]}", float(start), float(end), swinging))
            if (~swinging).sum() < 3:
                raise LocomotionError(f"gait {name}: fewer than 3 supporting legs in WS-{k + 1}")
        for leg, (start, end) in zip(leg_names, phases, strict=True):
            covered = [s for s in stages if s.start >= start and s.end <= end]
            if len(covered) != 1:
                raise LocomotionError(
                    f"gait {name}: leg {leg} must swing during exactly one stage "
                    f"(its swing [{start}, {end}] spans {len(covered)})"
                )
        return cls(name, tuple(leg_names), phases, tuple(stages))

    @classmethod
    def tripod(cls, leg_names: Sequence[str]) -> GaitTable:
        """The paper's tripod gait: {FRF, MLF, RRF} support in WS-I, {FLF, MRF, RLF} in WS-II."""
        first = {"FLF", "MRF", "RLF"}
        swing = {leg: (0.0, 0.5) if leg in first else (0.5, 1.0) for leg in leg_names}
        return cls.from_phases(swing, leg_names, name="tripod")

    def phase(self, stage: int, fraction: Array) -> Array:
        """Gait-cycle phase in [0, 1] at `fraction` (0..1) through stage number `stage`."""
        s = self.stages[stage % len(self.stages)]
        return s.start + (s.end - s.start) * fraction


@dataclass(frozen=True, eq=False)
class GaitState:
    """The stance between steps: footholds relative to the body and the next stage to walk."""

    feet_xy: Array  # (6, 2) footholds in the current base_link frame, m
    stage: int = 0  # index into GaitTable.stages of the next stage

    def __post_init__(self) -> None:
        feet = np.asarray(self.feet_xy, dtype=float)
        if feet.shape != (6, 2) or not np.isfinite(feet).all():
            raise LocomotionError(f"GaitState.feet_xy must be a finite (6, 2) array, got {feet}")
        object.__setattr__(self, "feet_xy", feet)
