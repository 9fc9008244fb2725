<?xml version="1.0"?>
<!--
  Two-link arm of section 9.4 of the dissertation, moving in a horizontal plane:
  both joints turn about the vertical z axis, so Pinocchio's default gravity
  (0, 0, -9.81) produces no joint torque. l1 = 0.375 m, l2 = 0.25 m.

  The inertial values are chosen so that the four base parameters of section 9.4
      p1 = m1 (c1^2 + o1^2) + I1 + m2 l1^2 = 1.5 * 0.1875^2 + 0.018515625 + 1.2 * 0.375^2 = 0.24
      p2 = m2 (c2^2 + o2^2) + I2           = 1.2 * 0.2^2 + 0.012                           = 0.06
      p3 = m2 l1 c2                        = 1.2 * 0.375 * 0.2                             = 0.09
      p4 = m2 l1 o2                        = 0                                             = 0
  are exactly theta = [0.24, 0.06, 0.09, 0] kg m^2 (c_i: centre of mass along
  the link, o_i: offset across it, I_i: inertia about the vertical axis through
  the centre of mass). Ixx and Iyy are physically plausible rod values; they do
  not enter the planar dynamics.
-->
<robot name="two_link_planar">
  <link name="base"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="50" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.1875 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.018515625" iyz="0" izz="0.018515625"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.375 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="50" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.012"/>
    </inertial>
  </link>
</robot>
