"""Ground-truth circles: simulation truth.json, KITTI label_2 boxes, SemanticKITTI poles."""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from perception.evaluation import GROUND_CLASSES

POLE_CLASSES = (80, 71)  # SemanticKITTI pole, trunk
SEMANTIC_UNLABELLED = (0, 1)  # unlabelled, outlier
KITTI_IGNORED = ("DontCare",)


class TruthError(ValueError):
    """A ground-truth file that cannot be read, naming the file and what is wrong."""


@dataclass(frozen=True)
class FrameTruth:
    """True circles `(T, 3)` x, y, r of one frame in base_link, and the region they cover."""

    name: str
    circles: NDArray[np.float64]
    kinds: tuple[str, ...] = ()
    fov_deg: tuple[float, float] | None = (
        None  # labelled azimuths (deg, x forward, CCW), if not 360°
    )
    max_range_m: float | None = None  # labelled out to this range (m), if limited
    # Labelled points (x, y, where the truth has them): ground, the true objects' own points,
    # and every non-ground point (what a circle's bulge is measured from).
    ground_xy: NDArray[np.float32] | None = None
    object_xy: NDArray[np.float32] | None = None
    obstacle_xy: NDArray[np.float32] | None = None

    def covers(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Which `(N, 2+)` positions lie where the truth is labelled (detections elsewhere are
        neither true nor false)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, xy.shape[-1] if len(xy) else 2)
        keep = np.ones(len(xy), dtype=bool)
        if self.fov_deg is not None:
            azimuth = np.degrees(np.arctan2(xy[:, 1], xy[:, 0]))
            keep &= (azimuth >= self.fov_deg[0]) & (azimuth <= self.fov_deg[1])
        if self.max_range_m is not None:
            keep &= np.hypot(xy[:, 0], xy[:, 1]) <= self.max_range_m
        return keep


# --- simulation ------------------------------------------------------------------------------


def _circles_of(items: list[dict[str, Any]], where: str) -> NDArray[np.float64]:
    try:
        out = np.array([[o["x"], o["y"], o["r"]] for o in items], dtype=np.float64).reshape(-1, 3)
    except (KeyError, TypeError, ValueError) as exc:
        raise TruthError(f"{where}: every obstacle needs numbers x, y, r ({exc})") from None
    if not np.isfinite(out).all():
        raise TruthError(f"{where}: obstacle x, y, r must be finite numbers")
    return out


def _pose_of(pose: Any) -> tuple[float, float, float]:
    """A robot pose `{x, y, yaw}` (yaw in radians) or `[x, y, yaw]`."""
    if isinstance(pose, dict):
        x, y, yaw = float(pose["x"]), float(pose["y"]), float(pose["yaw"])
    else:
        x, y, yaw = (float(v) for v in pose[:3])
    if not all(np.isfinite([x, y, yaw])):
        raise ValueError("x, y, yaw must be finite numbers")
    return x, y, yaw


def _to_base_link(circles: NDArray[np.float64], pose: Any) -> NDArray[np.float64]:
    """Map-frame circles seen from a robot at pose (x, y, yaw rad) → base_link circles."""
    x, y, yaw = _pose_of(pose)
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = circles[:, 0] - x, circles[:, 1] - y
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, circles[:, 2]])


def read_sim_truth(path: Path) -> list[FrameTruth]:
    """`truth.json` of a simulated recording → one FrameTruth per frame, in base_link.

    `octonav simulate` writes `{"frame": "map", "frames": [{"stamp", "pose": {x, y, yaw},
    "circles": [{x, y, r}, ...]}]}`: map-frame circles, turned into base_link with each frame's
    robot pose. Also accepted: per-frame base_link `"obstacles"` (no `"frame": "map"`), or
    map-frame `"obstacles"` at the top level with per-frame poses (or none: one static frame).
    """
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise TruthError(f"{path}: {exc}") from None
    if not isinstance(data, dict):
        raise TruthError(f"{path}: a truth file is a JSON object, not a {type(data).__name__}")
    world = _circles_of(data.get("obstacles", []), f"{path}: obstacles")
    in_map = data.get("frame") == "map"
    frames = data.get("frames")
    if frames is None:
        return [FrameTruth("0", world)]
    if not isinstance(frames, list) or not all(isinstance(f, dict) for f in frames):
        raise TruthError(f"{path}: frames must be a list of objects")
    out = []
    for k, frame in enumerate(frames):
        if in_map and "pose" not in frame:
            raise TruthError(
                f"{path}: frames[{k}] has no pose: its map-frame obstacles cannot be put in "
                "the robot's frame"
            )
        name = str(frame.get("name", frame.get("stamp", k)))
        items = frame.get("circles", frame.get("obstacles"))
        try:
            if items is not None:
                circles = _circles_of(items, f"{path}: frames[{k}]")
                if in_map and "pose" in frame:
                    circles = _to_base_link(circles, frame["pose"])
            elif "pose" in frame:
                circles = _to_base_link(world, frame["pose"])
            else:
                circles = world
        except (KeyError, TypeError, ValueError) as exc:
            raise TruthError(f"{path}: frames[{k}].pose: {exc}") from None
        out.append(FrameTruth(name, circles))
    return out


# --- KITTI object ----------------------------------------------------------------------------


def read_kitti_calib(path: Path) -> dict[str, NDArray[np.float64]]:
    """`calib/*.txt` → 4×4 `R0_rect`, `Tr_velo_to_cam` and 3×4 `P2`."""
    values: dict[str, NDArray[np.float64]] = {}
    for line in Path(path).read_text().splitlines():
        if ":" in line:
            key, rest = line.split(":", 1)
            values[key.strip()] = np.array(rest.split(), dtype=np.float64)
    try:
        r0 = np.eye(4)
        r0[:3, :3] = values["R0_rect"].reshape(3, 3)
        tr = np.eye(4)
        tr[:3, :4] = values["Tr_velo_to_cam"].reshape(3, 4)
        p2 = values["P2"].reshape(3, 4)
    except KeyError as exc:
        raise TruthError(f"{path}: missing calibration key {exc}") from None
    return {"R0_rect": r0, "Tr_velo_to_cam": tr, "P2": p2}


def _png_width(path: Path) -> int | None:
    """Width (px) from a PNG's IHDR chunk, or None if there is no such image."""
    try:
        head = Path(path).read_bytes()[:24]
    except OSError:
        return None
    return struct.unpack(">I", head[16:20])[0] if head[:8] == b"\x89PNG\r\n\x1a\n" else None


def kitti_fov_deg(calib: dict[str, NDArray[np.float64]], width_px: int) -> tuple[float, float]:
    """Azimuth range (deg, LiDAR frame) seen by image_2: where label_2 objects can exist."""
    p2 = calib["P2"]
    fx, cx = p2[0, 0], p2[0, 2]
    half_right = np.degrees(np.arctan2(width_px - cx, fx))  # toward −y in the LiDAR frame
    half_left = np.degrees(np.arctan2(cx, fx))
    return (-float(half_right), float(half_left))


def read_kitti_labels(
    label_path: Path, calib_path: Path, *, classes: tuple[str, ...] | None = None
) -> FrameTruth:
    """KITTI `label_2` boxes → circles in the LiDAR frame: box centre, r = ½·√(l² + w²)."""
    calib = read_kitti_calib(calib_path)
    velo_from_rect = np.linalg.inv(calib["R0_rect"] @ calib["Tr_velo_to_cam"])
    rows, kinds = [], []
    for n, line in enumerate(Path(label_path).read_text().splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) < 15:
            raise TruthError(f"{label_path}:{n}: expected 15 fields, got {len(fields)}")
        kind = fields[0]
        if kind in KITTI_IGNORED or (classes is not None and kind not in classes):
            continue
        h, w, length, x, y, z = (float(v) for v in fields[8:14])
        # location is the box's bottom centre in the rectified camera frame (y down).
        centre = velo_from_rect @ np.array([x, y - h / 2.0, z, 1.0])
        rows.append([centre[0], centre[1], 0.5 * float(np.hypot(length, w))])
        kinds.append(kind)
    image = Path(label_path).parent.parent / "image_2" / (Path(label_path).stem + ".png")
    width = _png_width(image) or 1242  # KITTI's usual image width (px) when the image is absent
    return FrameTruth(
        Path(label_path).stem,
        np.array(rows, dtype=np.float64).reshape(-1, 3),
        tuple(kinds),
        fov_deg=kitti_fov_deg(calib, width),
    )


def read_kitti_object_dir(
    root: Path, *, classes: tuple[str, ...] | None = None
) -> list[FrameTruth]:
    """Every `label_2/*.txt` of a KITTI object folder with its `calib/*.txt`."""
    labels = sorted((Path(root) / "label_2").glob("*.txt"))
    if not labels:
        raise TruthError(f"{root}: no label_2/*.txt")
    return [read_kitti_labels(p, Path(root) / "calib" / p.name, classes=classes) for p in labels]


# --- SemanticKITTI poles ---------------------------------------------------------------------


def fit_circle(xy: NDArray[np.float64]) -> tuple[float, float, float]:
    """Algebraic (Kåsa) circle through 2D points; falls back to the enclosing centroid circle
    when the fit is degenerate (collinear or a radius larger than the points' spread allows)."""
    x, y = xy[:, 0], xy[:, 1]
    mx, my = float(x.mean()), float(y.mean())
    spread = float(np.hypot(x - mx, y - my).max())
    fallback = (mx, my, max(spread, 0.05))
    if len(xy) < 3:
        return fallback
    u, v = x - mx, y - my
    a = np.column_stack([u, v, np.ones_like(u)])
    b = u * u + v * v
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    cu, cv = sol[0] / 2.0, sol[1] / 2.0
    r = float(np.sqrt(max(sol[2] + cu * cu + cv * cv, 0.0)))
    # A pole seen from one side: the fitted centre lies behind the arc, within one radius of it.
    if not np.isfinite(r) or r > 2.0 * spread + 0.05 or r > 1.0:
        return fallback
    return (mx + float(cu), my + float(cv), max(r, 0.05))


def pole_instances(
    points: NDArray[np.float32],
    labels: NDArray[np.uint32],
    *,
    classes: tuple[int, ...] = POLE_CLASSES,
    link_m: float = 0.3,
    min_points: int = 5,
) -> list[NDArray[np.int64]]:
    """Point indices of each pole-like instance: the given classes, split where the labels'
    instance id is set, else by xy proximity (single linkage within `link_m`)."""
    semantic = labels & 0xFFFF
    instance = labels >> 16
    out: list[NDArray[np.int64]] = []
    for cls in classes:
        idx = np.flatnonzero(semantic == cls)
        for inst in np.unique(instance[idx]):
            group = idx[instance[idx] == inst]
            if inst != 0:
                parts = [group]
            else:
                pairs = cKDTree(points[group, :2]).query_pairs(link_m, output_type="ndarray")
                graph = coo_matrix(
                    (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(group),) * 2
                )
                _, comp = connected_components(graph, directed=False)
                parts = [group[comp == c] for c in np.unique(comp)]
            out.extend(p for p in parts if len(p) >= min_points)
    return out


def semantickitti_pole_truth(
    points: NDArray[np.float32],
    labels: NDArray[np.uint32],
    *,
    name: str = "",
    classes: tuple[int, ...] = POLE_CLASSES,
    max_range_m: float | None = None,
) -> FrameTruth:
    """Circles fitted to each pole/trunk instance's points (sensor frame x, y), with the
    labelled points: ground classes, the poles' own points, and every other labelled point."""
    instances = pole_instances(points, labels, classes=classes)
    circles = [fit_circle(points[i, :2].astype(np.float64)) for i in instances]
    arr = np.array(circles, dtype=np.float64).reshape(-1, 3)
    semantic = labels & 0xFFFF
    reach = np.ones(len(points), dtype=bool)
    if max_range_m is not None:
        keep = np.hypot(arr[:, 0], arr[:, 1]) <= max_range_m
        arr = arr[keep]
        instances = [i for i, k in zip(instances, keep, strict=True) if k]
        reach = np.hypot(points[:, 0], points[:, 1]) <= max_range_m
    ground = np.isin(semantic, GROUND_CLASSES) & reach
    other = ~ground & ~np.isin(semantic, SEMANTIC_UNLABELLED) & reach
    objects = np.concatenate([np.zeros(0, np.int64), *instances])
    xy = points[:, :2].astype(np.float32)
    return FrameTruth(
        name, arr, ("pole",) * len(arr), max_range_m=max_range_m,
        ground_xy=xy[ground], object_xy=xy[objects], obstacle_xy=xy[other],
    )  # fmt: skip


def read_semantickitti_poles(
    labels_dir: Path, *, scans_dir: Path | None = None, max_range_m: float | None = None
) -> list[FrameTruth]:
    """Every `labels/*.label` with its scan `velodyne/<stem>.bin` beside it."""
    labels_dir = Path(labels_dir)
    files = [labels_dir] if labels_dir.is_file() else sorted(labels_dir.glob("*.label"))
    if not files:
        raise TruthError(f"{labels_dir}: no *.label files")
    scans = Path(scans_dir) if scans_dir else files[0].parent.parent / "velodyne"
    out = []
    for f in files:
        scan = scans / (f.stem + ".bin")
        if not scan.is_file():
            raise TruthError(f"{f}: its scan {scan} is missing (give --scans)")
        points = np.fromfile(scan, dtype="<f4").reshape(-1, 4)
        labels = np.fromfile(f, dtype="<u4")
        if len(labels) != len(points):
            raise TruthError(f"{f}: {len(labels)} labels for {len(points)} points in {scan}")
        out.append(semantickitti_pole_truth(points, labels, name=f.stem, max_range_m=max_range_m))
    return out


def load_truth(
    path: Path, *, max_range_m: float | None = None, classes: tuple[str, ...] | None = None
) -> list[FrameTruth]:
    """Guess the truth format: truth.json, a KITTI object folder (label_2 + calib), or
    SemanticKITTI labels (a `.label` file or a folder of them, or a sequence folder)."""
    path = Path(path)
    if path.suffix == ".json":
        frames = read_sim_truth(path)
    elif (path / "label_2").is_dir():
        frames = read_kitti_object_dir(path, classes=classes)
    elif path.suffix == ".label" or any(path.glob("*.label")):
        frames = read_semantickitti_poles(path, max_range_m=max_range_m)
    elif (path / "labels").is_dir():
        frames = read_semantickitti_poles(path / "labels", max_range_m=max_range_m)
    else:
        raise TruthError(
            f"{path}: not a truth.json, a KITTI object folder (label_2/, calib/) "
            "or SemanticKITTI labels (*.label)"
        )
    if max_range_m is None:
        return frames
    from dataclasses import replace

    return [
        replace(f, circles=f.circles[np.hypot(f.circles[:, 0], f.circles[:, 1]) <= max_range_m],
                max_range_m=max_range_m)
        for f in frames
    ]  # fmt: skip
