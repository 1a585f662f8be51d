# Ouster OS1 (32/64/128 beams, 45° vertical FOV, ~120 m; 512/1024/2048 columns at 10/20 Hz) on top of Octopus-III.
# The mount is an ESTIMATE (as vlp16's): the sensor frame of ouster-sdk's XYZLut (origin at the
# sensor's base, z up, x away from the connector) 1.1 m above the floor, level. Measure yours:
# `octonav calibrate REC --config os1 --out my-os1.yaml` on level floor.
# Everything not given here (ground limits, obstacles, circles) is vlp16's.
extends: vlp16
name: os1
mount:
  xyz: [0.0, 0.0, 1.1]
  rpy_deg: [0.0, 0.0, 0.0]
  optical_frame: false
range: {min_m: 0.5, max_m: 30.0}
grid:
  resolution_m: 0.25
ground:
  local_window_m: 2.0
