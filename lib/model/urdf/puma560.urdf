<?xml version="1.0"?>
<!--
  Unimation PUMA 560, rigid-body part of the model in Peter Corke's Robotics Toolbox
  (roboticstoolbox-python, src/roboticstoolbox/models/DH/Puma560.py, class DH.Puma560, commit
  a9ed8d45): kinematics in standard Denavit-Hartenberg form, link masses, centres of mass and
  inertia tensors from

    B. Armstrong, O. Khatib and J. Burdick, "The explicit dynamic model and inertial parameters
    of the PUMA 560 arm", Proc. IEEE Int. Conf. Robotics and Automation (ICRA), San Francisco,
    1986, vol. 3, pp. 510-518,

  as the toolbox converts them to standard DH frames (its file history: y and z swapped for
  links 3-5, which Armstrong et al. give in modified DH frames; D3 = 150.05 mm and the centres of
  mass of links 2 and 3 corrected after P. Corke and B. Armstrong-Helouvry, "A search for
  consensus among model parameters reported for the PUMA 560 robot", Proc. IEEE ICRA, San Diego,
  1994, pp. 1608-1613). Motor (armature) inertias, gear ratios and friction are left out. Link 1 has no mass (Armstrong et al. found none; it does not enter the dynamics) but
  its inertia about the joint 1 axis, 0.35 kg m^2. The base is the toolbox's: the shoulder axis
  26.45 in = 0.67183 m above the mounting surface. Gravity acts along -z (9.81 m/s^2).

  DH table (standard: F_i = F_{i-1} Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)):
     i   d_i [m]   a_i [m]   alpha_i   m_i [kg]  r_i (CoM in F_i) [m]     I_i (about CoM, F_i axes) [kg m^2]
     1   0.67183   0          pi/2      0        0, 0, 0                   0, 0.35, 0
     2   0         0.4318     0        17.4      -0.3638, 0.006, 0.2275    0.13, 0.524, 0.539
     3   0.15005   0.0203    -pi/2      4.8      -0.0203, -0.0141, 0.070   0.066, 0.086, 0.0125
     4   0.4318    0          pi/2      0.82      0, 0.019, 0              1.8e-3, 1.3e-3, 1.8e-3
     5   0         0         -pi/2      0.34      0, 0, 0                  0.3e-3, 0.4e-3, 0.3e-3
     6   0         0          0         0.09      0, 0, 0.032              0.15e-3, 0.15e-3, 0.04e-3
  (every product of inertia is zero).

  Conversion to URDF. A URDF joint rotates the child link's frame about an axis through the
  child's origin, so the frame of URDF link i is L_i = F_{i-1} Rz(q_i), and the constant rest of
  DH row i, T_i = Tz(d_i) Tx(a_i) Rx(alpha_i) = Trans(a_i, 0, d_i) Rx(alpha_i), becomes the
  origin of joint i+1 (xyz = a_i 0 d_i, rpy = alpha_i 0 0). Link i's inertial data, given in F_i
  = L_i T_i, are written in L_i: the centre of mass at (a_i, 0, d_i) + Rx(alpha_i) r_i and the
  inertia tensor unchanged in axes rotated by rpy = alpha_i 0 0. Since T_6 is the identity, the
  frame of link6 is the toolbox's end-effector frame F_6 (no tool transform).

  The joints are "continuous": the dynamics does not use joint limits, and URDF's revolute
  joints would require effort and velocity limits that the sources do not give. The toolbox's
  angle limits are +-160, +-110, +-135, +-266, +-100, +-266 degrees.
-->
<robot name="puma560">
  <link name="base_link"/>

  <joint name="joint1" type="continuous">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link1">
    <inertial>
      <!-- r_1 = 0; T_1 = Trans(0, 0, 0.67183) Rx(pi/2) -->
      <origin xyz="0 0 0.67183" rpy="1.5707963267948966 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.35" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="joint2" type="continuous">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.67183" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link2">
    <inertial>
      <!-- (0.4318, 0, 0) + (-0.3638, 0.006, 0.2275) -->
      <origin xyz="0.068 0.006 0.2275" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" ixy="0" ixz="0" iyy="0.524" iyz="0" izz="0.539"/>
    </inertial>
  </link>

  <joint name="joint3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link3">
    <inertial>
      <!-- (0.0203, 0, 0.15005) + Rx(-pi/2) (-0.0203, -0.0141, 0.070) = (0, 0.070, 0.16415) -->
      <origin xyz="0 0.07 0.16415" rpy="-1.5707963267948966 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" ixy="0" ixz="0" iyy="0.086" iyz="0" izz="0.0125"/>
    </inertial>
  </link>

  <joint name="joint4" type="continuous">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link4">
    <inertial>
      <!-- (0, 0, 0.4318) + Rx(pi/2) (0, 0.019, 0) = (0, 0, 0.4508) -->
      <origin xyz="0 0 0.4508" rpy="1.5707963267948966 0 0"/>
      <mass value="0.82"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0013" iyz="0" izz="0.0018"/>
    </inertial>
  </link>

  <joint name="joint5" type="continuous">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.4318" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link5">
    <inertial>
      <!-- r_5 = 0; T_5 = Rx(-pi/2) -->
      <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
      <mass value="0.34"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/>
    </inertial>
  </link>

  <joint name="joint6" type="continuous">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="link6">
    <inertial>
      <!-- T_6 = identity: r_6 = (0, 0, 0.032) -->
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.00015" ixy="0" ixz="0" iyy="0.00015" iyz="0" izz="0.00004"/>
    </inertial>
  </link>
</robot>
