# A table in front of a UR5 (the `ur5` preset, base at the origin on a pedestal that is not
# modelled), a floor under it, 1-3 boxes between the start pose's tool point and each target,
# and targets on and above the table top. docs/scenes.md documents every key; lengths in metres.
name: table-boxes
description: UR5 reaching to a table top past 1-3 boxes
link_radius: 0.03        # m, every link's capsule
target_clearance: 0.01   # m, each target at least this far outside every primitive
static:
  - kind: halfspace      # the floor
    point: [0.0, 0.0, -0.80]
    normal: [0.0, 0.0, 1.0]
  - kind: box            # the table: top at z = 0, x -0.85..-0.35, y -0.45..0.45
    centre: [-0.60, 0.0, -0.40]
    size: [0.50, 0.90, 0.80]
bases:                             # the Panda's start tool points along its +x, the UR5's along -x: turn it to face the scene
  panda: {yaw_deg: 180}
target:
  regions:
    - centre: [-0.60, 0.0, 0.17]   # z 0.04..0.30: on the table (a link radius and 1 cm above it) and above
      size: [0.40, 0.70, 0.26]
random:
  - kind: box
    count: [1, 3]
    size_min: [0.04, 0.04, 0.04]   # full edge lengths, m
    size_max: [0.10, 0.10, 0.10]
    along: [0.3, 0.7]              # fraction of the start-tool -> target segment
    lateral: 0.05                  # m, perpendicular to the segment
    yaw_deg: [-45, 45]
