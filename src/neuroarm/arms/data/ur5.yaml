# Universal Robots UR5 (CB3), standard DH (Spong convention, as src/neuroarm/arms/spec.py).
# DH table: Universal Robots, "DH parameters for calculations of kinematics and dynamics"
# (universal-robots.com support article, UR5 column); the same table is the Robotics Toolbox's
# UR5 model. At q = 0 the flange is at (-(a2 + a3), -(d4 + d6), d1 - d5)
# = (-0.81725, -0.19145, -0.005491) m: the arm stretched along -x, wrist offsets along -y.
# Joint limits: UR specifies +-360 deg for every joint; we use +-180 deg, which still reaches
# every joint angle once: +-360 covers each angle twice, so random poses, the IK's nearest-solution
# choice and the joint inputs of a controller would see two copies of every configuration.
# Start pose (key start): a bent "ready" pose (0, -90, 90, -90, -90, 0) deg: upper arm vertical, forearm
# horizontal, flange pointing down, well inside the workspace.
# Tool point at the flange (frame 6 origin, offset 0).
name: ur5
angles: degrees
source: "Universal Robots, DH parameters for calculations of kinematics and dynamics (UR5); joint limits +-180 deg (UR: +-360 deg), start pose (0, -90, 90, -90, -90, 0) deg"
joints:
  - {name: shoulder_pan,  d: 0.089159, a: 0.0,      alpha: 90,  lower: -180, upper: 180}
  - {name: shoulder_lift, d: 0.0,      a: -0.425,   alpha: 0,   lower: -180, upper: 180}
  - {name: elbow,         d: 0.0,      a: -0.39225, alpha: 0,   lower: -180, upper: 180}
  - {name: wrist1,        d: 0.10915,  a: 0.0,      alpha: 90,  lower: -180, upper: 180}
  - {name: wrist2,        d: 0.09465,  a: 0.0,      alpha: -90, lower: -180, upper: 180}
  - {name: wrist3,        d: 0.0823,   a: 0.0,      alpha: 0,   lower: -180, upper: 180}
start: [0, -90, 90, -90, -90, 0]  # degrees, one per joint
tool: {frame: 6, offset: [0.0, 0.0, 0.0]}
