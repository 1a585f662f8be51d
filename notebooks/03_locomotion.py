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
# # 03 · Locomotion: one plan cycle by tripod gait steps
#
# The direction chosen by the planner is walked by the tripod gait (§4): the groups
# {FRF, MLF, RRF} and {FLF, MRF, RLF} take turns supporting (WS-I, WS-II) while the other
# swings on a semi-ellipse. The body planner (eqs. 7–12) keeps the centre of gravity at least
# δ_S inside the support triangle; the leg IK (eqs. 19–25) gives the 18 prismatic lengths.
# The mechanism's dimensions are estimates (see `docs/LOCOMOTION.md`).

# %%
import matplotlib.pyplot as plt
import numpy as np

from locomotion import (
    LEG_NAMES,
    RobotModel,
    derive_capability,
    forward_kinematics,
    initial_state,
    inverse_kinematics,
    paper_capability,
    walk_cycle,
)
from locomotion.stability import stability_margin, support_polygon
from octonav.config import load_robot

model = RobotModel.from_config(load_robot().locomotion)
delta_s = model.stability_margin_m
direction = np.radians(30.0)  # base_link: 30 deg left of forward
motion = walk_cycle(model, initial_state(model), direction, 0.6)
print(f"{motion.gait_steps} gait steps in {motion.times[-1]:.2f} s")
print(f"body moved {motion.body_xy[-1].round(3)} m")
print(f"smallest stability margin: {motion.min_stability_margin_m:.3f} m (delta_S = {delta_s} m)")

# %% [markdown]
# ## Support triangles and the centre of gravity
# For each stage, the supporting feet's triangle (shaded) and the CoG path (black). The margin
# is the CoG's distance inside the triangle; it never drops below δ_S.

# %%
cog = motion.body_xy + model.cog_xy
changes = np.flatnonzero(np.any(np.diff(motion.support, axis=0), axis=1)) + 1
stages = np.split(np.arange(len(motion.times)), changes)
fig, ax = plt.subplots(figsize=(7, 6))
stages = [idx for idx in stages if motion.support[idx[0]].sum() == 3]  # the tripod stages
margins = []
for k, idx in enumerate(stages):
    support = motion.support[idx[0]]
    poly = support_polygon(motion.feet[idx[len(idx) // 2], support, :2])
    margins.append(stability_margin(poly, cog[idx]).min())
    ax.fill(
        *poly.T,
        alpha=0.15,
        label=f"stage {k + 1}: support {', '.join(np.array(LEG_NAMES)[support])}",
    )
    swing = ~support
    for leg in np.flatnonzero(swing):
        ax.plot(motion.feet[idx, leg, 0], motion.feet[idx, leg, 1], lw=0.8, color="tab:grey")
ax.plot(*cog.T, "k-", lw=2, label="CoG projection")
ax.set_aspect("equal")
ax.set_xlabel("x (m, forward at the cycle start)")
ax.set_ylabel("y (m)")
ax.legend(fontsize=7, loc="upper left")
plt.show()
print("margin per stage (m):", np.round(margins, 3))
assert min(margins) >= delta_s - 1e-9

# %% [markdown]
# ## Swing feet: semi-ellipses in the ground frame

# %%
fig, ax = plt.subplots(figsize=(7, 3))
for leg, name in enumerate(LEG_NAMES):
    ax.plot(motion.times, motion.feet[:, leg, 2], label=name)
ax.set_xlabel("time (s)")
ax.set_ylabel("foot height (m)")
ax.legend(ncol=6, fontsize=7)
plt.show()

# %% [markdown]
# ## The 18 control inputs, and the IK checked by forward kinematics

# %%
fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
for leg, (name, ax) in enumerate(zip(LEG_NAMES, axes.T.ravel(), strict=True)):
    for j in range(3):
        ax.plot(motion.times, 1e3 * motion.joints[:, 3 * leg + j], label=f"p{j + 1}")
    ax.set_title(name, fontsize=9)
    ax.set_ylabel("mm")
axes[0, 0].legend(fontsize=7)
plt.show()

lengths = motion.joints.reshape(-1, 6, 3)
feet_leg = forward_kinematics(model, lengths[::50])
ik_again = motion.joints.reshape(-1, 6, 3)[::50]
round_trip = np.abs(inverse_kinematics(model, feet_leg) - ik_again).max()
print(f"lengths -> FK -> IK round trip: {round_trip:.2e} m")
assert round_trip < 1e-6

# %% [markdown]
# ## Walking capability: the model against the paper's Table 2 fit

# %%
deg, metres = derive_capability(model, plan_cycle_s=load_robot().planner.cycle_s)
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(deg, metres, "o-", label="derived from the model")
ax.plot(deg, paper_capability(deg), "--", label="paper (Table 2 fit)")
ax.set_xlabel("direction (deg, paper: 0 right, 90 forward)")
ax.set_ylabel("m per plan cycle")
ax.legend()
plt.show()
