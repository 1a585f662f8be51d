name: experiment4
description: >
  Paper §5, experiment 4 (Fig. 27-29): outdoors, three rods in a row on the line to the
  target; the robot shuttles through them (about 6 m in 30 s in the paper).
start: [0.0, 0.0]
yaw_deg: 90
target: [0.0, 6.0]
obstacles:
  - {x: 0.0, y: 1.5, r: 0.06, height: 1.5}
  - {x: 0.0, y: 3.0, r: 0.06, height: 1.5}
  - {x: 0.0, y: 4.5, r: 0.06, height: 1.5}
perception: vlp16
max_cycles: 60
