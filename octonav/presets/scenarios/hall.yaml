name: hall
description: >
  A 16 m x 7 m hall with walls 2.5 m high and two rows of pillars (r 0.25 m, 2.5 m apart);
  the robot walks 11 m down the middle. A LiDAR odometry test: the walls alone would leave the
  walking direction unconstrained (a corridor), the pillars and the end walls pin it.
start: [0.0, 0.0]
yaw_deg: 0
target: [11.0, 0.0]
obstacles:
  - {shape: wall, start: [-2.0, -3.5], end: [14.0, -3.5], height: 2.5}
  - {shape: wall, start: [-2.0, 3.5], end: [14.0, 3.5], height: 2.5}
  - {shape: wall, start: [-2.0, -3.5], end: [-2.0, 3.5], height: 2.5}
  - {shape: wall, start: [14.0, -3.5], end: [14.0, 3.5], height: 2.5}
  - {x: 0.5, y: 2.3, r: 0.25, height: 2.5}
  - {x: 3.0, y: 2.3, r: 0.25, height: 2.5}
  - {x: 5.5, y: 2.3, r: 0.25, height: 2.5}
  - {x: 8.0, y: 2.3, r: 0.25, height: 2.5}
  - {x: 10.5, y: 2.3, r: 0.25, height: 2.5}
  - {x: 13.0, y: 2.3, r: 0.25, height: 2.5}
  - {x: 1.75, y: -2.3, r: 0.25, height: 2.5}
  - {x: 4.25, y: -2.3, r: 0.25, height: 2.5}
  - {x: 6.75, y: -2.3, r: 0.25, height: 2.5}
  - {x: 9.25, y: -2.3, r: 0.25, height: 2.5}
  - {x: 11.75, y: -2.3, r: 0.25, height: 2.5}
perception: vlp16
max_cycles: 30
