"""Obstacle tracks across frames: ids, constant-velocity Kalman velocities, a map-frame memory.

Tracks live in one array (a row per field, a column per track), so an update is a fixed number
of NumPy calls whatever the number of tracks. With a few hundred tracks those calls cost more than
their arithmetic (2–5 µs each on a small machine), so the update is written for few calls: every
track updated in place at once (no gather and scatter of the matched ones), the cheap forms
(`take`/`compress`, not fancy indexing; `count_nonzero`, not `any`), the predict step as one
matrix product (benchmarks/tracker.py: 0.9 ms with 200 obstacles on a busy 2-core machine).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from perception.errors import PerceptionError

_GATED_OUT = 1e6  # cost of a pair beyond the gate (m): never preferred to a real pair
Visibility = Callable[[NDArray[np.float64]], NDArray[np.bool_]]  # (K, 3) x y r → (K,) in view

# The track table's fields: one float row per field, one column per track, so that dropping,
# adding and gathering tracks is one array operation each, not one per field, and a field (or
# two adjacent ones) is contiguous for arithmetic. x, y, r and the velocity as output (zero for
# a static track) first: `tracked()` is the first five fields as they stand, and the visibility
# test's circles the first three. Counts and flags are exact in float64.
X, Y, RADIUS, OUT_VX, OUT_VY = 0, 1, 2, 3, 4
VX, VY = 5, 6  # the filtered velocity (a static track keeps it, to move on when it is sure)
# The x and y axes are filtered alike (the same start, dt, noise and an isotropic σ per
# detection), so the 4 × 4 covariance is the 2 × 2 (position, velocity) one of either axis on
# both: three numbers per track, P_pp, P_pv, P_vv, and plain vector algebra.
PP, PV, VV = 7, 8, 9
ONE = 10  # a constant 1: the predict step, position and covariance noise, is one product
RADIUS_WEIGHT, CLIPPED_SIGMA, HITS, WHOLE = 11, 12, 13, 14
LAST_SEEN, MISSES = 15, 16  # adjacent: a detection sets both in one call
_COLUMNS = 17
_NO_ROWS = np.zeros(0, dtype=np.intp)
_DENSE_PAIRS = 4096  # a × b pairs up to which `gate_pairs` measures them all
_DENSE_ASSIGNMENT = 2500  # tracks × detections up to which one assignment takes every pair
_GAIN_ROWS = np.array([PP, PP, PV])  # the Kalman gains' numerators, per covariance field
_COV_ROWS = np.array([PP, PV, PV])  # ... and what they multiply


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
    rows, cols, squared = _gate_pairs(a, b, gate)
    return rows, cols, np.sqrt(squared)


def _gate_pairs(
    a: NDArray[np.float64], b: NDArray[np.float64], gate: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    # `gate_pairs` with squared distances (the tracker needs the distance of few pairs).
    if len(a) * len(b) <= _DENSE_PAIRS or len(a) == 0 or len(b) == 0:
        squared = _squared_distances(a, b)
        rows, cols = np.nonzero(squared <= gate * gate)
        return rows, cols, squared[rows, cols]
    # 1-D gathers and arithmetic (NumPy is slow on strided 2-D blocks); x and y as one complex
    # number, so that each pair's offset is two gathers, not four.
    bx, ax = b[:, 0], a[:, 0]
    order = np.argsort(bx, kind="stable")
    xs = bx.take(order)
    rows, at = sweep_window(xs, ax - gate, ax + gate)
    za = 1j * a[:, 1]  # (exact: 0 + 1j·y, then x + that)
    za += ax
    zb = 1j * b[:, 1].take(order)
    zb += xs
    offset = za.take(rows)
    offset -= zb.take(at)
    squared = offset.real * offset.real
    squared += offset.imag * offset.imag
    near = (squared <= gate * gate).nonzero()[0]  # few: gathered, not compressed
    return rows.take(near), order.take(at.take(near)), squared.take(near)


def sweep_window(
    keys: NDArray[np.float64], low: NDArray[np.float64], high: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every pair (i, k) with `low[i] ≤ keys[k] ≤ high[i]`, `keys` sorted: rows i and positions k.

    Row i's candidates are the run lo[i] … hi[i] − 1 of `keys`; laid end to end, candidate j (of
    all) is row i's at position lo[i] + j − (its first's j), that is j + hi[i] − Σ count[: i + 1].
    """
    lo = keys.searchsorted(low, side="left")
    hi = keys.searchsorted(high, side="right")
    count = hi - lo
    rows = np.arange(len(low)).repeat(count)
    at = np.arange(len(rows))
    at += (hi - count.cumsum()).repeat(count)
    return rows, at


def _squared_distances(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    # (A, B) squared centre distances, in place where it can.
    dx = a[:, 0, None] - b[:, 0]
    dy = a[:, 1, None] - b[:, 1]
    dx *= dx
    dy *= dy
    dx += dy
    return dx


def _finite(values: NDArray[np.float64]) -> bool:
    # One sum is finite exactly when every value is (short of an overflow, checked fully);
    # summed flat when the values are contiguous (a strided 2-D sum costs more).
    flat = values.reshape(-1) if values.flags.c_contiguous else values
    return math.isfinite(np.add.reduce(flat, axis=None)) or bool(np.isfinite(values).all())


def associate(
    predicted: NDArray[np.float64], detected: NDArray[np.float64], gate: float
) -> NDArray[np.int64]:
    """Pairs `(P, 2)` (track row, detection row), each used once, none beyond the gate, with
    the least summed distance (the shared Hungarian matcher).

    A small problem (`_DENSE_ASSIGNMENT` pairs) is one assignment on every pair, those beyond
    the gate priced out. In a larger one, a track and a detection that are each other's only
    candidate inside the gate pair at once (every optimum holds that pair); only the
    ambiguous rest goes to the assignment, so clutter that is spread out costs no assignment
    problem at all.
    """
    rows, cols = _associate(predicted, detected, gate)
    return np.column_stack([rows, cols]).astype(np.int64)


def _associate(
    predicted: NDArray[np.float64], detected: NDArray[np.float64], gate: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    # `associate` as (track rows, detection rows), in no particular order.
    k, m = len(predicted), len(detected)
    if k == 0 or m == 0:
        return _NO_ROWS, _NO_ROWS
    if k * m <= _DENSE_ASSIGNMENT:
        # Fewer array passes than sorting out the unambiguous pairs first, and the
        # assignment itself costs a few µs at this size.
        squared = _squared_distances(predicted, detected)
        cost = np.sqrt(squared)
        cost[squared > gate * gate] = _GATED_OUT
        pick_r, pick_c = linear_sum_assignment(cost)
        real = cost[pick_r, pick_c] < _GATED_OUT
        return pick_r.compress(real), pick_c.compress(real)
    rows, cols, squared = _gate_pairs(predicted, detected, gate)
    if len(rows) == 0:
        return rows, cols
    per_row, per_col = np.bincount(rows, minlength=k), np.bincount(cols, minlength=m)
    if np.maximum.reduce(per_row) == 1 and np.maximum.reduce(per_col) == 1:  # all alone
        return rows, cols
    alone = per_row.take(rows) + per_col.take(cols) == 2  # (each count is ≥ 1)
    rest = ~alone
    rest_r, rest_c = rows.compress(rest), cols.compress(rest)
    # The ambiguous rows and columns in order, from masks: `np.unique` sorts, and cost more
    # than the rest of a small update. Pairs beyond the gate priced out (as `match_centres`
    # does, from the distances the sweep already gave).
    in_rest = np.zeros(k, dtype=bool)
    in_rest[rest_r] = True
    sub_rows = in_rest.nonzero()[0]
    in_rest = np.zeros(m, dtype=bool)
    in_rest[rest_c] = True
    sub_cols = in_rest.nonzero()[0]
    cost = np.empty((len(sub_rows), len(sub_cols)))
    cost.fill(_GATED_OUT)
    distance = np.sqrt(squared.compress(rest))
    cost[sub_rows.searchsorted(rest_r), sub_cols.searchsorted(rest_c)] = distance
    pick_r, pick_c = linear_sum_assignment(cost)
    real = cost[pick_r, pick_c] < _GATED_OUT
    picked_r, picked_c = sub_rows.take(pick_r.compress(real)), sub_cols.take(pick_c.compress(real))
    return (np.concatenate([rows.compress(alone), picked_r]),
            np.concatenate([cols.compress(alone), picked_c]))  # fmt: skip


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

    The tracks are columns of one table (see the field constants); every track's state is at
    the time of the last update, so one predict step (a scalar dt) serves them all.
    """

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._next_id = 0
        self._t: float | None = None
        self._fields = np.zeros((_COLUMNS, 0))  # one column per track, one row per field
        self.id = np.zeros(0, dtype=np.int64)
        cfg = self.config
        # A new track's row before its detection is written in: at rest, never clipped-placed.
        self._new_row = np.zeros(_COLUMNS)
        self._new_row[[VV, CLIPPED_SIGMA]] = cfg.initial_speed_sigma_mps**2, np.inf
        self._new_row[[HITS, WHOLE, ONE]] = 1.0  # one view, whole unless clipped
        self._min_speed2 = cfg.min_speed_mps**2
        self._sigmas2 = cfg.speed_sigmas**2
        self._accel2 = cfg.accel_sigma_mps2**2
        self._step = np.eye(ONE + 1)  # `_predict`'s, written for each dt
        self._seen_now = np.zeros((2, 1))  # `_correct`'s [LAST_SEEN, MISSES] of a detected track

    def __len__(self) -> int:
        return len(self.id)

    @property
    def _table(self) -> NDArray[np.float64]:
        # `(K, fields)`: one row per track, a view for the read-only accessors below.
        return self._fields.T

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
        return self._moving(self._fields)

    def _moving(self, f: NDArray[np.float64]) -> NDArray[np.bool_]:
        # Squared: speed ≥ max(min_speed, k·σ) ⇔ speed² ≥ max(min_speed², k²·var), var ≥ 0
        # (var: of each velocity component, the mean of vx's and vy's).
        v = f[VX : VY + 1] * f[VX : VY + 1]
        speed2 = np.add.reduce(v, axis=0)  # vx² + vy²
        return speed2 >= np.maximum(self._min_speed2, self._sigmas2 * f[VV])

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
        if circles.ndim != 2 or circles.shape[1] < 3 or not _finite(circles[:, :3]):
            raise PerceptionError(f"tracker: circles must be finite (M, 3+), got {circles.shape}")
        if self._t is not None and t < self._t:
            raise PerceptionError(f"tracker: time went back from {self._t} s to {t} s")
        cfg = self.config
        m = len(circles)
        clipped = None if partial is None else np.asarray(partial, dtype=bool)
        if clipped is not None and clipped.shape != (m,):
            raise PerceptionError(f"tracker: partial mask {clipped.shape} for {m} circles")
        if clipped is not None and not np.count_nonzero(clipped):
            clipped = None  # no clipped view: the plain path
        sig = np.full(m, cfg.measurement_sigma_m) if sigma is None else np.asarray(sigma, float)
        if sig.shape != (m,) or (m and not np.minimum.reduce(sig) > 0.0):
            raise PerceptionError(f"tracker: sigma must be (M,) > 0, got {sig.shape}")
        f = self._fields
        k = f.shape[1]
        if k and self._t is not None and t > self._t:
            self._predict(f, t - self._t)
        self._t = t
        rows, cols = _associate(f[: Y + 1].T, circles, cfg.gate_m)
        matched = np.zeros(k, dtype=bool)
        matched[rows] = True
        if len(rows):
            self._correct(f, matched, rows, cols, circles, t, clipped, sig)
        moving = self._moving(f)
        if len(rows) < k:
            if visible is not None:
                lost = (~matched).nonzero()[0]
                seen = np.asarray(visible(f[: RADIUS + 1].take(lost, axis=1).T), dtype=bool)
                misses = f[MISSES]
                misses[lost] += seen
            # Missed too often in view, or a moving track unseen too long (a static one is
            # kept). A matched track has no misses and was seen now: neither.
            drop = f[MISSES] > cfg.max_misses
            if t - np.minimum.reduce(f[LAST_SEEN]) > cfg.max_coast_s:  # rare: test them all
                drop |= moving & (t - f[LAST_SEEN] > cfg.max_coast_s)
            if np.count_nonzero(drop):
                keep = ~drop
                f, moving = f.compress(keep, axis=1), moving.compress(keep)
                self.id = self.id.compress(keep)
        # The output velocity: the filtered one where the track moves, else zero.
        np.multiply(f[VX : VY + 1], moving, out=f[OUT_VX : OUT_VY + 1])
        if len(cols) < m:
            new = np.ones(m, dtype=bool)
            new[cols] = False
            f = self._add(f, circles.compress(new, axis=0), t,
                          None if clipped is None else clipped.compress(new),
                          sig.compress(new))  # fmt: skip
        self._fields = f
        return f[: OUT_VY + 1].T.copy()

    def _predict(self, f: NDArray[np.float64], dt: float) -> None:
        # In place, one matrix product on the fields up to ONE: x, y += dt · output velocity
        # (a static obstacle does not creep with the velocity noise: its output velocity is
        # zero; the moving flags are the last update's, on this very state), and per axis
        # P ← F P Fᵀ + Q, F = [[1, dt], [0, 1]], Q = σₐ² g gᵀ with g = [dt²/2, dt], on
        # [P_pp, P_pv, P_vv]. The other fields keep their values (a unit row, exact).
        q = self._accel2 * dt * dt
        step = self._step
        step[X, OUT_VX] = step[Y, OUT_VY] = step[PV, VV] = dt
        step[PP, PV], step[PP, VV] = 2.0 * dt, dt * dt
        step[PP, ONE], step[PV, ONE], step[VV, ONE] = q * dt * dt / 4.0, q * dt / 2.0, q
        f[: ONE + 1] = np.dot(step, f[: ONE + 1])

    def _correct(
        self, f: NDArray[np.float64], matched: NDArray[np.bool_], rows: NDArray[np.int64],
        cols: NDArray[np.int64], circles: NDArray[np.float64], t: float,
        clipped: NDArray[np.bool_] | None, sigma: NDArray[np.float64],
    ) -> None:  # fmt: skip
        # In place, on every track at once (no gather and scatter of the matched ones): each
        # track takes its detection's values (an unmatched one detection 0's, finite and
        # unused), and the update is written where it applies.
        detection = np.zeros(f.shape[1], dtype=np.intp)
        detection[rows] = cols
        z = circles[:, :3].take(detection, axis=0).T  # (3, K): x, y, r per track
        s = sigma.take(detection)
        s2 = s * s
        whole = f[WHOLE] > 0.0
        kalman = matched & whole
        cut = None
        if clipped is not None:
            cut = clipped.take(detection)
            cut &= matched
            kalman &= ~cut
        n_kalman = np.count_nonzero(kalman)
        if n_kalman:
            self._kalman(f, kalman, z, s2)
        if n_kalman < len(rows):  # clipped views or first whole views among the matches
            never = matched & ~whole
            n_never = int(np.count_nonzero(never))
            if n_never:  # (a clipped view of a track seen whole does nothing)
                self._never_whole(f, never, n_never, cut, z, s, s2, t)
        seen_now = self._seen_now
        seen_now[0, 0] = t  # last seen now, no misses
        np.copyto(f[LAST_SEEN : MISSES + 1], seen_now, where=matched)

    def _never_whole(
        self, f: NDArray[np.float64], never: NDArray[np.bool_], n_never: int,
        cut: NDArray[np.bool_] | None, z: NDArray[np.float64], s: NDArray[np.float64],
        s2: NDArray[np.float64], t: float,
    ) -> None:  # fmt: skip
        # Matched tracks never seen whole (`n_never` of them), in place.
        first = never
        if cut is not None:
            # A clipped arc fits off-centre and its bias drifts as the view changes: it places
            # a track never seen whole (the least clipped view, ageing at the coast speed),
            # but gives no velocity.
            clipped = never & cut
            n_clipped = np.count_nonzero(clipped)
            if n_clipped:
                aged = f[CLIPPED_SIGMA] + self.config.clipped_ageing_mps * (t - f[LAST_SEEN])
                place = clipped & (s <= aged)
                np.copyto(f[X : RADIUS + 1], z, where=place)
                np.copyto(f[CLIPPED_SIGMA], s, where=place)
            if n_clipped == n_never:
                return
            first = never & ~cut
        if np.count_nonzero(first):
            # First whole view: restart position and radius, keep the velocity.
            np.copyto(f[X : RADIUS + 1], z, where=first)
            np.copyto(f[PP], s2, where=first)  # the position restarts; its velocity σ stays
            np.copyto(f[PV], 0.0, where=first)
            np.copyto(f[RADIUS_WEIGHT], 1.0 / s2, where=first)
            np.copyto(f[WHOLE], 1.0, where=first)
            hits = f[HITS]
            hits += first

    @staticmethod
    def _kalman(
        f: NDArray[np.float64], kalman: NDArray[np.bool_], z: NDArray[np.float64],
        s2: NDArray[np.float64],
    ) -> None:  # fmt: skip
        # Later whole views (the `kalman` tracks), in place: a Kalman update of the position
        # (H picks x, y). Per axis: S = P_pp + σ², gain = [P_pp, P_pv] / S; the same for x and
        # y. Elsewhere σ² = ∞: a zero gain, which leaves state and covariance as they are.
        # (`a = f[i]; a += b`: `f[i] += b` would also write the view back onto itself.)
        hits, position, velocity, cov = f[HITS], f[X : Y + 1], f[VX : VY + 1], f[PP : VV + 1]
        hits += kalman
        total = f[PP] + np.where(kalman, s2, np.inf)
        gain = f.take(_GAIN_ROWS, axis=0)  # P_pp, P_pp, P_pv
        gain /= total  # gain_p, gain_p, gain_v
        innovation = z[: Y + 1] - position
        velocity += gain[2] * innovation
        innovation *= gain[0]
        position += innovation
        # [P_pp, P_pv, P_vv] −= [gain_p·P_pp, gain_p·P_pv, gain_v·P_pv], all from prior values.
        gain *= f.take(_COV_ROWS, axis=0)
        cov -= gain
        weight = 1.0 / s2
        np.add(f[RADIUS_WEIGHT], weight, out=total)
        np.divide(f[RADIUS] * f[RADIUS_WEIGHT] + z[RADIUS] * weight, total, out=f[RADIUS],
                  where=kalman)  # fmt: skip
        np.copyto(f[RADIUS_WEIGHT], total, where=kalman)

    def _add(
        self, f: NDArray[np.float64], circles: NDArray[np.float64], t: float,
        clipped: NDArray[np.bool_] | None, sigma: NDArray[np.float64],
    ) -> NDArray[np.float64]:  # fmt: skip
        k, n = f.shape[1], len(circles)
        out = np.empty((_COLUMNS, k + n))
        out[:, :k] = f
        new = out[:, k:]
        new[:] = self._new_row[:, None]
        new[X : RADIUS + 1] = circles[:, :3].T
        new[PP] = sigma * sigma
        new[LAST_SEEN] = t
        new[RADIUS_WEIGHT] = sigma**-2.0
        if clipped is not None:
            new[RADIUS_WEIGHT, clipped] = 0.0
            new[WHOLE, clipped] = 0.0
        self.id = np.concatenate([self.id, np.arange(self._next_id, self._next_id + n)])
        self._next_id += n
        return out

    def tracked(self) -> NDArray[np.float64]:
        """Every remembered obstacle `(K, 5)`: x, y, r, vx, vy (map frame); slow ones at v = 0."""
        return self._fields[: OUT_VY + 1].T.copy()

    def ids(self) -> NDArray[np.int64]:
        """Track ids, in the order of `tracked()`."""
        return self.id.copy()


__all__ = [
    "Track",
    "Tracker",
    "TrackerConfig",
    "Visibility",
    "associate",
    "gate_pairs",
    "sweep_window",
]
