# Velodyne VLP-16 (16 rings, 360°x30°, ~29k points per 10 Hz scan) on top of Octopus-III.
# Mount height is an estimate for the ~1 m high robot.
name: vlp16
mount:
  xyz: [0.0, 0.0, 1.1]
  rpy_deg: [0.0, 0.0, 0.0]
  optical_frame: false
range: {min_m: 0.5, max_m: 30.0}
grid:
  resolution_m: 0.25
  x_range_m: [-20.0, 20.0]
  y_range_m: [-20.0, 20.0]
ground:
  distance_threshold_m: 0.12
  obstacle_cell_threshold_m: 0.05
  hypotheses: 64          # first batch; more follow until 99.9 % confident (cap 2048)
  confidence: 0.999
  max_hypotheses: 2048
  sample_points: 512
  max_tilt_deg: 5.0          # the ground: within 5° and 0.15 m of the mount's floor at the feet,
  max_height_m: 0.15         # else status no_ground (run `octonav calibrate` to measure the mount)
  search_tilt_deg: 30.0      # planes looked for up to 30° and 0.5 m off, so a wrong mount is seen
  expected_height_m: 0.0
  height_tolerance_m: 0.5
  min_inlier_fraction: 0.05
  refine_iterations: 2
  local_window_m: 2.0
  terrain_passes: 1
  max_slope_deg: 20.0
obstacles:
  min_height_m: 0.2
  max_height_m: 1.5
  min_points_per_cell: 2
  min_cluster_cells: 1
  connectivity: 8
circles:
  fit: taubin
  max_radius_m: 0.6
  margin_m: 0.0
  subcells: 4
