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
# # 04 · Recordings: a bag through `octonav plan`, then `octonav eval detections`
#
# `datasets/samples/` holds small recordings made by `octonav simulate` (see its README): the
# paper's experiment 1 walked with a simulated Kinect and VLP-16, recorded as a ROS1 bag with
# standard messages (depth Image + CameraInfo, PointCloud2, VelodyneScan, /tf, /tf_static),
# and the world's truth beside it. We plan over it as over any robot's bag, then score the
# detections against the truth.

# %%
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.image as mpimg
import matplotlib.pyplot as plt

import octonav

REPO = Path(octonav.__file__).resolve().parents[1]
SAMPLE = REPO / "datasets" / "samples" / "experiment1-kinect.bag"
TRUTH = SAMPLE.with_name("experiment1-kinect.truth.json")
OCTONAV = str(Path(sys.executable).with_name("octonav"))
work = Path(tempfile.mkdtemp(prefix="octonav-nb04-"))


def octonav(*args: str) -> str:
    """Run the octonav CLI; fail loudly if it fails."""
    done = subprocess.run([OCTONAV, *args], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(done.stdout + done.stderr)
    return done.stdout


# %% [markdown]
# ## Plan over the bag
# The planner is given the target in the `odom` frame the bag's `/tf` is recorded in. Each
# results folder holds `obstacles.jsonl`, `plan.jsonl`, `joints.csv`, figures, timing, the
# config used and an annotated bag (MarkerArray obstacles + a nav_msgs/Path) for Foxglove/RViz.

# %%
print(
    octonav(
        "plan", str(SAMPLE), "--target", "0", "8", "--frame", "odom", "--out", str(work / "plans")
    )
)
results = (work / "plans" / "latest").resolve()
print(sorted(p.name for p in results.iterdir()))
plans = [json.loads(line) for line in (results / "plan.jsonl").read_text().splitlines()]
print(f"{len(plans)} plan cycles; first: {json.dumps(plans[0])[:300]} ...")

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 6))
for ax, name in zip(axes, ["path.png", "height_grid.png"], strict=True):
    ax.imshow(mpimg.imread(results / name))
    ax.set_axis_off()
    ax.set_title(name)
plt.show()

# %% [markdown]
# ## Score the detections against the truth
# `eval detections` matches detected circles to the true obstacles frame by frame (Hungarian
# assignment on centre distance, 0.5 m gate): precision, recall, F1 and the centre and radius
# errors. Obstacles outside the Kinect's narrow view count as missed in that frame.

# %%
report = work / "eval.json"
print(
    octonav(
        "eval",
        "detections",
        str(results / "obstacles.jsonl"),
        "--truth",
        str(TRUTH),
        "--json",
        str(report),
    )
)
figures = json.loads(report.read_text())
print({k: figures[k] for k in ("precision", "recall", "f1")})
print("centre error (m):", figures["centre_error_m"])
assert figures["precision"] > 0.9

# %%
by_range = figures["by_range"]
fig, ax = plt.subplots(figsize=(6, 3))
labels = [f"{lo:g}–{hi:g}" for lo, hi in (b["range_m"] for b in by_range)]
ax.bar(labels, [b.get("recall") or 0.0 for b in by_range])
ax.set_xlabel("range from the sensor (m)")
ax.set_ylabel("recall")
plt.show()
