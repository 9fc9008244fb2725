<?xml version="1.0"?>
<!--
  Two-link arm of chapters II and VII of the dissertation (Table 7.1, exact model).

  Point masses m1 = 3 kg and m2 = 2 kg sit at the far ends of massless links
  l1 = 0.375 m and l2 = 0.25 m. Both revolute joints turn about -y, so the arm
  moves in the vertical x-z plane under Pinocchio's default gravity (0, 0, -9.81):
  at q = 0 both links lie along +x (horizontal) and positive q1 lifts link 1,
  giving the potential energy m1 g l1 sin(q1) of eq. (2.6). q2 is measured
  relative to link 1.

  The rotational inertias are exactly zero: Pinocchio handles point masses
  (the mass matrix stays positive definite because the joints are offset from
  the masses), so no artificial inertia alters M.
-->
<robot name="two_link_arm">
  <link name="base"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="200" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.375 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.375 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="200" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
</robot>
