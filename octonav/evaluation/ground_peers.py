"""Ground segmenters to compare with: octonav's perception, Patchwork++ and Open3D's RANSAC."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
from numpy.typing import NDArray

Segmenter = Callable[[NDArray[np.float32]], NDArray[np.bool_]]
PEERS = ("patchworkpp", "open3d")


class PeerMissing(RuntimeError):
    """A peer's package is not installed."""


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence C++ prints to fd 1 (pypatchworkpp prints), keeping machine-readable stdout clean."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def octonav_segmenter(config: str = "kitti-hdl64") -> Segmenter:
    """perception.detect's ground labels (1 = ground) per input point."""
    from octonav.config import load_sensor
    from perception import LABEL_GROUND, detect

    cfg = load_sensor(config)
    return lambda points: detect(points, cfg).labels == LABEL_GROUND


def patchworkpp_segmenter(*, sensor_height_m: float = 1.73) -> Segmenter:
    """pypatchworkpp with KITTI parameters (its defaults) and intensity_thr set (uninitialised)."""
    try:
        import pypatchworkpp
    except ImportError:
        raise PeerMissing(
            "--peer patchworkpp needs pypatchworkpp: pip install 'octonav[bench]'"
        ) from None
    params = pypatchworkpp.Parameters()
    params.sensor_height = sensor_height_m
    params.intensity_thr = 0.2  # RNR only; left uninitialised by the binding
    params.verbose = False
    with _quiet_stdout():
        engine = pypatchworkpp.patchworkpp(params)

    def run(points: NDArray[np.float32]) -> NDArray[np.bool_]:
        with _quiet_stdout():
            engine.estimateGround(points[:, :4].astype(np.float64))
        mask = np.zeros(len(points), dtype=bool)
        mask[np.asarray(engine.getGroundIndices(), dtype=np.int64)] = True
        return mask

    return run


def open3d_segmenter(*, distance_m: float = 0.2, iterations: int = 200, seed: int = 0) -> Segmenter:
    """Open3D's `segment_plane` RANSAC: the single plane's inliers are ground."""
    try:
        import open3d as o3d
    except ImportError:
        raise PeerMissing("--peer open3d needs open3d (open3d-cpu)") from None
    o3d.utility.random.seed(seed)

    def run(points: NDArray[np.float32]) -> NDArray[np.bool_]:
        cloud = o3d.geometry.PointCloud(
            o3d.utility.Vector3dVector(points[:, :3].astype(np.float64))
        )
        _, inliers = cloud.segment_plane(
            distance_threshold=distance_m, ransac_n=3, num_iterations=iterations
        )
        mask = np.zeros(len(points), dtype=bool)
        mask[np.asarray(inliers, dtype=np.int64)] = True
        return mask

    return run


def make_segmenter(name: str, *, config: str = "kitti-hdl64") -> Segmenter:
    """A segmenter by name: octonav, patchworkpp or open3d."""
    if name == "octonav":
        return octonav_segmenter(config)
    if name == "patchworkpp":
        return patchworkpp_segmenter()
    if name == "open3d":
        return open3d_segmenter()
    raise ValueError(f"unknown peer '{name}' (choose from {', '.join(PEERS)})")


def timed(segmenter: Segmenter, points: NDArray[np.float32]) -> tuple[NDArray[np.bool_], float]:
    """The segmenter's ground mask and its wall time (ms)."""
    tic = time.perf_counter()
    mask = segmenter(points)
    return mask, (time.perf_counter() - tic) * 1e3
