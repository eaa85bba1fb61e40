<?xml version="1.0"?>
<!--
  A three-link planar arm of the two-link arm's kind (our own design; no published arm): three
  uniform slender rods of linear density 3 kg/m, l = 0.8, 0.6, 0.4 m, so m = 2.4, 1.8, 1.2 kg,
  each with its centre of mass at mid-length and the slender-rod inertia m l^2 / 12 about its
  centre of mass (0.128, 0.054, 0.016 kg m^2) about the two axes across the rod (none about its
  own axis). All joints rotate about z in the x-y plane; at q = 0 every link points along +x, so
  q1 is measured from the horizontal and q2, q3 relative to the previous link; gravity acts
  along -y. The massless link "tip" marks the end of link 3 (the end effector).
-->
<robot name="three_link_planar">
  <link name="base_link"/>

  <joint name="q1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="2.4"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.128" iyz="0" izz="0.128"/>
    </inertial>
  </link>

  <joint name="q2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.054" iyz="0" izz="0.054"/>
    </inertial>
  </link>

  <joint name="q3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.016"/>
    </inertial>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
