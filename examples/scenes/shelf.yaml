# A shelf of boards (boxes) in front of a UR5 (the `ur5` preset), open towards the robot:
# two levels x two columns of compartments, each 0.38 m wide, 0.30 m high and 0.30 m deep,
# and targets inside the compartments. docs/scenes.md documents every key; lengths in metres.
name: shelf
description: UR5 reaching into the four compartments of a shelf
link_radius: 0.03
target_clearance: 0.01
static:
  - kind: halfspace                  # the floor, 4 cm below the base frame (its mounting plate)
    point: [0.0, 0.0, -0.04]
    normal: [0.0, 0.0, 1.0]
  - {kind: box, centre: [-0.86, 0.0, 0.33], size: [0.02, 0.82, 0.66]}   # back, x -0.87..-0.85
  - {kind: box, centre: [-0.70, 0.0, 0.01], size: [0.30, 0.82, 0.02]}   # bottom board, z 0..0.02
  - {kind: box, centre: [-0.70, 0.0, 0.33], size: [0.30, 0.82, 0.02]}   # middle board, z 0.32..0.34
  - {kind: box, centre: [-0.70, 0.0, 0.65], size: [0.30, 0.82, 0.02]}   # top board, z 0.64..0.66
  - {kind: box, centre: [-0.70, -0.40, 0.33], size: [0.30, 0.02, 0.66]} # right side (y < 0)
  - {kind: box, centre: [-0.70, 0.40, 0.33], size: [0.30, 0.02, 0.66]}  # left side
  - {kind: box, centre: [-0.70, 0.0, 0.33], size: [0.30, 0.02, 0.66]}   # divider at y = 0
bases:                             # the Panda's start tool points along its +x, the UR5's along -x: turn it to face the scene
  panda: {yaw_deg: 180}
target:
  regions:                           # in the compartments: 6-7 cm from every board, 0.05-0.18 m behind the front
    - {centre: [-0.665, -0.20, 0.17], size: [0.13, 0.24, 0.18]}
    - {centre: [-0.665, 0.20, 0.17], size: [0.13, 0.24, 0.18]}
    - {centre: [-0.665, -0.20, 0.49], size: [0.13, 0.24, 0.18]}
    - {centre: [-0.665, 0.20, 0.49], size: [0.13, 0.24, 0.18]}
