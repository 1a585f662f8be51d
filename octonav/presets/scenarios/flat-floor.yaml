name: flat-floor
description: >
  A flat floor and nothing else: no wall, no obstacle. A LiDAR odometry test: there is nothing
  to register a scan against, so odometry must report failure (and the robot stop).
start: [0.0, 0.0]
yaw_deg: 0
target: [3.0, 0.0]
obstacles: []
perception: vlp16
max_cycles: 2
