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
  cycle_s: 3.75          # THE plan-cycle duration (s): 3 tripod stages of T_S = 1.25 s (experiment 4: ~0.2 m/s)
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
    route_resolution_m: 0.10 # the fine grid (a coarse 0.2 m one is searched first)
    route_margin_m: 0.10 # clearance kept by the route beyond d_min
    lookahead_m: 1.5     # how far along the route the sub-goal is placed
    route_candidates_deg: 15   # candidate spacing over the full circle when routing
    mover_stand_cycles: 2      # after a walk it must be able to stand this long clear of every mover

# Locomotion, paper sections 2 and 4 (issue 4, docs/LOCOMOTION.md).
# ESTIMATES: the paper gives only the robot's size (240 kg, about 1 m high, feet spanning
# 1.3 m x 0.9 m) and the leg's structure (U1P1 + U2P2S2 + U3P3S3), not its dimensions. Every
# length below is an estimate chosen to be consistent with that size; none is from the paper.
# Frames: base_link (x forward, y left, z up) at the body centre in the plane of the U1 joints;
# leg frame L at each U1: x down, z outward along yaw_deg, y = z cross x; foot frame F of eq. (19).
locomotion:
  mass_kg: 240.0
  hip_height_m: 0.75         # U1 centres above the ground while walking (robot ~1 m high)
  cog_xy_m: [0.0, 0.0]       # CoG projection in base_link
  # Elongated hexagonal body (1.13 m x 0.56 m between U1 centres); each leg points outward
  # along yaw_deg, and its neutral foothold sits neutral_radius_m out from U1, which puts the
  # feet at (+-0.65, +-0.40) and (0, +-0.45): a 1.3 m x 0.9 m span.
  legs:
    FRF: {hip_xy: [0.565, -0.253], yaw_deg: -60.0}
    FLF: {hip_xy: [0.565, 0.253], yaw_deg: 60.0}
    MRF: {hip_xy: [0.0, -0.280], yaw_deg: -90.0}
    MLF: {hip_xy: [0.0, 0.280], yaw_deg: 90.0}
    RRF: {hip_xy: [-0.565, -0.253], yaw_deg: -120.0}
    RLF: {hip_xy: [-0.565, 0.253], yaw_deg: 120.0}
  mechanism:                 # identical parallel legs
    u2_l: [0.0, 0.12, -0.10] # U2, U3 on the body (leg frame L), m
    u3_l: [0.0, -0.12, -0.10]
    s2_f: [-0.30, 0.06, 0.0] # S2, S3 on the leg link (foot frame F), m
    s3_f: [-0.30, -0.06, 0.0]
    p1: {min: 0.60, max: 0.86}   # prismatic strokes, m
    p2: {min: 0.30, max: 0.62}
    p3: {min: 0.30, max: 0.62}
    max_speed_m_s: 0.60      # ball-screw actuator speed limit
  workspace:                 # horizontal annulus around each U1, eqs. (10)-(12)
    omega_min_m: 0.06
    omega_max_m: 0.26
    neutral_radius_m: 0.17
  gait:
    name: tripod             # WS-I: FRF, MLF, RRF support; WS-II: FLF, MRF, RLF support
    swing:                   # each leg's swing interval, phases of the gait cycle
      FRF: [0.5, 1.0]
      MLF: [0.5, 1.0]
      RRF: [0.5, 1.0]
      FLF: [0.0, 0.5]
      MRF: [0.0, 0.5]
      RLF: [0.0, 0.5]
    step_time_s: 1.25        # T_S: one walking stage
    lift_height_m: 0.10      # swing semi-ellipse height
    stability_margin_m: 0.05 # delta_S
    foothold_reference: neutral   # neutral (no drift) | start (eq. 14 literally)
    rate_hz: 1000.0          # 1 ms control cycle
