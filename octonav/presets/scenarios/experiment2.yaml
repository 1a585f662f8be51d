name: experiment2
description: >
  Paper §5, experiment 2 (Fig. 20-22): one obstacle "about 0.35 m in front of the robot".
  Read here as 0.35 m from the robot's front feet (0.65 m ahead of the body centre, half the
  1.3 m foot span) to the obstacle's edge: an obstacle of radius 0.2 m centred 1.2 m ahead,
  5 cm right of the robot's axis. Its edge is then 0.225 m from the front envelope circle,
  inside d_max: walking forward is penalised and the first cycle goes sideways (165 deg).
start: [0.0, 0.0]
yaw_deg: 90
target: [0.0, 5.0]
obstacles:
  - {x: 0.05, y: 1.2, r: 0.20}
perception: ideal
max_cycles: 60
