<?xml version="1.0"?>
<!--
  Simulation Two arm (Jin et al. 2011, Section 5.2.1, Fig. 6).
  Two revolute joints in the vertical x-z plane, point masses at the link ends:
  m1 = m2 = 1.0 kg, l1 = l2 = 1.0 m.  Both joint axes point along -y, so a positive joint
  angle lifts the link; q = 0 is horizontal along +x.  With gravity along -z (Pinocchio's
  default) the model's dynamics are the paper's closed form:
    G = [m2 l2 g c12 + (m1 + m2) l1 g c1,  m2 l2 g c12].
  Point masses: zero centroidal inertia.  Friction and the sin(4 pi t) disturbance are added by
  the scenario's friction and disturbance layers.  The paper gives no torque limit: effort is a
  placeholder the scenarios do not use (they set actuator.torque_limit = "none").
-->
<robot name="planar_2dof">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="1.0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="1.0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="q1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="20"/>
  </joint>
  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="20"/>
  </joint>
</robot>
