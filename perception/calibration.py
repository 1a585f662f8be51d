"""Mount calibration: the level floor seen in the sensor frame gives height, roll and pitch."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.config import BODY_FROM_OPTICAL, MountConfig
from perception.errors import PerceptionError
from perception.ground import hypotheses_needed

# A floor "dominates" a frame when it holds this share of its valid points and 1.5 times the
# support of any other plane in the search cone (a large table or a second level would otherwise
# give a height that is right for neither).
MIN_INLIER_SHARE = 0.25
DOMINANCE = 1.5
# Frames agree when their floors differ by at most twice the accuracy asked of the calibration
# (0.5°, 2 cm): more means the sensor moved on the robot, or the floor is not one level plane.
AGREE_DEG = 1.0
AGREE_M = 0.03
SEARCH_DEG = 45.0  # the floor's normal within this of the base mount's "up" (walls: never)
SAMPLE = 4096  # points scored per hypothesis
MAX_POINTS = 200_000  # per frame, for the least-squares refinement


class CalibrationError(PerceptionError):
    """Frames from which no mount can be measured; the message says why."""


@dataclass(frozen=True)
class FloorFit:
    """The floor `normal · p + distance = 0` in the sensor frame (normal towards the sensor)."""

    normal: np.ndarray
    distance_m: float  # sensor origin above the floor
    rms_m: float  # residual of the floor's inliers
    inlier_share: float  # of the frame's valid points
    inliers: np.ndarray  # (K, 3) the floor points (at most MAX_POINTS)
    runner_up_share: float = 0.0  # the next plane in the cone, for the dominance test


@dataclass(frozen=True)
class MountFit:
    """The measured mount and how well the floor supports it."""

    mount: MountConfig
    height_m: float
    roll_deg: float
    pitch_deg: float
    rms_m: float
    inlier_share: float  # mean over the frames
    frames: int
    spread_deg: float  # largest angle between two frames' floors
    spread_m: float  # largest difference of their heights


def _planes(points: np.ndarray, picks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a, b, c = points[picks[:, 0]], points[picks[:, 1]], points[picks[:, 2]]
    normal = np.cross(b - a, c - a)
    length = np.linalg.norm(normal, axis=1)
    valid = length > 1e-9
    normal = normal / np.where(valid, length, 1.0)[:, None]
    return normal, -np.einsum("ij,ij->i", normal, a), valid


def _ransac(
    points: np.ndarray, up: np.ndarray, band_m: float, rng: np.random.Generator
) -> tuple[np.ndarray, float] | None:
    # The plane with the most points within `band_m`, normal within SEARCH_DEG of `up`, below
    # the sensor; adaptive hypothesis count (99.9 % confidence, capped).
    sample = points if len(points) <= SAMPLE else points[rng.choice(len(points), SAMPLE, False)]
    if len(sample) < 3:
        return None
    cos_cone = np.cos(np.radians(SEARCH_DEG))
    best: tuple[np.ndarray, float] | None = None
    best_score, drawn, needed, cap = 0, 0, 64, 4096
    while drawn < needed:
        batch = min(needed - drawn, max(64, drawn))
        normal, offset, valid = _planes(sample, rng.integers(0, len(sample), (batch, 3)))
        drawn += batch
        flip = np.where(normal @ up < 0, -1.0, 1.0)
        normal, offset = normal * flip[:, None], offset * flip
        valid &= (normal @ up >= cos_cone) & (offset > 0)  # the sensor above the plane
        if valid.any():
            score = (np.abs(sample @ normal[valid].T + offset[valid]) < band_m).sum(axis=0)
            k = int(np.argmax(score))
            if score[k] > best_score:
                best_score, best = int(score[k]), (normal[valid][k], float(offset[valid][k]))
        needed = hypotheses_needed(best_score / len(sample), 0.999, cap)
    return best


def _least_squares(
    points: np.ndarray, plane: tuple[np.ndarray, float], band_m: float
) -> tuple[np.ndarray, float, np.ndarray]:
    # Total least squares on the band's points, a few times: the band follows the plane and
    # narrows to 3σ of the residual, so kerbs and obstacle feet inside the wide RANSAC band
    # do not tilt the floor.
    normal, offset = plane
    band = band_m
    inliers = np.abs(points @ normal + offset) < band
    for _ in range(4):
        if inliers.sum() < 3:
            break
        chosen = points[inliers]
        centre = chosen.mean(axis=0)
        _, _, vt = np.linalg.svd(chosen - centre, full_matrices=False)
        normal = vt[2] if vt[2] @ plane[0] >= 0 else -vt[2]
        offset = float(-normal @ centre)
        residual = np.abs(points @ normal + offset)
        band = float(np.clip(3.0 * np.sqrt(np.mean(residual[inliers] ** 2)), 0.005, band_m))
        inliers = residual < band
    return normal, offset, inliers


def fit_floor(
    points: np.ndarray, up: np.ndarray, *, band_m: float, seed: int = 0
) -> FloorFit | None:
    """The dominant plane below the sensor in `(N, 3)` sensor-frame points (m), or None.

    `up` is the base mount's guess of the floor normal in the sensor frame: planes within
    SEARCH_DEG of it are candidates (so a wall never is). RANSAC, then least squares.
    """
    points = np.asarray(points, dtype=np.float64)[:, :3]
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) < 3:
        return None
    rng = np.random.default_rng(seed)
    if len(points) > MAX_POINTS:
        points = points[rng.choice(len(points), MAX_POINTS, replace=False)]
    up = np.asarray(up, dtype=np.float64) / np.linalg.norm(up)
    found = _ransac(points, up, band_m, rng)
    if found is None:
        return None
    normal, offset, inliers = _least_squares(points, found, band_m)
    if offset <= 0 or inliers.sum() < 3:
        return None
    residual = points[inliers] @ normal + offset
    distance = np.abs(points @ normal + offset)
    on_floor = distance < band_m  # the RANSAC band: shares compare
    rest = points[distance >= 3.0 * band_m]  # the rival: not the floor's own noise tails
    second = _ransac(rest, up, band_m, rng) if len(rest) >= 3 else None
    runner_up = 0.0
    if second is not None:
        runner_up = float((np.abs(rest @ second[0] + second[1]) < band_m).sum() / len(points))
    return FloorFit(
        normal=normal,
        distance_m=float(offset),
        rms_m=float(np.sqrt(np.mean(residual**2))),
        inlier_share=float(on_floor.mean()),
        inliers=points[inliers],
        runner_up_share=runner_up,
    )


def mount_from_floor(
    normal: np.ndarray, distance_m: float, base: MountConfig, *, expected_height_m: float = 0.0
) -> MountConfig:
    """`base` with z, roll and pitch set so that the floor is base_link's z = expected height.

    The floor fixes the sensor's height and the direction of "up" only: x, y and yaw stay.
    With R = Rz(yaw)·Ry(pitch)·Rx(roll)·B (B = body ← optical, or I), R·n = +z needs
    B·n = (−sin p, sin r cos p, cos r cos p).
    """
    m = (BODY_FROM_OPTICAL if base.optical_frame else np.eye(3)) @ np.asarray(normal, float)
    m /= np.linalg.norm(m)
    pitch = float(np.degrees(np.arcsin(np.clip(-m[0], -1.0, 1.0))))
    roll = float(np.degrees(np.arctan2(m[1], m[2])))
    x, y, _ = base.xyz
    return base.model_copy(
        update={
            "xyz": (float(x), float(y), float(distance_m + expected_height_m)),
            "rpy_deg": (roll, pitch, float(base.rpy_deg[2])),
        }
    )


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(float(a @ b)), -1.0, 1.0))))


def calibrate_mount(
    frames: list[np.ndarray],
    base: MountConfig,
    *,
    band_m: float,
    expected_height_m: float = 0.0,
    min_inlier_share: float = MIN_INLIER_SHARE,
) -> MountFit:
    """The mount measured from the level floor in each `(N, 3)` sensor-frame cloud.

    Raises CalibrationError when a frame holds no dominant floor (under `min_inlier_share`
    of its points, or a second plane more than 1/DOMINANCE as large) or when the frames'
    floors disagree.
    """
    if not frames:
        raise CalibrationError("no frame to calibrate on")
    up = base.matrix()[:3, :3].T @ np.array([0.0, 0.0, 1.0])  # base_link +z in the sensor frame
    fits: list[FloorFit] = []
    for index, points in enumerate(frames):
        fit = fit_floor(points, up, band_m=band_m, seed=index)
        if fit is None:
            raise CalibrationError(
                f"frame {index}: no plane below the sensor within {SEARCH_DEG:g}° of the base "
                "mount's up: point the sensor at a level floor (or start from a base whose "
                "mount is roughly right)"
            )
        if fit.inlier_share < min_inlier_share:
            raise CalibrationError(
                f"frame {index}: no floor dominates: the largest plane holds "
                f"{fit.inlier_share:.0%} of the points (at least {min_inlier_share:.0%} needed); "
                "calibrate where the sensor sees mostly level floor"
            )
        if fit.runner_up_share * DOMINANCE > fit.inlier_share:
            raise CalibrationError(
                f"frame {index}: no floor dominates: two planes hold {fit.inlier_share:.0%} and "
                f"{fit.runner_up_share:.0%} of the points (a table, a step?); calibrate where "
                "one level floor fills the view"
            )
        fits.append(fit)
    spread_deg = max(_angle_deg(a.normal, b.normal) for a in fits for b in fits)
    heights = [f.distance_m for f in fits]
    spread_m = float(max(heights) - min(heights))
    if spread_deg > AGREE_DEG or spread_m > AGREE_M:
        raise CalibrationError(
            f"the frames disagree: their floors differ by up to {spread_deg:.2f}° and "
            f"{spread_m:.3f} m (at most {AGREE_DEG:g}° and {AGREE_M:g} m): the sensor moved on "
            "the robot, or the floor is not one level plane"
        )
    # One least-squares plane through every frame's floor points (the same plane in the
    # sensor frame while the robot stands or walks on a level floor).
    stacked = np.vstack([f.inliers for f in fits])
    centre = stacked.mean(axis=0)
    _, _, vt = np.linalg.svd(stacked - centre, full_matrices=False)
    normal = vt[2] if vt[2] @ fits[0].normal >= 0 else -vt[2]
    distance = float(-normal @ centre)
    rms = float(np.sqrt(np.mean((stacked @ normal + distance) ** 2)))
    mount = mount_from_floor(normal, distance, base, expected_height_m=expected_height_m)
    return MountFit(
        mount=mount,
        height_m=float(mount.xyz[2]),
        roll_deg=float(mount.rpy_deg[0]),
        pitch_deg=float(mount.rpy_deg[1]),
        rms_m=rms,
        inlier_share=float(np.mean([f.inlier_share for f in fits])),
        frames=len(fits),
        spread_deg=spread_deg,
        spread_m=spread_m,
    )
