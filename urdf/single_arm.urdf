<?xml version="1.0"?>
<!--
  Simulation One arm (Jin et al. 2011, Section 5.1.1, Fig. 1).
  One revolute joint about the horizontal y axis; the link hangs along -z at theta = 0,
  so with gravity along -z (Pinocchio's default) the gravity torque is m g l sin(theta).
  Paper: m = 8.163 kg, l = 0.35 m, I = 1.0 kg m^2 about the joint.
  The mass sits at l on the link; its own (centroidal) inertia is chosen so that the
  inertia about the joint is exactly I: I_c = I - m l^2 = 1.0 - 8.163 * 0.35^2 = 3.25e-5 kg m^2.
  Friction and the spring are not in this file: the scenario's friction and disturbance
  layers add them.  The paper gives no torque limit: effort is a placeholder the scenarios
  do not use (they set actuator.torque_limit = "none").
-->
<robot name="single_arm">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <origin xyz="0 0 -0.35" rpy="0 0 0"/>
      <mass value="8.163"/>
      <inertia ixx="3.25e-5" ixy="0" ixz="0" iyy="3.25e-5" iyz="0" izz="3.25e-5"/>
    </inertial>
  </link>
  <joint name="theta" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="20"/>
  </joint>
</robot>
