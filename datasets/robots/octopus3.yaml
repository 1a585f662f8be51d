# Octopus-III (paper: Obstacle avoidance and motion planning scheme for a hexapod robot Octopus-III).
# 240 kg, about 1 m high, feet spanning 1.3 m x 0.9 m. Units: metres, seconds, degrees.
name: octopus3

# Direction planner, paper section 3. Values from the paper's experiment 1 and from what its
# Table 2 reveals (../shared/PAPER-FACTS.md, docs/PLANNER-NOTES.md).
planner:
  # Two envelope circles on the body's fore-aft axis (base_link: x forward, y left):
  # centres at +-0.325 m (a quarter of the 1.3 m foot span), radius 0.45 m (half of 0.9 m).
  robot_circles:
    - {x: 0.325, y: 0.0, r: 0.45}
    - {x: -0.325, y: 0.0, r: 0.45}
  # |w(theta)|: metres covered in one plan cycle, by paper direction (0 = right, 90 = forward,
  # 180 = left), linearly interpolated; backward directions mirror the forward ones.
  # Fits Table 2 to 0.6 mm: 0.75 - 0.005 * |theta - 90|.
  walking_capability:
    - [0.0, 0.30]
    - [90.0, 0.75]
    - [180.0, 0.30]
  d_min: 0.05            # eq. (4): minimum acceptable distance to an obstacle
  d_max: 0.20            # eq. (5): beyond this the penalty is zero
  n_t: 15                # look-ahead time-steps per plan cycle
  cycle_s: 2.5           # one plan cycle (0.75 m forward at the design speed 0.3 m/s)
  candidates_deg: [0, 15, 30, 45, 60, 75, 90, 105, 120, 135, 150, 165, 180]   # + u_T
  include_target_direction: true
  penalty: graded        # graded (reproduces Table 2) | printed (eq. 5 as printed)
  direction_term: dot    # dot: 1/(1 + u_i.u_T) (reproduces Table 2) | printed: 1/(1 + u_i.u_T |w_i|)
  target_tolerance_m: 0.10
  navigator:
    enabled: true        # false = the paper's optimiser alone
    stuck_cycles: 2      # cycles without progress before the route hands out sub-goals
    progress_m: 0.10     # progress that counts
    circling_cycles: 12  # cycles without progress before giving up with `circling`
    route_resolution_m: 0.05
    route_margin_m: 0.10 # clearance kept by the route beyond d_min
    lookahead_m: 1.5     # how far along the route the sub-goal is placed
    route_candidates_deg: 15   # candidate spacing over the full circle when routing
