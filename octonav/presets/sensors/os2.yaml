# Ouster OS2 (32/64/128 beams, 22.5° vertical FOV, ~240 m; long range, sparse near the robot) on top of Octopus-III.
# The mount is an ESTIMATE (like vlp16's): the sensor frame of ouster-sdk's XYZLut (origin at
# the sensor's base, z up, x away from the connector) 1.1 m above the floor, level, connector
# facing backwards. Measure yours and run `octonav calibrate` before trusting the ground.
name: os2
mount:
  xyz: [0.0, 0.0, 1.1]
  rpy_deg: [0.0, 0.0, 0.0]
  optical_frame: false
range: {min_m: 1.0, max_m: 40.0}
grid:
  resolution_m: 0.3
  x_range_m: [-20.0, 20.0]
  y_range_m: [-20.0, 20.0]
ground:
  distance_threshold_m: 0.12
  obstacle_cell_threshold_m: 0.05
  hypotheses: 64
  sample_points: 512
  max_tilt_deg: 20.0
  expected_height_m: 0.0
  height_tolerance_m: 0.5
  min_inlier_fraction: 0.05
  refine_iterations: 2
  local_window_m: 3.0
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
