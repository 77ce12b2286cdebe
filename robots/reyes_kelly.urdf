<?xml version="1.0"?>
<!--
  CICESE 2-DOF direct-drive arm (Reyes & Kelly 1997), the arm of the seed paper (Section 5.1).

  Frame conventions (see docs/model.md):
  - The world frame is the paper's task frame: x horizontal, y UP, z out of the plane of motion.
    Gravity therefore points along -y: load this arm with gravity (0, -9.81, 0), as
    configs/reyes_kelly.yaml does. Pinocchio's default (-z) would leave it without gravity.
  - Both joints turn about +z. Angles are measured from the downward vertical, so q = (0, 0)
    hangs straight down (a kinematic singularity).
  - Link lengths l1 = l2 = 0.45 m; centres of mass at lc1 = 0.091 m, lc2 = 0.048 m.
  - Inertias are about each centre of mass; only izz acts in the plane. ixx and iyy are
    placeholders chosen to satisfy the triangle inequality; they never enter planar motion.
  - Viscous friction F = diag(2.288, 0.175) N m s/rad of Eq. (1) is stored as joint damping.
    Coulomb friction is NOT here: it is the plant's uncertainty (configs/reyes_kelly.yaml).
-->
<robot name="reyes_kelly">
  <link name="base"/>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150.0" velocity="10.0"/>
    <dynamics damping="2.288" friction="0.0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 -0.091 0" rpy="0 0 0"/>
      <mass value="23.902"/>
      <inertia ixx="1.266" ixy="0" ixz="0" iyy="0.010" iyz="0" izz="1.266"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 -0.45 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="15.0" velocity="10.0"/>
    <dynamics damping="0.175" friction="0.0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 -0.048 0" rpy="0 0 0"/>
      <mass value="3.880"/>
      <inertia ixx="0.093" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.093"/>
    </inertial>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="link2"/>
    <child link="ee"/>
    <origin xyz="0 -0.45 0" rpy="0 0 0"/>
  </joint>

  <link name="ee"/>
</robot>
