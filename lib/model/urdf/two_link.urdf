<?xml version="1.0"?>
<!--
  The paper's two-link manipulator (lib/model/two_link_manipulator.h, docs/model.md, paper Fig. 3
  and Table 1): point masses m1 = 1 kg and m2 = 0.5 kg at the link tips, l1 = 1 m, l2 = 2 m, both
  joints rotating about z in the x-y plane. At q = 0 both links point along +x, so theta1 is
  measured from the horizontal and theta2 relative to link 1; gravity acts along -y (the
  KdlManipulator default, g = 9.8 m/s^2). Point masses have no rotational inertia.
  The massless link "tip" marks the end of link 2 (the end effector of task-space constraints).
-->
<robot name="two_link">
  <link name="base_link"/>

  <joint name="theta1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="1 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="theta2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="2 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="2 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
