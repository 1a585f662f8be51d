# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 01 · Perception: a real Kinect frame and a real LiDAR scan
#
# `perception.detect` turns a depth image or a point cloud into what the planner needs:
# points in `base_link` → a robot-centred 2.5D height grid (mean height per cell, as in the
# paper, plus count, min and max) → a RANSAC ground plane → obstacle cells → clusters → fitted
# circles, plus a label for every input point (1 ground, 2 obstacle, 0 other).
# Both inputs below are real recordings from `../shared/data`.

# %%
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

import perception
from octonav.config import load_sensor
from perception import detect
from perception.io import read_depth_image, read_intrinsics, read_kitti_bin

DATA = Path(perception.__file__).resolve().parents[2] / "shared" / "data"
print(DATA)


def show(result, title, extent_m):  # type: ignore[no-untyped-def]
    """The height grid (mean height per cell) with the fitted circles on top."""
    grid = result.grid
    fig, ax = plt.subplots(figsize=(7, 6))
    xs = grid.x_min + grid.resolution * np.arange(grid.mean.shape[0] + 1)
    ys = grid.y_min + grid.resolution * np.arange(grid.mean.shape[1] + 1)
    mesh = ax.pcolormesh(xs, ys, grid.mean.T, cmap="terrain", shading="flat")
    fig.colorbar(mesh, label="mean height in the cell (m, base_link)")
    for x, y, r in result.circles[:, :3]:
        ax.add_patch(Circle((x, y), r, fill=False, color="red", lw=1.5))
    ax.set_xlim(*extent_m[0])
    ax.set_ylim(*extent_m[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, forward)")
    ax.set_ylabel("y (m, left)")
    ax.set_title(title)
    plt.show()


# %% [markdown]
# ## A Kinect v1 depth frame (TUM RGB-D, via Open3D's test data)
# A 16-bit PNG in units of 1/5000 m. The camera's pose is not recorded upstream; the floor
# plane says it was about 1.75 m up and pitched 27° down, so the Kinect preset is mounted so.

# %%
folder = DATA / "tum_rgbd_open3d"
depth = read_depth_image(folder / "TUM_depth.png", depth_scale=5000)
intrinsics = read_intrinsics(folder / "camera_primesense.json")
config = load_sensor("kinect-v1").with_updates(mount={"xyz": [0, 0, 1.75], "rpy_deg": [0, 27, 0]})
kinect = detect(depth, config, intrinsics=intrinsics)
print(
    kinect.status, f"ground tilt {kinect.ground.tilt_deg:.2f} deg", f"{len(kinect.circles)} circles"
)
print({k: round(v, 2) for k, v in kinect.timing_ms.items()}, "ms")

fig, axes = plt.subplots(1, 2, figsize=(11, 4))
axes[0].imshow(depth, cmap="viridis")
axes[0].set_title("depth (m)")
axes[1].imshow(
    kinect.labels.reshape(depth.shape), cmap="brg", vmin=0, vmax=2, interpolation="nearest"
)
axes[1].set_title("labels: 0 other, 1 ground, 2 obstacle")
plt.show()
show(kinect, "Kinect frame: height grid and obstacle circles", ((0.5, 4.5), (-2.0, 2.0)))

# %% [markdown]
# ## A Velodyne HDL-64E scan (SemanticKITTI sequence 00, labelled)
# The `kitti-hdl64` preset puts `base_link` on the ground below the sensor. The per-point
# labels are scored against SemanticKITTI's under the Patchwork++ protocol.

# %%
from perception.evaluation import ground_score, read_semantic_labels  # noqa: E402

folder = DATA / "semantickitti_seq00"
scan = read_kitti_bin(folder / "velodyne/000000.bin")
lidar = detect(scan, load_sensor("kitti-hdl64"))
semantic = read_semantic_labels(folder / "labels/000000.label", count=len(scan))
score = ground_score(lidar.labels == 1, semantic, scan[:, 2], protocol="patchwork++")
print(f"{len(scan)} points, {len(lidar.circles)} circles, total {lidar.timing_ms['total']:.1f} ms")
print(f"ground: precision {score.precision:.3f}, recall {score.recall:.3f}, F1 {score.f1:.3f}")
assert score.f1 >= 0.95

fig, ax = plt.subplots(figsize=(7, 7))
colours = np.array(["lightgrey", "tab:green", "tab:red"])
ax.scatter(scan[::3, 0], scan[::3, 1], s=0.2, c=colours[lidar.labels[::3]])
ax.set_xlim(-30, 30)
ax.set_ylim(-30, 30)
ax.set_aspect("equal")
ax.set_title("labels (green ground, red obstacle)")
plt.show()
show(lidar, "SemanticKITTI scan: height grid and circles", ((-20, 20), (-20, 20)))
