"""The body motion commanded since a time: what brings a lagging odometry pose up to now."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KEEP_S = 60.0  # walks that ended longer ago than this are folded into one offset


@dataclass
class _Walk:
    """One commanded plan cycle: began at `began` (frame clock), the gait's body path."""

    began: float
    times: np.ndarray  # (T,) s from `began`, increasing
    body_xy: np.ndarray  # (T, 2) m in the base_link frame of the cycle's start (heading kept)
    until: float = float("inf")  # a stop halted it here (frame clock)

    @property
    def end(self) -> float:
        return min(self.began + float(self.times[-1]), self.until)

    def at(self, t: float) -> np.ndarray:
        """The body displacement walked by time `t` (zero before it began)."""
        tau = min(max(t, self.began), self.end) - self.began
        return np.array([np.interp(tau, self.times, self.body_xy[:, 0]),
                         np.interp(tau, self.times, self.body_xy[:, 1])])  # fmt: skip


class CommandedPath:
    """The walks a run commanded, one after the other, as a robot's driver walks them.

    The tripod gait keeps the heading, so every walk's body path is in the same base_link
    orientation and the displacement between two times is a sum of the walks' parts. A walk
    commanded while the previous one is still walked starts when that one ends (the driver
    finishes the cycle it walks); a stop halts whatever is walked at that time.
    """

    def __init__(self) -> None:
        self.walks: list[_Walk] = []
        self.folded = np.zeros(2)  # the displacement of walks pruned from the list

    def walk(self, stamp: float, times: np.ndarray, body_xy: np.ndarray) -> None:
        """A walk commanded at `stamp`: `body_xy` (T, 2) at `times` (T,) s from its start."""
        times = np.asarray(times, dtype=np.float64)
        body = np.asarray(body_xy, dtype=np.float64).reshape(-1, 2)
        if len(times) == 0 or len(times) != len(body):
            return
        body = body - body[0]  # from where this walk starts
        began = max(stamp, self.walks[-1].end) if self.walks else stamp
        self.walks.append(_Walk(began, times - times[0], body))
        self._prune(stamp)

    def halt(self, stamp: float) -> None:
        """A stop at `stamp`: the walk under way ends there, queued walks never start."""
        kept = [w for w in self.walks if w.began < stamp]
        for w in kept:
            w.until = min(w.until, stamp)
        self.walks = kept

    def offset(self, t: float) -> np.ndarray:
        """The body displacement commanded from the run's start up to `t` (base_link axes)."""
        total = self.folded.copy()
        for w in self.walks:
            if w.began >= t:
                break
            total += w.at(t)
        return total

    def between(self, t0: float, t1: float) -> np.ndarray:
        """The body displacement commanded from `t0` to `t1` (base_link axes)."""
        return self.offset(t1) - self.offset(t0)

    def _prune(self, now: float) -> None:
        while len(self.walks) > 1 and self.walks[0].end < now - KEEP_S:
            old = self.walks.pop(0)
            self.folded = self.folded + old.at(old.end)


def compose(pose: np.ndarray, body: np.ndarray) -> np.ndarray:
    """`odom ← base_link` moved by `body` (x, y in its own base_link axes), heading kept."""
    out = np.array(pose, dtype=np.float64)
    out[:3, 3] = out[:3, 3] + out[:3, :2] @ np.asarray(body, dtype=np.float64)
    return out


__all__ = ["CommandedPath", "compose"]
