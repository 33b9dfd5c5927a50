<?xml version="1.0"?>
<!--
  Experiment One arm (Jin et al. 2011, Section 6.1.1, Fig. 8): a 2-DOF SCARA-type arm.
  Horizontal plane: both joint axes along +z, so with gravity along -z (Pinocchio's default)
  gravity does not load the joints (G = 0).  q = 0 is the arm stretched along +x.
  Paper: l1 = 0.35 m, l2 = 0.29 m; m1 = 11.17 kg, m2 = 6.82 kg; centre of mass at 0.30 m and
  0.18 m from each link's joint axis; inertia about the joint axis I1 = 1.0, I2 = 0.224 kg m^2.
  Link 2: centroidal izz2 = I2 - m2 * 0.18^2 = 0.224 - 0.220968 = 3.032e-3 kg m^2, so its
  inertia about joint 2 is exactly the printed 0.224.
  Link 1: the printed values are inconsistent: m1 * 0.30^2 = 1.0053 > I1 = 1.0, which would
  need a negative centroidal inertia.  Chosen: centroidal izz1 = 1.0e-3 kg m^2, so link 1's
  inertia about joint 1 is 1.0053 + 0.001 = 1.0063 kg m^2, 0.6 % above the printed 1.0.
  ixx, iyy (both links) are plausible small values chosen to satisfy the triangle inequality
  (slender link along x: ixx small, iyy = izz); they do not enter the planar dynamics.
  Link 2 and the tool frame are in the plane of link 1 (no z offset: it would not change
  the dynamics).  Tool frame "tool": fixed at the end of link 2 (x = l2 = 0.29 m).
  Effort limits: motor stall torque times gear ratio: 2.39 N m * 100 = 239 N m (joint 1),
  0.92 N m * 80 = 73.6 N m (joint 2).
  Joint limits: the paper gives none; +-2.6 rad (about +-149 deg) for joint 1 and +-2.5 rad
  (about +-143 deg) for joint 2 are a choice.  Velocity limit 3.0 rad/s is a choice.
  For the next issue (not URDF fields; nothing here models them): each joint has a resolver of
  4096 counts/rev at the motor shaft; gear ratios 100:1 (harmonic drive, joint 1) and 80:1
  (joint 2); controller sampling 1 kHz.
-->
<robot name="scara">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.30 0 0" rpy="0 0 0"/>
      <mass value="11.17"/>
      <inertia ixx="2.0e-4" ixy="0" ixz="0" iyy="1.0e-3" iyz="0" izz="1.0e-3"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.18 0 0" rpy="0 0 0"/>
      <mass value="6.82"/>
      <inertia ixx="6.0e-4" ixy="0" ixz="0" iyy="3.032e-3" iyz="0" izz="3.032e-3"/>
    </inertial>
  </link>
  <link name="tool"/>
  <joint name="q1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="239" velocity="3.0"/>
  </joint>
  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="73.6" velocity="3.0"/>
  </joint>
  <joint name="tool_fixed" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.29 0 0" rpy="0 0 0"/>
  </joint>
</robot>
