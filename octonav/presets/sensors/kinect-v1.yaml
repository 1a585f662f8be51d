# Kinect V1 (640x480 depth, 57°x43° FOV, valid 0.8-4.0 m) on Octopus-III's front, looking ahead
# and 20° down. Mount pose is an estimate for the ~1 m high robot: measure yours and set it here.
name: kinect-v1
mount:
  xyz: [0.35, 0.0, 1.0]       # m, sensor origin in base_link (base_link on the ground)
  rpy_deg: [0.0, 20.0, 0.0]   # pitch +20° = looking down (REP-103)
  optical_frame: true         # depth pixels / organized clouds use x right, y down, z forward
range: {min_m: 0.8, max_m: 4.0}
depth: {depth_scale: 1000.0, stride: 2}  # uint16 mm (TUM PNG: 5000); grid from every stride-th pixel
grid:
  resolution_m: 0.05
  x_range_m: [0.0, 5.0]
  y_range_m: [-3.0, 3.0]
ground:
  distance_threshold_m: 0.04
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
  local_window_m: 0.0
  max_slope_deg: 20.0
obstacles:
  min_height_m: 0.08
  max_height_m: 1.5
  min_points_per_cell: 5
  min_cluster_cells: 4
  connectivity: 8
circles:
  fit: taubin
  max_radius_m: 0.5
  margin_m: 0.0
  subcells: 1
