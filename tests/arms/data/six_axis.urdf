<?xml version="1.0"?>
<!-- Test fixture for neuroarm.arms.urdf: a 6-joint serial arm with a tilted, offset base (fixed joint
     from world), non-trivial rpy origins, axes that are not z, two parallel axes (j2, j3), two
     intersecting axes (j5, j6), a fixed joint inside the chain, a continuous joint, a tool frame
     and a camera branch (so the chain's end must be named: tip link tool0). Lengths in metres. -->
<robot name="six_axis">
  <link name="world"/>
  <link name="base_link"/>
  <link name="link1"/>
  <link name="link2"/>
  <link name="link3"/>
  <link name="camera_link"/>
  <link name="link4"/>
  <link name="pad"/>
  <link name="link5"/>
  <link name="link6"/>
  <link name="tool0"/>

  <joint name="world_to_base" type="fixed">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="0.1 -0.2 0.05" rpy="0.2 0.1 0.3"/>
  </joint>
  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="10" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.05 0 0.1" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.9" upper="1.9" effort="10" velocity="1"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.4 0.02 0.01" rpy="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.2" effort="10" velocity="1"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <parent link="link3"/><child link="camera_link"/>
    <origin xyz="0.1 0.05 0" rpy="0 0.5 0"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.35 0 0.03" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-3.0" upper="3.0" effort="5" velocity="2"/>
  </joint>
  <joint name="j4_pad" type="fixed">
    <parent link="link4"/><child link="pad"/>
    <origin xyz="0.02 0 0.05" rpy="0.1 0.2 0.3"/>
  </joint>
  <joint name="j5" type="continuous">
    <parent link="pad"/><child link="link5"/>
    <origin xyz="0 0.1 0" rpy="0 1.0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="j6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0.05 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="2.0" effort="5" velocity="2"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="link6"/><child link="tool0"/>
    <origin xyz="0.03 0 0.12" rpy="0.4 0 -0.5"/>
  </joint>
</robot>
