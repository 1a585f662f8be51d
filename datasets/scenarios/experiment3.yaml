name: experiment3
description: >
  Paper §5, experiment 3 (Fig. 24-26): the way is clear at first, then a chair (r 0.3 m)
  moves at 0.15 m/s from the right toward the robot's path and crosses it.
start: [0.0, 0.0]
yaw_deg: 90
target: [0.0, 8.0]
obstacles:
  - {x: 1.6, y: 3.2, r: 0.30, vx: -0.15, vy: 0.0, height: 0.9}
perception: kinect
max_cycles: 60
