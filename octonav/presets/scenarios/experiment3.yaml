name: experiment3
description: >
  Paper §5, experiment 3 (Fig. 24-26): a chair (r 0.3 m), 3.6 m ahead and 1 m to the right,
  moves at 0.15 m/s to the left, across the robot's path. It starts inside the Kinect's view
  (whole: 1.1-3.3 m out, within 26.5 deg of the axis), so its track gets a velocity before it
  comes close; the planner predicts it over each cycle's look-ahead.
start: [0.0, 0.0]
yaw_deg: 90
target: [0.0, 8.0]
obstacles:
  - {x: 1.0, y: 3.6, r: 0.30, vx: -0.15, vy: 0.0, height: 0.9}
perception: kinect
max_cycles: 60
