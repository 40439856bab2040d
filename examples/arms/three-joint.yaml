# A 3-joint arm: a base yaw joint, then two pitch joints (upper arm 0.40 m, forearm 0.30 m) on a
# 0.25 m column, tool point 0.05 m beyond the forearm. Standard DH (docs/arms.md).
name: three-joint
angles: degrees
source: "docs/arms.md worked example"
joints:
  - {name: yaw,      d: 0.25, a: 0.0,  alpha: 90, lower: -150, upper: 150}
  - {name: shoulder, d: 0.0,  a: 0.40, alpha: 0,  lower: -10,  upper: 170}
  - {name: elbow,    d: 0.0,  a: 0.30, alpha: 0,  lower: -150, upper: 0}
start: [0, 45, -90]
tool: {frame: 3, offset: [0.05, 0.0, 0.0]}
