<!--
  The section-9.4 planar two-link arm (urdf/two_link_planar.urdf: both joints about the
  vertical z axis, no gravity torque) with the geared motors of two_link_arm_geared.xml: the
  plant TAREK's filter has not been told about. The links' inertials are the URDF's
  (p1..p4 = 0.24, 0.06, 0.09, 0 kg m^2); the motors add armature 0.12 and 0.05 kg m^2
  (100:1 harmonic drives, rotors 1.2e-5 and 5e-6 kg m^2) and damping 0.5 and 0.2 N m s/rad.
  Armature a1 adds to M11 only and a2 to M22 only, so the plant is no longer one of the
  p1..p4 family (M22 = p2 + a2 but M12 = p2 + p3 cos q2): the filter can only approximate it.
  The motors' peak torques are 60 and 20 N m at the joints (ctrlrange x gear).
-->
<mujoco model="two_link_planar_geared">
  <compiler angle="radian"/>
  <option timestep="1e-4" integrator="RK4" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1">
      <joint name="joint1" type="hinge" axis="0 0 1" armature="0.12" damping="0.5"/>
      <inertial pos="0.1875 0 0" mass="1.5" diaginertia="0.001 0.018515625 0.018515625"/>
      <body name="link2" pos="0.375 0 0">
        <joint name="joint2" type="hinge" axis="0 0 1" armature="0.05" damping="0.2"/>
        <inertial pos="0.2 0 0" mass="1.2" diaginertia="0.001 0.012 0.012"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="joint1" gear="100" ctrllimited="true" ctrlrange="-0.6 0.6"/>
    <motor name="motor2" joint="joint2" gear="100" ctrllimited="true" ctrlrange="-0.2 0.2"/>
  </actuator>
</mujoco>
