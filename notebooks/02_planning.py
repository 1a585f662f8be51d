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
# # 02 · Planning: the paper's experiment 1, cycle by cycle
#
# The direction optimiser of §3 scores every candidate walking direction by eq. (6): a
# direction term (eq. 3) plus a penalty (eq. 5) summed over the n_T = 15 look-ahead time-steps,
# both robot circles and every obstacle. The lowest score is walked for one plan cycle.
# Here we walk the paper's experiment 1 (Table 1's obstacles) and compare with Table 2.

# %%
import matplotlib.pyplot as plt
import numpy as np

from octonav.config import load_robot
from octonav.runs.closed_loop import run_closed_loop
from octonav.sim.scenario import load_scenario
from planning import penalty

robot = load_robot()
scenario = load_scenario("experiment1")
cfg = robot.planner
print(f"d_min={cfg.d_min} m, d_max={cfg.d_max} m, n_T={cfg.n_t}, penalty={cfg.penalty}")

# %% [markdown]
# ## The penalty: printed vs graded
# As printed, eq. (5) is ≥ 0.99999 everywhere inside (d_min, d_max) — a step. The graded
# reading (linear from 1 at d_min to 0 at d_max) is the curve of the paper's Fig. 8 and
# reproduces Table 2 (see `docs/PLANNER-NOTES.md`).

# %%
d = np.linspace(0.0, 0.3, 301)
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(d, penalty(d, cfg.d_min, cfg.d_max, "printed"), label="eq. (5) as printed")
ax.plot(d, penalty(d, cfg.d_min, cfg.d_max, "graded"), label="graded reading (default)")
ax.axvline(cfg.d_min, color="grey", ls=":")
ax.axvline(cfg.d_max, color="grey", ls=":")
ax.set_xlabel("distance d_pq (m)")
ax.set_ylabel("penalty c_pq")
ax.legend()
plt.show()

# %% [markdown]
# ## The walk

# %%
result = run_closed_loop(scenario, robot)
table2 = np.array(scenario.reference_path)
errors = np.hypot(*(result.path[1:] - table2).T)
print(f"status: {result.status}, cycles: {len(result.plans)}")
print(
    f"vs Table 2: RMS {1e3 * np.sqrt(np.mean(errors**2)):.1f} mm, max {1e3 * errors.max():.1f} mm"
)
print(f"minimum clearance: {result.min_clearance_m:.3f} m (d_min = {cfg.d_min} m)")
assert result.reached and errors.max() < 0.01

# %% [markdown]
# ## Candidate scores per cycle
# Each row is a plan cycle, each column a candidate direction (paper convention: 0° right,
# 90° forward, 180° left); the last column is u_T, the direction to the target. The chosen
# candidate is marked. Grey cells break d_min over the look-ahead (eq. 4 as a hard constraint).

# %%
scores = np.array([p.decision.scores for p in result.plans])
feasible = np.array([p.decision.feasible for p in result.plans])
labels = [f"{c:.0f}" for c in result.plans[0].decision.candidates_deg[:-1]] + ["u_T"]
fig, ax = plt.subplots(figsize=(9, 5))
im = ax.imshow(
    np.where(feasible, scores, np.nan),
    aspect="auto",
    cmap="viridis_r",
    vmax=np.nanpercentile(scores, 90),
)
for row, plan in enumerate(result.plans):
    ax.plot(plan.decision.index, row, "r*", ms=10)
ax.set_xticks(range(len(labels)), labels)
ax.set_yticks(range(len(result.plans)), [str(p.cycle) for p in result.plans])
ax.set_xlabel("candidate direction (deg, paper convention)")
ax.set_ylabel("plan cycle")
fig.colorbar(im, label="F(u_i), eq. (6)")
plt.show()

for plan in result.plans:
    heading, length = plan.decision.paper_deg, plan.distance_m
    print(f"cycle {plan.cycle:2d}: walks {heading:6.2f} deg for {length:.3f} m")

# %% [markdown]
# ## The path against Table 2

# %%
fig, ax = plt.subplots(figsize=(5, 8))
for x, y, r in scenario.circles_at(0.0)[:, :3]:
    ax.add_patch(plt.Circle((x, y), r, color="tab:red", alpha=0.4))
ax.plot(*result.path.T, "k.-", label="octonav")
ax.plot(*table2.T, "gx", ms=8, label="paper, Table 2")
ax.set_aspect("equal")
ax.legend()
ax.set_xlabel("x (m)")
ax.set_ylabel("y (m)")
plt.show()
