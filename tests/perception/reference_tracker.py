"""The per-track loop tracker that `perception.tracking` replaced, kept as a test oracle."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from perception.errors import PerceptionError
from perception.matching import match_centres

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


@dataclass
class Track:
    """One obstacle: id, state [x, y, vx, vy] (map frame) with covariance, radius and history."""

    id: int
    state: NDArray[np.float64]
    covariance: NDArray[np.float64]
    radius: float
    t: float  # s, time of the state
    hits: int = 1
    misses: int = 0
    last_seen: float = 0.0
    radius_weight: float = 0.0  # Σ 1/σ² of the whole views averaged into `radius`
    whole: bool = False  # has had a measurement of the whole obstacle (not clipped by the view)
    clipped_sigma: float = np.inf  # σ (m) of the clipped view that places a never-whole track

    def speed(self) -> float:
        """Filtered speed (m/s)."""
        return float(np.hypot(self.state[2], self.state[3]))

    def moving(self, config: TrackerConfig) -> bool:
        """Faster than `min_speed_mps` and than `speed_sigmas` × the velocity's σ."""
        sigma = float(np.sqrt(max(0.0, (self.covariance[2, 2] + self.covariance[3, 3]) / 2.0)))
        return self.speed() >= max(config.min_speed_mps, config.speed_sigmas * sigma)


def _transition(dt: float, accel_sigma: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    g = np.array([[dt * dt / 2.0, 0.0], [0.0, dt * dt / 2.0], [dt, 0.0], [0.0, dt]])
    return f, accel_sigma**2 * (g @ g.T)


def _associate(
    predicted: NDArray[np.float64], detected: NDArray[np.float64], gate: float
) -> list[tuple[int, int]]:
    # Each track and detection used once; none beyond the gate (the shared matcher).
    return [(int(i), int(j)) for i, j in match_centres(predicted, detected, gate).pairs]


class Tracker:
    """Associates map-frame circles across frames; remembers obstacles out of the sensor's view."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.tracks: list[Track] = []
        self._next_id = 0
        self._t: float | None = None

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
        for track in self.tracks:
            self._predict(track, t)
        predicted = np.array([tr.state[:2] for tr in self.tracks]).reshape(-1, 2)
        pairs = _associate(predicted, circles[:, :2], cfg.gate_m)
        matched_tracks = {i for i, _ in pairs}
        matched_detections = {j for _, j in pairs}
        clipped = np.zeros(len(circles), dtype=bool) if partial is None else np.asarray(partial)
        if clipped.shape != (len(circles),):
            raise PerceptionError(
                f"tracker: partial mask {clipped.shape} for {len(circles)} circles"
            )
        sig = np.full(len(circles), cfg.measurement_sigma_m) if sigma is None else np.asarray(sigma)
        if sig.shape != (len(circles),) or not (sig > 0.0).all():
            raise PerceptionError(f"tracker: sigma must be (M,) > 0, got {sig.shape}")
        for i, j in pairs:
            self._correct(self.tracks[i], circles[j, :3], t, partial=bool(clipped[j]), sigma=sig[j])
        unmatched = [i for i in range(len(self.tracks)) if i not in matched_tracks]
        in_view = np.zeros(len(self.tracks), dtype=bool)
        if unmatched and visible is not None:
            in_view[unmatched] = visible(self._circles([self.tracks[i] for i in unmatched]))
        keep: list[Track] = []
        for i, track in enumerate(self.tracks):
            if i in matched_tracks:
                keep.append(track)
                continue
            if in_view[i]:
                track.misses += 1
            moving = track.moving(cfg)
            if track.misses <= cfg.max_misses and not (
                moving and t - track.last_seen > cfg.max_coast_s
            ):
                keep.append(track)
        for j in range(len(circles)):
            if j not in matched_detections:
                keep.append(self._new_track(circles[j, :3], t, bool(clipped[j]), sig[j]))
        self.tracks = keep
        return self.tracked()

    def _predict(self, track: Track, t: float) -> None:
        dt = t - track.t
        if dt <= 0.0:
            return
        f, q = _transition(dt, self.config.accel_sigma_mps2)
        moving = track.moving(self.config)
        position = track.state[:2].copy()
        track.state = f @ track.state
        if not moving:
            track.state[:2] = position  # a static obstacle does not creep with the velocity noise
        track.covariance = f @ track.covariance @ f.T + q
        track.t = t

    def _correct(
        self, track: Track, circle: NDArray[np.float64], t: float, *, partial: bool, sigma: float
    ) -> None:
        track.misses = 0
        if partial:  # a clipped arc fits off-centre and its bias drifts as the view changes:
            # It places a track never seen whole (the least clipped view, ageing at the coast
            # speed), but gives no velocity.
            aged = track.clipped_sigma + self.config.clipped_ageing_mps * (t - track.last_seen)
            if not track.whole and sigma <= aged:
                track.state[:2] = circle[:2]
                track.radius = float(circle[2])
                track.clipped_sigma = sigma
            track.last_seen = t
            return
        if not track.whole:  # first whole view: restart position and radius, keep the velocity
            track.whole = True
            track.hits += 1
            track.state[:2] = circle[:2]
            track.covariance[:2, :] = 0.0
            track.covariance[:, :2] = 0.0
            track.covariance[:2, :2] = np.eye(2) * sigma**2
            track.radius, track.radius_weight = float(circle[2]), sigma**-2
            return
        track.hits += 1
        h = np.zeros((2, 4))
        h[0, 0] = h[1, 1] = 1.0
        s = h @ track.covariance @ h.T + np.eye(2) * sigma**2
        gain = track.covariance @ h.T @ np.linalg.inv(s)
        track.state = track.state + gain @ (circle[:2] - h @ track.state)
        track.covariance = (np.eye(4) - gain @ h) @ track.covariance
        weight = sigma**-2
        track.radius = (track.radius * track.radius_weight + circle[2] * weight) / (
            track.radius_weight + weight
        )
        track.radius_weight += weight

    def _initial_covariance(self, sigma: float) -> NDArray[np.float64]:
        return np.diag([sigma**2] * 2 + [self.config.initial_speed_sigma_mps**2] * 2)

    def _new_track(
        self, circle: NDArray[np.float64], t: float, partial: bool, sigma: float
    ) -> Track:
        state = np.array([circle[0], circle[1], 0.0, 0.0])
        weight = 0.0 if partial else sigma**-2
        track = Track(
            self._next_id,
            state,
            self._initial_covariance(sigma),
            float(circle[2]),
            t,
            last_seen=t,
            radius_weight=weight,
            whole=not partial,
        )
        self._next_id += 1
        return track

    def _circles(self, tracks: list[Track]) -> NDArray[np.float64]:
        return np.array([[*tr.state[:2], tr.radius] for tr in tracks]).reshape(-1, 3)

    def tracked(self) -> NDArray[np.float64]:
        """Every remembered obstacle `(K, 5)`: x, y, r, vx, vy (map frame); slow ones at v = 0."""
        if not self.tracks:
            return np.zeros((0, 5))
        out = np.array([[*tr.state[:2], tr.radius, *tr.state[2:]] for tr in self.tracks])
        static = np.array([not tr.moving(self.config) for tr in self.tracks])
        out[static, 3:] = 0.0
        return out

    def ids(self) -> NDArray[np.int64]:
        """Track ids, in the order of `tracked()`."""
        return np.array([tr.id for tr in self.tracks], dtype=np.int64)


__all__ = ["Track", "Tracker", "TrackerConfig", "Visibility"]
