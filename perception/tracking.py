"""Obstacle tracks across frames: ids, constant-velocity Kalman velocities, a map-frame memory.

Tracks live in arrays (one row per track), so an update costs a few NumPy calls whatever the
number of tracks: well under 1 ms with 200 (benchmarks/tracker.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from perception.errors import PerceptionError

_GATED_OUT = 1e6  # cost of a pair beyond the gate (m): never preferred to a real pair
Visibility = Callable[[NDArray[np.float64]], NDArray[np.bool_]]  # (K, 3) x y r → (K,) in view


@dataclass(frozen=True)
class TrackerConfig:
    """Association gate, filter noise and the memory's rules (SI units)."""

    gate_m: float = 0.6  # largest predicted-to-detected centre distance that associates
    measurement_sigma_m: float = 0.05  # σ of a detected centre
    accel_sigma_mps2: float = (
        0.05  # white-acceleration process noise of the constant-velocity model
    )
    initial_speed_sigma_mps: float = 0.5  # velocity σ of a new track
    max_misses: int = 2  # consecutive frames a track may be in view yet undetected
    min_speed_mps: float = 0.08  # slower tracks count as static: zero velocity, they stay put
    speed_sigmas: float = 2.0  # ... as do tracks whose speed is within this many σ of zero
    clipped_ageing_mps: float = 0.15  # a kept clipped view's σ grows this fast (m/s)
    max_coast_s: float = 20.0  # a moving track unseen this long is forgotten (static ones are kept)

    def __post_init__(self) -> None:
        for key in ("gate_m", "measurement_sigma_m", "accel_sigma_mps2", "initial_speed_sigma_mps"):
            if not getattr(self, key) > 0.0:
                raise PerceptionError(f"tracker: {key} must be > 0, got {getattr(self, key)}")
        if self.max_misses < 0 or self.min_speed_mps < 0.0 or self.max_coast_s <= 0.0:
            raise PerceptionError("tracker: max_misses, min_speed_mps ≥ 0 and max_coast_s > 0")


def gate_pairs(
    a: NDArray[np.float64], b: NDArray[np.float64], gate: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Every pair (row of `a`, row of `b`, distance) of centres at most `gate` apart.

    A sweep along x: `b` sorted once, each centre of `a` takes the run of `b` within ±gate in x,
    and only those candidates are measured. A handful of array passes, no K × M matrix and no
    tree to build (which cost more than the whole update with a few hundred tracks).
    """
    ax, ay = np.ascontiguousarray(a[:, 0]), np.ascontiguousarray(a[:, 1])
    bx, by = np.ascontiguousarray(b[:, 0]), np.ascontiguousarray(b[:, 1])
    order = np.argsort(bx, kind="stable")
    xs = bx[order]
    lo = np.searchsorted(xs, ax - gate, side="left")
    count = np.searchsorted(xs, ax + gate, side="right") - lo
    rows = np.repeat(np.arange(len(a)), count)
    # Candidate k of row i is b's sorted position lo[i] + (k − the first candidate's index).
    before = np.cumsum(count) - count
    cols = order[np.arange(len(rows)) - np.repeat(before - lo, count)]
    dx, dy = ax[rows] - bx[cols], ay[rows] - by[cols]  # 1-D gathers: fast in NumPy
    squared = dx * dx + dy * dy
    near = squared <= gate * gate
    return rows[near], cols[near], np.sqrt(squared[near])


def associate(
    predicted: NDArray[np.float64], detected: NDArray[np.float64], gate: float
) -> NDArray[np.int64]:
    """Pairs `(P, 2)` (track row, detection row), each used once, none beyond the gate, with
    the least summed distance (the shared Hungarian matcher).

    A track and a detection that are each other's only candidate inside the gate pair at
    once (every optimum holds that pair); only the ambiguous rest goes to the assignment, so
    clutter that is spread out costs no assignment problem at all.
    """
    if len(predicted) == 0 or len(detected) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    rows, cols, distance = gate_pairs(predicted, detected, gate)
    per_row = np.bincount(rows, minlength=len(predicted))
    per_col = np.bincount(cols, minlength=len(detected))
    alone = (per_row[rows] == 1) & (per_col[cols] == 1)
    if alone.all():
        return np.column_stack([rows, cols])
    pairs = [np.column_stack([rows[alone], cols[alone]])]
    # The ambiguous rest: one assignment over its rows and columns, pairs beyond the gate
    # priced out (as `match_centres` does, from the distances the trees already gave).
    rest_rows, row_at = np.unique(rows[~alone], return_inverse=True)
    rest_cols, col_at = np.unique(cols[~alone], return_inverse=True)
    cost = np.full((len(rest_rows), len(rest_cols)), _GATED_OUT)
    cost[row_at, col_at] = distance[~alone]
    sub_rows, sub_cols = linear_sum_assignment(cost)
    real = cost[sub_rows, sub_cols] < _GATED_OUT
    pairs.append(np.column_stack([rest_rows[sub_rows[real]], rest_cols[sub_cols[real]]]))
    return np.vstack(pairs).astype(np.int64)


@dataclass(frozen=True)
class Track:
    """One obstacle (a read-only copy of a tracker row): id, state [x, y, vx, vy], covariance."""

    id: int
    state: NDArray[np.float64]
    covariance: NDArray[np.float64]
    radius: float
    t: float  # s, time of the state
    hits: int
    misses: int
    last_seen: float
    radius_weight: float  # Σ 1/σ² of the whole views averaged into `radius`
    whole: bool  # has had a measurement of the whole obstacle (not clipped by the view)
    clipped_sigma: float  # σ (m) of the clipped view that places a never-whole track


_FIELDS = ("id", "state", "axis_cov", "radius", "t", "hits", "misses", "last_seen",
           "radius_weight", "whole", "clipped_sigma")  # fmt: skip


class Tracker:
    """Associates map-frame circles across frames; remembers obstacles out of the sensor's view."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._next_id = 0
        self._t: float | None = None
        self.id = np.zeros(0, dtype=np.int64)
        self.state = np.zeros((0, 4))
        # The x and y axes are filtered alike (the same start, dt, noise and an isotropic σ per
        # detection), so the 4 × 4 covariance is the 2 × 2 (position, velocity) one of either
        # axis on both: three numbers per track, [P_pp, P_pv, P_vv], and plain vector algebra.
        self.axis_cov = np.zeros((0, 3))
        self.radius = np.zeros(0)
        self.t = np.zeros(0)
        self.hits = np.zeros(0, dtype=np.int64)
        self.misses = np.zeros(0, dtype=np.int64)
        self.last_seen = np.zeros(0)
        self.radius_weight = np.zeros(0)
        self.whole = np.zeros(0, dtype=bool)
        self.clipped_sigma = np.zeros(0)

    def __len__(self) -> int:
        return len(self.id)

    @property
    def covariance(self) -> NDArray[np.float64]:
        """`(K, 4, 4)` covariance of [x, y, vx, vy] (built from the per-axis one)."""
        pp, pv, vv = self.axis_cov.T
        out = np.zeros((len(self), 4, 4))
        for axis in (0, 1):
            out[:, axis, axis], out[:, axis + 2, axis + 2] = pp, vv
            out[:, axis, axis + 2] = out[:, axis + 2, axis] = pv
        return out

    @property
    def tracks(self) -> list[Track]:
        """The tracks as read-only rows (for inspection; the tracker keeps arrays)."""
        return [
            Track(int(self.id[k]), self.state[k].copy(), self.covariance[k].copy(),
                  float(self.radius[k]), float(self.t[k]), int(self.hits[k]),
                  int(self.misses[k]), float(self.last_seen[k]), float(self.radius_weight[k]),
                  bool(self.whole[k]), float(self.clipped_sigma[k]))
            for k in range(len(self))
        ]  # fmt: skip

    def moving(self) -> NDArray[np.bool_]:
        """Per track: faster than `min_speed_mps` and than `speed_sigmas` × the velocity's σ."""
        cfg = self.config
        v = self.state[:, 2:]
        # Squared: speed ≥ max(min_speed, k·σ) ⇔ speed² ≥ max(min_speed², k²·var), var ≥ 0.
        var = self.axis_cov[:, 2]  # of each velocity component (the mean of vx's and vy's)
        floor = np.maximum(cfg.min_speed_mps**2, cfg.speed_sigmas**2 * var)
        return np.einsum("ij,ij->i", v, v) >= floor

    def update(
        self,
        circles: NDArray[np.float64],
        t: float,
        *,
        visible: Visibility | None = None,
        partial: NDArray[np.bool_] | None = None,
        sigma: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Fold in one frame's map-frame circles `(M, 3)` at time t (s); return `tracked()`.

        `visible` says which remembered circles the sensor should have seen in this frame; a track
        in view but undetected for more than `max_misses` frames is dropped, one out of view kept.
        `partial` marks circles clipped by the edge of the view: they start tracks and keep them
        alive, and place only tracks never seen whole, without velocity: a clipped arc fits
        off-centre.
        `sigma` (M,) is each circle's measurement σ (m), e.g. growing with range; default
        `measurement_sigma_m`. Radii are averaged with weights 1/σ².
        """
        circles = np.asarray(circles, dtype=np.float64)
        if circles.size == 0:
            circles = np.zeros((0, 3))
        if circles.ndim != 2 or circles.shape[1] < 3 or not np.isfinite(circles[:, :3]).all():
            raise PerceptionError(f"tracker: circles must be finite (M, 3+), got {circles.shape}")
        if self._t is not None and t < self._t:
            raise PerceptionError(f"tracker: time went back from {self._t} s to {t} s")
        self._t = t
        cfg = self.config
        m = len(circles)
        clipped = np.zeros(m, dtype=bool) if partial is None else np.asarray(partial, dtype=bool)
        if clipped.shape != (m,):
            raise PerceptionError(f"tracker: partial mask {clipped.shape} for {m} circles")
        sig = np.full(m, cfg.measurement_sigma_m) if sigma is None else np.asarray(sigma, float)
        if sig.shape != (m,) or not (sig > 0.0).all():
            raise PerceptionError(f"tracker: sigma must be (M,) > 0, got {sig.shape}")
        if len(self):
            self._predict(t)
        pairs = associate(self.state[:, :2], circles[:, :2], cfg.gate_m)
        rows, cols = pairs[:, 0], pairs[:, 1]
        if len(rows):
            self._correct(rows, circles[cols, :3], t, clipped[cols], sig[cols])
        matched = np.zeros(len(self), dtype=bool)
        matched[rows] = True
        unmatched = np.flatnonzero(~matched)
        if unmatched.size and visible is not None:
            seen = np.asarray(visible(self._circles(unmatched)), dtype=bool)
            self.misses[unmatched[seen]] += 1
        moving = self.moving()
        coasting = moving & (t - self.last_seen > cfg.max_coast_s)
        keep = matched | ((self.misses <= cfg.max_misses) & ~coasting)
        if not keep.all():
            self._take(keep)
            moving = moving[keep]
        new = np.ones(m, dtype=bool)
        new[cols] = False
        if new.any():
            self._add(circles[new, :3], t, clipped[new], sig[new])
            # A new track has no velocity: never moving (its speed is 0, its σ > 0).
            moving = np.concatenate([moving, np.zeros(int(new.sum()), dtype=bool)])
        return self._tracked(moving)

    def _predict(self, t: float) -> None:
        dt = t - self.t
        go = dt > 0.0
        if not go.any():
            return
        dt = np.where(go, dt, 0.0)
        moving = self.moving()
        # P ← F P Fᵀ + Q per axis, F = [[1, dt], [0, 1]], Q = σₐ² g gᵀ with g = [dt²/2, dt].
        pp, pv, vv = self.axis_cov[:, 0], self.axis_cov[:, 1], self.axis_cov[:, 2]
        q = self.config.accel_sigma_mps2**2 * dt * dt
        self.axis_cov = np.column_stack(
            [
                pp + dt * (2.0 * pv + dt * vv) + q * dt * dt / 4.0,
                pv + dt * vv + q * dt / 2.0,
                vv + q,
            ]
        )
        # A static obstacle does not creep with the velocity noise: its position stays.
        self.state[:, :2] += self.state[:, 2:] * np.where(moving, dt, 0.0)[:, None]
        self.t = np.where(go, t, self.t)

    def _correct(
        self, rows: NDArray[np.int64], circle: NDArray[np.float64], t: float,
        clipped: NDArray[np.bool_], sigma: NDArray[np.float64],
    ) -> None:  # fmt: skip
        cfg = self.config
        self.misses[rows] = 0
        whole = self.whole[rows]
        # A clipped arc fits off-centre and its bias drifts as the view changes: it places a
        # track never seen whole (the least clipped view, ageing at the coast speed), but gives
        # no velocity.
        if clipped.any():
            aged = self.clipped_sigma[rows] + cfg.clipped_ageing_mps * (t - self.last_seen[rows])
            place = clipped & ~whole & (sigma <= aged)
            r = rows[place]
            self.state[r, :2] = circle[place, :2]
            self.radius[r] = circle[place, 2]
            self.clipped_sigma[r] = sigma[place]
        self.last_seen[rows] = t
        # First whole view: restart position and radius, keep the velocity.
        first = ~clipped & ~whole
        if first.any():
            r, s2 = rows[first], sigma[first] ** 2
            self.whole[r] = True
            self.hits[r] += 1
            self.state[r, :2] = circle[first, :2]
            cov = self.axis_cov[r]
            cov[:, 0], cov[:, 1] = s2, 0.0  # the position restarts; the velocity's σ stays
            self.axis_cov[r] = cov
            self.radius[r], self.radius_weight[r] = circle[first, 2], 1.0 / s2
        # Later whole views: a Kalman update of the position (H picks x, y).
        kalman = ~clipped & whole
        r, z, s2 = rows[kalman], circle[kalman], sigma[kalman] ** 2
        if r.size == 0:
            return
        self.hits[r] += 1
        # Rows are gathered whole and scattered back whole: NumPy is slow at mixing an index
        # array with slices (`a[r, :2]`), fast at whole rows (`a[r]`).
        cov, state = self.axis_cov[r], self.state[r]
        pp, pv, vv = cov[:, 0], cov[:, 1], cov[:, 2]
        # Per axis: S = P_pp + σ², gain = [P_pp, P_pv] / S; the same for x and y.
        gain_p, gain_v = pp / (pp + s2), pv / (pp + s2)
        innovation = z[:, :2] - state[:, :2]
        state[:, :2] += gain_p[:, None] * innovation
        state[:, 2:] += gain_v[:, None] * innovation
        self.state[r] = state
        self.axis_cov[r] = np.column_stack([pp - gain_p * pp, pv - gain_p * pv, vv - gain_v * pv])
        weight = 1.0 / s2
        total = self.radius_weight[r] + weight
        self.radius[r] = (self.radius[r] * self.radius_weight[r] + z[:, 2] * weight) / total
        self.radius_weight[r] = total

    def _take(self, keep: NDArray[np.bool_]) -> None:
        for name in _FIELDS:
            setattr(self, name, getattr(self, name)[keep])

    def _add(
        self, circles: NDArray[np.float64], t: float, clipped: NDArray[np.bool_],
        sigma: NDArray[np.float64],
    ) -> None:  # fmt: skip
        n = len(circles)
        if n == 0:
            return
        cov = np.column_stack(
            [sigma**2, np.zeros(n), np.full(n, self.config.initial_speed_sigma_mps**2)]
        )
        rows = {
            "id": np.arange(self._next_id, self._next_id + n, dtype=np.int64),
            "state": np.column_stack([circles[:, :2], np.zeros((n, 2))]),
            "axis_cov": cov, "radius": circles[:, 2].copy(), "t": np.full(n, t),
            "hits": np.ones(n, dtype=np.int64), "misses": np.zeros(n, dtype=np.int64),
            "last_seen": np.full(n, t), "radius_weight": np.where(clipped, 0.0, sigma**-2.0),
            "whole": ~clipped, "clipped_sigma": np.full(n, np.inf),
        }  # fmt: skip
        self._next_id += n
        for name in _FIELDS:
            setattr(self, name, np.concatenate([getattr(self, name), rows[name]]))

    def _circles(self, index: NDArray[np.int64]) -> NDArray[np.float64]:
        return np.column_stack([self.state[index, :2], self.radius[index]])

    def tracked(self) -> NDArray[np.float64]:
        """Every remembered obstacle `(K, 5)`: x, y, r, vx, vy (map frame); slow ones at v = 0."""
        return self._tracked(self.moving())

    def _tracked(self, moving: NDArray[np.bool_]) -> NDArray[np.float64]:
        out = np.empty((len(self), 5))
        out[:, :2], out[:, 2], out[:, 3:] = self.state[:, :2], self.radius, self.state[:, 2:]
        out[~moving, 3:] = 0.0
        return out

    def ids(self) -> NDArray[np.int64]:
        """Track ids, in the order of `tracked()`."""
        return self.id.copy()


__all__ = ["Track", "Tracker", "TrackerConfig", "Visibility", "associate"]
