name: pillar-yard
description: >
  A short walk (3.5 m) through a yard of pillars (r 0.2 m, 2 m high), two crates and three short
  walls: the closed loop through `octonav live` (`octonav simulate pillar-yard --live`). The
  walls and pillars on every side pin LiDAR odometry; one pillar stands near the line. Walls are
  short on purpose: each becomes a chain of 0.1 m circles, and live plans over all of them.
start: [0.0, 0.0]
yaw_deg: 0
target: [3.5, 0.0]
obstacles:
  - {x: -2.5, y: 0.6, r: 0.2, height: 2.0}
  - {x: -1.0, y: -1.8, r: 0.2, height: 2.0}
  - {x: 0.5, y: 1.8, r: 0.2, height: 2.0}
  - {x: 1.2, y: -1.9, r: 0.2, height: 2.0}
  - {x: 2.0, y: 1.0, r: 0.2, height: 2.0}
  - {x: 3.0, y: -1.7, r: 0.2, height: 2.0}
  - {x: 3.8, y: 1.9, r: 0.2, height: 2.0}
  - {x: 5.0, y: -0.8, r: 0.2, height: 2.0}
  - {x: 6.0, y: 1.2, r: 0.2, height: 2.0}
  - {shape: box, x: 7.0, y: -2.0, yaw_deg: 30, size: [0.8, 0.6, 1.0]}
  - {shape: wall, start: [-3.5, -1.5], end: [-3.5, 1.5], height: 2.0}
  - {shape: wall, start: [8.0, -1.0], end: [8.0, 2.0], height: 2.0}
  - {shape: wall, start: [1.0, 3.0], end: [4.0, 3.0], height: 2.0}
  - {shape: box, x: -2.0, y: -2.5, yaw_deg: -20, size: [0.6, 0.6, 0.8]}
perception: vlp16
max_cycles: 20
