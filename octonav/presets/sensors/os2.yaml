# Ouster OS2 (32/64/128 beams, 22.5° vertical FOV, ~240 m; long range, sparse near the robot) on top of Octopus-III.
# The mount is an ESTIMATE (as vlp16's): the sensor frame of ouster-sdk's XYZLut (origin at the
# sensor's base, z up, x away from the connector) 1.1 m above the floor, level. Measure yours:
# `octonav calibrate REC --config os2 --out my-os2.yaml` on level floor.
# Everything not given here (ground limits, obstacles, circles) is vlp16's.
extends: vlp16
name: os2
mount:
  xyz: [0.0, 0.0, 1.1]
  rpy_deg: [0.0, 0.0, 0.0]
  optical_frame: false
range: {min_m: 1.0, max_m: 40.0}
grid:
  resolution_m: 0.3
ground:
  local_window_m: 3.0
