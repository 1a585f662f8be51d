# A VLP-16 set-up of your own: the shipped `vlp16` preset with your mount.
# Keys given here override the preset's; nested sections merge (see `octonav dump-config --sensor`).
# Measure the mount first: `octonav calibrate SCAN --config vlp16 --out my-vlp16.yaml` on level
# floor writes the height, roll and pitch for you (x, y, yaw stay the preset's).
extends: vlp16
name: my-vlp16
mount:
  xyz: [0.10, 0.0, 0.95]   # base_link <- velodyne (m): measured on your robot
  rpy_deg: [0.0, 0.0, 0.0]
range: {min_m: 0.6, max_m: 30.0}   # past the robot's own body
