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

# The track table's columns: one float row per track, so that dropping, adding and gathering
# tracks is one array operation each, not one per field. x, y, r, vx, vy first: they are the
# output (`tracked()`) and the visibility test's circles as they stand. Counts and flags are
# exact in float64.
X, Y, RADIUS, VX, VY = 0, 1, 2, 3, 4
# The x and y axes are filtered alike (the same start, dt, noise and an isotropic σ per
# detection), so the 4 × 4 covariance is the 2 × 2 (position, velocity) one of either axis on
# both: three numbers per track, P_pp, P_pv, P_vv, and plain vector algebra.
PP, PV, VV = 5, 6, 7
LAST_SEEN, RADIUS_WEIGHT, CLIPPED_SIGMA, HITS, MISSES, WHOLE = 8, 9, 10, 11, 12, 13
_COLUMNS = 14
_NO_ROWS = np.zeros(0, dtype=np.intp)
_DENSE_PAIRS = 4096  # a × b pairs up to which `gate_pairs` measures them all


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

    Few pairs in all (`_DENSE_PAIRS`): every one measured, the fewest array passes. Else a
    sweep along x: `b` sorted once, each centre of `a` takes the run of `b` within ±gate in x,
    and only those candidates are measured. A handful of array passes, no K × M matrix and no
    tree to build (which cost more than the whole update with a few hundred tracks).
    """
    if len(a) * len(b) <= _DENSE_PAIRS or len(a) == 0 or len(b) == 0:
        dx = a[:, 0, None] - b[:, 0]
        dy = a[:, 1, None] - b[:, 1]
        squared = dx * dx + dy * dy
        rows, cols = np.nonzero(squared <= gate * gate)
        return rows, cols, np.sqrt(squared[rows, cols])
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
    rows, cols = _associate(predicted, detected, gate)
    return np.column_stack([rows, cols]).astype(np.int64)


def _associate(
    predicted: NDArray[np.float64], detected: NDArray[np.float64], gate: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    # `associate` as (track rows, detection rows).
    k, m = len(predicted), len(detected)
    if k == 0 or m == 0:
        return _NO_ROWS, _NO_ROWS
    rows, cols, distance = gate_pairs(predicted, detected, gate)
    if len(rows) == 0:
        return rows, cols
    per_row, per_col = np.bincount(rows, minlength=k), np.bincount(cols, minlength=m)
    alone = (per_row[rows] == 1) & (per_col[cols] == 1)
    if alone.all():
        return rows, cols
    rest = ~alone
    rest_r, rest_c = rows[rest], cols[rest]
    # The ambiguous rows and columns in order, from masks: `np.unique` sorts, and cost more
    # than the rest of a small update. Pairs beyond the gate priced out (as `match_centres`
    # does, from the distances the sweep already gave).
    in_rest = np.zeros(k, dtype=bool)
    in_rest[rest_r] = True
    sub_rows = np.flatnonzero(in_rest)
    in_rest = np.zeros(m, dtype=bool)
    in_rest[rest_c] = True
    sub_cols = np.flatnonzero(in_rest)
    cost = np.full((len(sub_rows), len(sub_cols)), _GATED_OUT)
    cost[np.searchsorted(sub_rows, rest_r), np.searchsorted(sub_cols, rest_c)] = distance[rest]
    pick_r, pick_c = linear_sum_assignment(cost)
    real = cost[pick_r, pick_c] < _GATED_OUT
    return (np.concatenate([rows[alone], sub_rows[pick_r[real]]]),
            np.concatenate([cols[alone], sub_cols[pick_c[real]]]))  # fmt: skip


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


class Tracker:
    """Associates map-frame circles across frames; remembers obstacles out of the sensor's view.

    The tracks are rows of one table (see the column constants); every track's state is at the
    time of the last update, so one predict step (a scalar dt) serves them all.
    """

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._next_id = 0
        self._t: float | None = None
        self._table = np.zeros((0, _COLUMNS))
        self.id = np.zeros(0, dtype=np.int64)
        cfg = self.config
        # A new track's row before its detection is written in: at rest, never clipped-placed.
        self._new_row = np.zeros(_COLUMNS)
        self._new_row[[VV, CLIPPED_SIGMA]] = cfg.initial_speed_sigma_mps**2, np.inf
        self._new_row[[HITS, WHOLE]] = 1.0  # one view, whole unless clipped
        self._min_speed2 = cfg.min_speed_mps**2
        self._sigmas2 = cfg.speed_sigmas**2
        self._accel2 = cfg.accel_sigma_mps2**2
        self._moving_now = np.zeros(0, dtype=bool)  # `moving()` as of the last update

    def __len__(self) -> int:
        return len(self.id)

    # Read-only views of the table's columns (for inspection and tests).
    @property
    def state(self) -> NDArray[np.float64]:
        """`(K, 4)` x, y, vx, vy (map frame)."""
        return self._table[:, [X, Y, VX, VY]]

    @property
    def axis_cov(self) -> NDArray[np.float64]:
        """`(K, 3)` per-axis covariance P_pp, P_pv, P_vv."""
        return self._table[:, PP : VV + 1].copy()

    @property
    def radius(self) -> NDArray[np.float64]:
        """`(K,)` radius (m)."""
        return self._table[:, RADIUS].copy()

    @property
    def t(self) -> NDArray[np.float64]:
        """`(K,)` time of each state (s): the last update's, for every track."""
        return np.full(len(self), np.nan if self._t is None else self._t)

    @property
    def hits(self) -> NDArray[np.int64]:
        """`(K,)` whole views folded in."""
        return self._table[:, HITS].astype(np.int64)

    @property
    def misses(self) -> NDArray[np.int64]:
        """`(K,)` consecutive frames in view yet undetected."""
        return self._table[:, MISSES].astype(np.int64)

    @property
    def last_seen(self) -> NDArray[np.float64]:
        """`(K,)` time of the last detection (s)."""
        return self._table[:, LAST_SEEN].copy()

    @property
    def radius_weight(self) -> NDArray[np.float64]:
        """`(K,)` Σ 1/σ² of the whole views averaged into `radius`."""
        return self._table[:, RADIUS_WEIGHT].copy()

    @property
    def whole(self) -> NDArray[np.bool_]:
        """`(K,)` has had a measurement of the whole obstacle (not clipped by the view)."""
        return self._table[:, WHOLE] > 0.0

    @property
    def clipped_sigma(self) -> NDArray[np.float64]:
        """`(K,)` σ (m) of the clipped view that places a never-whole track."""
        return self._table[:, CLIPPED_SIGMA].copy()

    @property
    def covariance(self) -> NDArray[np.float64]:
        """`(K, 4, 4)` covariance of [x, y, vx, vy] (built from the per-axis one)."""
        pp, pv, vv = self._table[:, PP], self._table[:, PV], self._table[:, VV]
        out = np.zeros((len(self), 4, 4))
        for axis in (0, 1):
            out[:, axis, axis], out[:, axis + 2, axis + 2] = pp, vv
            out[:, axis, axis + 2] = out[:, axis + 2, axis] = pv
        return out

    @property
    def tracks(self) -> list[Track]:
        """The tracks as read-only rows (for inspection; the tracker keeps a table)."""
        state, covariance, t = self.state, self.covariance, self.t
        return [
            Track(int(self.id[k]), state[k], covariance[k], float(row[RADIUS]), float(t[k]),
                  int(row[HITS]), int(row[MISSES]), float(row[LAST_SEEN]),
                  float(row[RADIUS_WEIGHT]), bool(row[WHOLE]), float(row[CLIPPED_SIGMA]))
            for k, row in enumerate(self._table)
        ]  # fmt: skip

    def moving(self) -> NDArray[np.bool_]:
        """Per track: faster than `min_speed_mps` and than `speed_sigmas` × the velocity's σ."""
        return self._moving(self._table)

    def _moving(self, table: NDArray[np.float64]) -> NDArray[np.bool_]:
        # Squared: speed ≥ max(min_speed, k·σ) ⇔ speed² ≥ max(min_speed², k²·var), var ≥ 0
        # (var: of each velocity component, the mean of vx's and vy's).
        vx, vy = table[:, VX], table[:, VY]
        return vx * vx + vy * vy >= np.maximum(self._min_speed2, self._sigmas2 * table[:, VV])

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
        # One sum is finite exactly when every value is (short of an overflow, checked fully).
        if (
            circles.ndim != 2
            or circles.shape[1] < 3
            or not (np.isfinite(circles[:, :3].sum()) or np.isfinite(circles[:, :3]).all())
        ):
            raise PerceptionError(f"tracker: circles must be finite (M, 3+), got {circles.shape}")
        if self._t is not None and t < self._t:
            raise PerceptionError(f"tracker: time went back from {self._t} s to {t} s")
        cfg = self.config
        m = len(circles)
        clipped = None if partial is None else np.asarray(partial, dtype=bool)
        if clipped is not None and clipped.shape != (m,):
            raise PerceptionError(f"tracker: partial mask {clipped.shape} for {m} circles")
        if clipped is not None and not clipped.any():
            clipped = None  # no clipped view: the plain path
        sig = np.full(m, cfg.measurement_sigma_m) if sigma is None else np.asarray(sigma, float)
        if sig.shape != (m,) or (m and not sig.min() > 0.0):
            raise PerceptionError(f"tracker: sigma must be (M,) > 0, got {sig.shape}")
        table = self._table
        k = len(table)
        if k and self._t is not None and t > self._t:
            self._predict(table, t - self._t)
        self._t = t
        rows, cols = _associate(table, circles, cfg.gate_m)
        if len(rows):
            self._correct(table, rows, circles[cols], t,
                          None if clipped is None else clipped[cols], sig[cols])  # fmt: skip
        moving = self._moving(table)
        if len(rows) < k:
            matched = np.zeros(k, dtype=bool)
            matched[rows] = True
            lost = np.flatnonzero(~matched)
            gone = table[lost]
            if visible is not None:
                gone[:, MISSES] += np.asarray(visible(gone[:, : RADIUS + 1]), dtype=bool)
                table[lost, MISSES] = gone[:, MISSES]
            # Missed too often in view, or a moving track unseen too long (a static one is kept).
            drop = (gone[:, MISSES] > cfg.max_misses) | (
                moving[lost] & (t - gone[:, LAST_SEEN] > cfg.max_coast_s)
            )
            if drop.any():
                keep = np.ones(k, dtype=bool)
                keep[lost[drop]] = False
                table, moving = table[keep], moving[keep]
                self.id = self.id[keep]
        if len(cols) < m:
            new = np.ones(m, dtype=bool)
            new[cols] = False
            table = self._add(table, circles[new], t, None if clipped is None else clipped[new],
                              sig[new])  # fmt: skip
            # A new track has no velocity: never moving (its speed is 0, its σ > 0).
            moving = np.concatenate([moving, np.zeros(m - len(cols), dtype=bool)])
        self._table, self._moving_now = table, moving
        return self._tracked(moving)

    def _predict(self, table: NDArray[np.float64], dt: float) -> None:
        # In place. P ← F P Fᵀ + Q per axis, F = [[1, dt], [0, 1]], Q = σₐ² g gᵀ with
        # g = [dt²/2, dt]: on the rows [P_pp, P_pv, P_vv], one product and one sum.
        q = self._accel2 * dt * dt
        step = np.array([[1.0, 0.0, 0.0], [2.0 * dt, 1.0, 0.0], [dt * dt, dt, 1.0]])
        cov = table[:, PP : VV + 1]
        table[:, PP : VV + 1] = cov @ step + np.array([q * dt * dt / 4.0, q * dt / 2.0, q])
        # A static obstacle does not creep with the velocity noise: its position stays. The
        # moving flags are the last update's, on this very state.
        table[:, X : Y + 1] += table[:, VX : VY + 1] * (self._moving_now * dt)[:, None]

    def _correct(
        self, table: NDArray[np.float64], rows: NDArray[np.int64], circle: NDArray[np.float64],
        t: float, clipped: NDArray[np.bool_] | None, sigma: NDArray[np.float64],
    ) -> None:  # fmt: skip
        # In place, on the matched rows gathered whole and scattered back whole: NumPy is slow
        # at mixing an index array with slices (`a[r, :2]`), fast at whole rows (`a[r]`).
        cfg = self.config
        got = table[rows]
        whole = got[:, WHOLE] > 0.0
        s2 = sigma * sigma
        if clipped is not None:
            # A clipped arc fits off-centre and its bias drifts as the view changes: it places
            # a track never seen whole (the least clipped view, ageing at the coast speed), but
            # gives no velocity.
            aged = got[:, CLIPPED_SIGMA] + cfg.clipped_ageing_mps * (t - got[:, LAST_SEEN])
            place = np.flatnonzero(clipped & ~whole & (sigma <= aged))
            got[place, X : RADIUS + 1] = circle[place, :3]
            got[place, CLIPPED_SIGMA] = sigma[place]
            kalman = ~clipped & whole
            first = ~clipped & ~whole
        else:
            kalman, first = whole, ~whole
        got[:, MISSES] = 0.0
        got[:, LAST_SEEN] = t
        if first.any():
            # First whole view: restart position and radius, keep the velocity.
            f = np.flatnonzero(first)
            got[f, X : RADIUS + 1] = circle[f, :3]
            got[f, PP], got[f, PV] = s2[f], 0.0  # the position restarts; the velocity's σ stays
            got[f, RADIUS_WEIGHT] = 1.0 / s2[f]
            got[f, WHOLE] = 1.0
            got[f, HITS] += 1.0
        if kalman.all():
            self._kalman(got, circle, s2)
        elif kalman.any():
            r = np.flatnonzero(kalman)
            sub = got[r]
            self._kalman(sub, circle[r], s2[r])
            got[r] = sub
        table[rows] = got

    @staticmethod
    def _kalman(got: NDArray[np.float64], z: NDArray[np.float64], s2: NDArray[np.float64]) -> None:
        # Later whole views, in place: a Kalman update of the position (H picks x, y). Per axis:
        # S = P_pp + σ², gain = [P_pp, P_pv] / S; the same for x and y.
        got[:, HITS] += 1.0
        pp, pv, vv = got[:, PP], got[:, PV], got[:, VV]
        gain_p, gain_v = pp / (pp + s2), pv / (pp + s2)
        innovation = z[:, :2] - got[:, X : Y + 1]
        got[:, X : Y + 1] += gain_p[:, None] * innovation
        got[:, VX : VY + 1] += gain_v[:, None] * innovation
        # vv before pv, pv before pp: each reads the others' prior values.
        got[:, VV] = vv - gain_v * pv
        got[:, PV] = pv - gain_p * pv
        got[:, PP] = pp - gain_p * pp
        weight = 1.0 / s2
        total = got[:, RADIUS_WEIGHT] + weight
        got[:, RADIUS] = (got[:, RADIUS] * got[:, RADIUS_WEIGHT] + z[:, 2] * weight) / total
        got[:, RADIUS_WEIGHT] = total

    def _add(
        self, table: NDArray[np.float64], circles: NDArray[np.float64], t: float,
        clipped: NDArray[np.bool_] | None, sigma: NDArray[np.float64],
    ) -> NDArray[np.float64]:  # fmt: skip
        n = len(circles)
        rows = np.empty((n, _COLUMNS))
        rows[:] = self._new_row
        rows[:, X : RADIUS + 1] = circles[:, :3]
        rows[:, PP] = sigma * sigma
        rows[:, LAST_SEEN] = t
        rows[:, RADIUS_WEIGHT] = sigma**-2.0
        if clipped is not None:
            rows[clipped, RADIUS_WEIGHT] = 0.0
            rows[clipped, WHOLE] = 0.0
        self.id = np.concatenate([self.id, np.arange(self._next_id, self._next_id + n)])
        self._next_id += n
        return np.concatenate([table, rows])

    def tracked(self) -> NDArray[np.float64]:
        """Every remembered obstacle `(K, 5)`: x, y, r, vx, vy (map frame); slow ones at v = 0."""
        return self._tracked(self.moving())

    def _tracked(self, moving: NDArray[np.bool_]) -> NDArray[np.float64]:
        out = self._table[:, : VY + 1].copy()
        np.copyto(out[:, VX:], 0.0, where=~moving[:, None])
        return out

    def ids(self) -> NDArray[np.int64]:
        """Track ids, in the order of `tracked()`."""
        return self.id.copy()


__all__ = ["Track", "Tracker", "TrackerConfig", "Visibility", "associate", "gate_pairs"]
