"""Ground: vectorised RANSAC plane over the grid's lowest points, optional terrain following."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.config import GroundConfig
from perception.filters import box_sum, minimum_filter
from perception.results import GroundPlane, HeightGrid


def _plane_from_triples(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, ...]:
    # Unit normals (flipped to point up) and offsets of the planes through H point triples,
    # each point given as (3, H) rows x, y, z: every step below runs on contiguous rows.
    ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    vx, vy, vz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    nx = uy * vz - uz * vy  # u × v by components: np.cross costs more on small batches
    ny = uz * vx - ux * vz
    nz = ux * vy - uy * vx
    length = np.sqrt(nx * nx + ny * ny + nz * nz)
    valid = length > 1e-9
    scale = np.where(nz < 0, -1.0, 1.0) / np.where(valid, length, 1.0)
    nx *= scale
    ny *= scale
    nz *= scale
    offset = -(nx * a[0] + ny * a[1] + nz * a[2])
    return np.stack([nx, ny, nz], axis=1), offset, valid


@dataclass(frozen=True)
class _Limits:
    """A plane's normal within `tilt_deg` of +z and its z at the origin within `height_m`."""

    tilt_deg: float
    height_m: float | None
    expected_m: float | None

    def accept(self, normal: np.ndarray, offset: np.ndarray) -> np.ndarray:
        ok = normal[:, 2] >= np.cos(np.radians(self.tilt_deg))
        if self.expected_m is not None and self.height_m is not None:
            z0 = -offset / np.maximum(normal[:, 2], 1e-9)
            ok &= np.abs(z0 - self.expected_m) <= self.height_m
        return ok


def search_limits(config: GroundConfig) -> _Limits:
    """Where planes are looked for: wide, so that a floor a wrong mount tilts is still seen."""
    tolerance = config.height_tolerance_m
    if tolerance is not None and config.max_height_m is not None:
        tolerance = max(tolerance, config.max_height_m)
    tilt = max(config.search_tilt_deg, config.max_tilt_deg)
    return _Limits(tilt, tolerance, config.expected_height_m)


def ground_limits(config: GroundConfig) -> _Limits:
    """Where the ground must be: within a few degrees and centimetres of the mount's floor."""
    return _Limits(config.max_tilt_deg, config.max_height_m, config.expected_height_m)


def hypotheses_needed(inlier_share: float, confidence: float, cap: int) -> int:
    """Triples to draw so that one is all-inlier with probability `confidence` (capped).

    The standard RANSAC count log(1 − p) / log(1 − w³) for an inlier share w.
    """
    if inlier_share <= 0.0:
        return cap
    if inlier_share >= 1.0:
        return 1
    miss = np.log1p(-(inlier_share**3))
    return int(min(cap, np.ceil(np.log1p(-confidence) / miss))) if miss < 0 else cap


PRESCORE_POINTS = 256  # every hypothesis is first scored on this many sample points
PRESCORE_KEEP = 8  # the best of each batch are then scored on the whole sample


def _ransac(
    sample: np.ndarray, rng: np.random.Generator, limits: _Limits, config: GroundConfig,
    cap: int,
) -> tuple[np.ndarray, float, int] | None:  # fmt: skip
    # The best-supported plane within `limits`: batches of hypotheses (each drawn and scored
    # at once) until the count for the best support so far is reached, or the cap. Each batch
    # is pre-scored on a random subset and only its best few on the whole sample (preemptive
    # scoring: a plane with the most support on all points ranks near the top on a subset).
    threshold = config.distance_threshold_m
    subset = sample[rng.permutation(len(sample))[:PRESCORE_POINTS]]
    rows = np.ascontiguousarray(sample.T)  # (3, S): triples gathered as contiguous rows
    best: tuple[np.ndarray, float] | None = None
    best_score, drawn, needed = 0, 0, min(config.hypotheses, cap)
    while drawn < needed:
        # Batches double (64, 64, 128, …) so a plane found early stops the search early.
        batch = min(needed - drawn, max(config.hypotheses, drawn), cap - drawn)
        picks = rng.integers(0, len(sample), size=(batch, 3))
        normal, offset, valid = _plane_from_triples(
            rows[:, picks[:, 0]], rows[:, picks[:, 1]], rows[:, picks[:, 2]]
        )
        drawn += batch
        valid &= limits.accept(normal, offset)
        if valid.any():
            normal, offset = normal[valid], offset[valid]
            if len(normal) > PRESCORE_KEEP and len(subset) < len(sample):
                pre = (np.abs(subset @ normal.T + offset) < threshold).sum(axis=0)
                keep = np.argpartition(-pre, PRESCORE_KEEP)[:PRESCORE_KEEP]
                normal, offset = normal[keep], offset[keep]
            residual = np.abs(sample @ normal.T + offset)  # (S, H) point-to-plane distances (m)
            score = (residual < threshold).sum(axis=0)
            k = int(np.argmax(score))
            if score[k] > best_score:
                best_score, best = int(score[k]), (normal[k], float(offset[k]))
        needed = hypotheses_needed(best_score / len(sample), config.confidence, cap)
    if best is None:
        return None
    return best[0], best[1], drawn


def _refined(
    candidates: np.ndarray, plane: tuple[np.ndarray, float], limits: _Limits, config: GroundConfig
) -> tuple[np.ndarray, float, np.ndarray]:
    # Least squares on the inliers, while the refined plane stays within the limits; the
    # plane and its inlier mask over `candidates`.
    n_best, d_best = plane
    inliers = np.abs(candidates @ n_best + d_best) < config.distance_threshold_m
    for _ in range(config.refine_iterations):
        if inliers.sum() < 3:
            break
        n_new, d_new = _least_squares_plane(candidates[inliers])
        if not limits.accept(n_new[None], np.array([d_new]))[0]:
            break
        n_best, d_best = n_new, d_new
        inliers = np.abs(candidates @ n_best + d_best) < config.distance_threshold_m
    return n_best, d_best, inliers


@dataclass(frozen=True)
class GroundSearch:
    """The ground (or None), the dominant plane rejected as implausible, and why."""

    plane: GroundPlane | None
    rejected: GroundPlane | None = None
    message: str = ""
    hypotheses: int = 0  # planes drawn in all


def _least_squares_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    # Total least squares: the normal is the smallest principal axis of the centred inliers
    # (the 3×3 scatter's eigenvector: the same axis as an SVD of the points, in less time).
    centre = points.mean(axis=0)
    centred = points - centre
    _, vectors = np.linalg.eigh(centred.T @ centred)
    normal = vectors[:, 0] if vectors[2, 0] >= 0 else -vectors[:, 0]
    return normal, float(-normal @ centre)


def _best_plane(
    candidates: np.ndarray,
    sample: np.ndarray,
    rng: np.random.Generator,
    limits: _Limits,
    config: GroundConfig,
    total: int,
    cap: int,
) -> tuple[GroundPlane | None, np.ndarray, int]:
    # RANSAC + least squares within `limits`; the plane (if its inlier share of `total` cells
    # is enough), its inlier mask over `candidates`, and the hypotheses drawn (≤ cap).
    # Fewer candidates than the least inlier share of all cells: no plane here could pass.
    enough = len(sample) >= 3 and len(candidates) >= config.min_inlier_fraction * total
    found = _ransac(sample, rng, limits, config, cap) if enough else None
    if found is None:
        return None, np.zeros(len(candidates), dtype=bool), 0
    normal, offset, inliers = _refined(candidates, (found[0], found[1]), limits, config)
    fraction = float(inliers.sum()) / total
    if fraction < config.min_inlier_fraction or inliers.sum() < 3:
        return None, inliers, found[2]
    return GroundPlane(normal=normal, offset=offset, inlier_fraction=fraction), inliers, found[2]


def _within_reach(points: np.ndarray, limits: _Limits, threshold: float) -> np.ndarray:
    """Points that can be inliers of some plane within `limits` (a necessary condition).

    Such a plane's z at (x, y) lies within height_m + tan(tilt)·r of the expected height, and
    an inlier within threshold / cos(tilt) of the plane's z.
    """
    if limits.expected_m is None or limits.height_m is None:
        return np.ones(len(points), dtype=bool)
    tilt = np.radians(limits.tilt_deg)
    reach = np.hypot(points[:, 0], points[:, 1]) * np.tan(tilt)
    allowance = limits.height_m + reach + threshold / np.cos(tilt)
    return np.abs(points[:, 2] - limits.expected_m) <= allowance


def _sample(candidates: np.ndarray, rng: np.random.Generator, size: int) -> np.ndarray:
    if len(candidates) <= size:
        return candidates
    return candidates[rng.choice(len(candidates), size, replace=False)]


def describe_limits(config: GroundConfig) -> str:
    """'5° and 0.15 m' (the ground's limits, as a message says them)."""
    height = "any height" if config.max_height_m is None else f"{config.max_height_m:g} m"
    return f"{config.max_tilt_deg:g}° and {height}"


def search_ground(candidates: np.ndarray, config: GroundConfig) -> GroundSearch:
    """The ground plane through `(K, 3)` candidate points (m), or why there is none.

    1. RANSAC (adaptive hypothesis count, then least squares) finds the best-supported plane
       within the search limits (`search_tilt_deg`, `height_tolerance_m`): a wall is never
       a candidate, a floor tilted by a wrong mount is.
    2. Within the ground limits (`max_tilt_deg`, `max_height_m` of the mount's floor) it is
       the ground. Otherwise a plane within the ground limits among the cells it does not
       explain is (a level floor beside a larger ramp); failing that there is no ground, and
       the message names the tilt and height of the plane seen.
    """
    candidates = np.asarray(candidates, dtype=np.float64)
    if len(candidates) < 3:
        return GroundSearch(None, message="fewer than 3 grid cells to fit a plane to")
    rng = np.random.default_rng(config.seed)
    total = len(candidates)
    sample = _sample(candidates, rng, config.sample_points)
    limits = ground_limits(config)
    plane, inliers, drawn = _best_plane(
        candidates, sample, rng, search_limits(config), config, total, config.max_hypotheses
    )
    if plane is None:
        tilt = max(config.search_tilt_deg, config.max_tilt_deg)
        tol = config.height_tolerance_m
        where = f"{tilt:g}°" + ("" if tol is None else f" and {tol:g} m")
        return GroundSearch(
            None,
            message=f"no plane within {where} of the mount's floor (ground must be within "
            f"{describe_limits(config)}); if the floor is in view, the mount is off: "
            "measure it with `octonav calibrate`",
            hypotheses=drawn,
        )
    if limits.accept(plane.normal[None], np.array([plane.offset]))[0]:
        return GroundSearch(plane, hypotheses=drawn)
    rest = candidates[~inliers]
    budget = max(config.hypotheses, config.max_hypotheses - drawn)  # the cap, shared
    level, more = None, 0
    # Skipped when too few cells could be inliers of any plane within the ground limits to
    # reach the least inlier share (exact: such a plane would be rejected; a tilted mount
    # over clutter otherwise draws ~1000 hopeless triples every frame).
    if _within_reach(rest, limits, config.distance_threshold_m).sum() >= (
        config.min_inlier_fraction * total
    ):
        level, _, more = _best_plane(rest, _sample(rest, rng, config.sample_points), rng,
                                     limits, config, total, budget)  # fmt: skip
    if level is not None:
        return GroundSearch(level, rejected=plane, hypotheses=drawn + more)
    dz = plane.height_m - (config.expected_height_m or 0.0)
    side = "below" if dz < 0 else "above"
    return GroundSearch(
        None,
        rejected=plane,
        message=f"the largest plane is tilted {plane.tilt_deg:.1f}° and {abs(dz):.2f} m {side} "
        f"the mount's floor at the robot's feet (the ground must be within "
        f"{describe_limits(config)}): not the ground; if it is the floor, the mount is off: "
        "measure it with `octonav calibrate`",
        hypotheses=drawn + more,
    )


def fit_ground_plane(candidates: np.ndarray, config: GroundConfig) -> GroundPlane | None:
    """RANSAC ground plane through `(K, 3)` candidate points (m); None when there is none.

    See `search_ground` (which also says why there is none).
    """
    return search_ground(candidates, config).plane


def grid_candidates(grid: HeightGrid) -> np.ndarray:
    """`(K, 3)` cell centre x, y and lowest z of every non-empty cell (the lower envelope)."""
    xs, ys = grid.cell_centres()
    filled = grid.count > 0
    return np.column_stack([xs[filled], ys[filled], grid.min[filled]])


def plane_height(plane: GroundPlane, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """z (m) of the plane above the points (x, y)."""
    a, b, c = plane.normal
    return -(plane.offset + a * x + b * y) / c


def ground_height_map(grid: HeightGrid, plane: GroundPlane, config: GroundConfig) -> np.ndarray:
    """Ground z (m) per cell: the plane, or with `local_window_m > 0` a terrain-following surface.

    Terrain following averages the lowest points of ground-like cells over a window, twice,
    keeping cells whose lowest point lies within the slope allowance of the current estimate;
    cells without ground-like neighbours keep the plane.
    """
    xs, ys = grid.cell_centres()
    base = plane_height(plane, xs, ys).astype(np.float32)
    if config.local_window_m <= 0:
        return base
    size = max(3, int(round(config.local_window_m / grid.resolution)) | 1)
    slope = np.tan(np.radians(config.max_slope_deg)) * config.local_window_m / 2
    band = config.distance_threshold_m + slope
    # Only flat cells inform the surface: a wall's lowest visible point may float above ground.
    flat_m = 2 * config.distance_threshold_m + grid.resolution * np.tan(
        np.radians(config.max_slope_deg)
    )
    filled = (grid.count > 0) & ((grid.max - grid.min) < flat_m)
    lowest = np.where(grid.count > 0, grid.min, 0.0).astype(np.float32)
    # Nor do cells standing above their neighbourhood's lowest point (a wall's far slice).
    floor = minimum_filter(np.where(grid.count > 0, grid.min, np.inf).astype(np.float32), size)
    filled &= lowest - floor < band
    estimate = base
    for scale in (3.0, 1.0)[-config.terrain_passes :]:  # a wide first pass, then the band
        ground_like = filled & (np.abs(lowest - estimate) < band * scale)
        weight = box_sum(ground_like, size)  # cells in the window (exact integers)
        total = box_sum(np.where(ground_like, lowest - base, 0.0), size)
        with np.errstate(invalid="ignore", divide="ignore"):
            local = base + total / weight
        estimate = np.where(weight > 0, local, base).astype(np.float32)
    if config.follow_cell_minimum:
        # A cell whose lowest point sits on the smoothed surface is ground at that height:
        # kerbs and sidewalk edges stay sharp instead of being averaged away.
        own = filled & (np.abs(lowest - estimate) < config.distance_threshold_m)
        estimate = np.where(own, lowest, estimate).astype(np.float32)
    return estimate
