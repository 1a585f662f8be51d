name: doorway
description: >
  A hall crossed by a wall with a 2 m doorway (the robot is 0.9 m wide), pillars and crates on
  both sides of it: the perceived walls must hug their points so that the doorway stays open.
  Walk it with `octonav demo --scenario doorway --perception vlp16` (or kinect, or ideal).
start: [0.0, 0.0]
yaw_deg: 90
target: [0.0, 8.0]
obstacles:
  # the cross wall, x from -4.5 to -1 and from 1 to 4.5: the doorway spans x = -1 ... 1 at y = 4
  - {shape: wall, start: [-4.5, 4.0], end: [-1.0, 4.0], thickness: 0.15, height: 1.4}
  - {shape: wall, start: [1.0, 4.0], end: [4.5, 4.0], thickness: 0.15, height: 1.4}
  # the hall's side walls
  - {shape: wall, start: [-4.5, -1.0], end: [-4.5, 9.5], thickness: 0.15, height: 1.4}
  - {shape: wall, start: [4.5, -1.0], end: [4.5, 9.5], thickness: 0.15, height: 1.4}
  # pillars and crates before and after the doorway
  - {x: -1.6, y: 1.8, r: 0.2, height: 1.4}
  - {x: 2.2, y: 6.2, r: 0.25, height: 1.4}
  - {shape: box, x: 1.5, y: 1.6, yaw_deg: 20, size: [0.6, 0.6, 0.8]}
  - {shape: box, x: -1.8, y: 6.6, yaw_deg: 0, size: [0.8, 0.5, 0.7]}
perception: vlp16
max_cycles: 40
