<?xml version="1.0"?>
<!-- The 3-joint arm of three-joint.yaml as a URDF (docs/arms.md, worked example of neuroarm arms -import). -->
<robot name="three_joint">
  <link name="world"/>
  <link name="base"/>
  <link name="upper_arm"/>
  <link name="forearm"/>
  <link name="tool0"/>
  <joint name="yaw" type="revolute">
    <parent link="world"/><child link="base"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.618" upper="2.618" effort="10" velocity="1"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-0.1745" upper="2.967" effort="10" velocity="1"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.40 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.618" upper="0" effort="10" velocity="1"/>
  </joint>
  <joint name="tool" type="fixed">
    <parent link="forearm"/><child link="tool0"/>
    <origin xyz="0.35 0 0"/>
  </joint>
</robot>
