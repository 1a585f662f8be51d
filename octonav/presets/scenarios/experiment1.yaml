name: experiment1
description: >
  Paper §5, experiment 1 (Fig. 16-18): four obstacles between start and target, indoor.
  Obstacles are Table 1's detected circles; the recorded path is Table 2.
start: [0.0, 0.0]      # map x, y in metres
yaw_deg: 90            # robot heading in the map (the paper's robot faces +y)
target: [0.0, 8.0]
obstacles:             # circles in the map frame; vx, vy optional (m/s)
  - {x: 0.463, y: 1.338, r: 0.268}
  - {x: -1.027, y: 3.236, r: 0.198}
  - {x: 0.538, y: 4.769, r: 0.224}
  - {x: -1.012, y: 6.366, r: 0.202}
perception: kinect     # the paper's indoor sensor; `--perception ideal` = the planner sees the true circles
max_cycles: 100
reference_path:        # Table 2: the robot position after each of the 13 plan cycles
  - [-0.371, 0.371]
  - [-0.546, 1.023]
  - [-0.489, 1.749]
  - [-0.314, 2.401]
  - [-0.014, 2.920]
  - [-0.012, 3.669]
  - [-0.312, 4.189]
  - [-0.487, 4.841]
  - [-0.312, 5.493]
  - [-0.012, 6.013]
  - [-0.008, 6.761]
  - [-0.003, 7.509]
  - [0.002, 8.057]
