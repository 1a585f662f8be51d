# Velodyne HDL-64E on the KITTI car, 1.73 m above the road. base_link is on the ground straight
# below the sensor (z = +1.73 m, nothing else), so circle x, y equal the LiDAR frame's x, y.
name: kitti-hdl64
mount:
  xyz: [0.0, 0.0, 1.73]
  rpy_deg: [0.0, 0.0, 0.0]
  optical_frame: false
range: {min_m: 2.5, max_m: 80.0}
grid:
  resolution_m: 0.5
  x_range_m: [-50.0, 50.0]
  y_range_m: [-50.0, 50.0]
ground:
  distance_threshold_m: 0.06
  obstacle_cell_threshold_m: 0.03
  hypotheses: 192          # first batch; more follow until 99.9 % confident (cap 2048)
  confidence: 0.999
  max_hypotheses: 2048
  sample_points: 1024
  max_tilt_deg: 5.0          # the ground: within 5° and 0.15 m of the mount's floor at the feet,
  max_height_m: 0.15         # else status no_ground (run `octonav calibrate` to measure the mount)
  search_tilt_deg: 30.0      # planes looked for up to 30° and 0.5 m off, so a wrong mount is seen
  expected_height_m: 0.0
  height_tolerance_m: 0.5
  min_inlier_fraction: 0.05
  refine_iterations: 2
  local_window_m: 2.0
  max_slope_deg: 15.0
  follow_cell_minimum: true
  local_planes: true
  fit_band_m: 0.13
obstacles:
  min_height_m: 0.25
  max_height_m: 2.5
  min_points_per_cell: 2
  min_cluster_cells: 2
  connectivity: 8
circles:
  fit: taubin
  max_radius_m: 1.0
  margin_m: 0.0
  subcells: 4
