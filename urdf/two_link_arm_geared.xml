<!--
  The chapter-VII two-link arm (urdf/two_link_arm.urdf, Table 7.1's exact model) as MuJoCo
  would simulate a real one: each joint driven by a geared motor, with the rotor inertia and
  viscous friction the URDF and the controllers' models do not have.

  Link geometry and masses as in the URDF: point masses m1 = 3 kg and m2 = 2 kg at the far ends
  of massless links l1 = 0.375 m and l2 = 0.25 m, both joints about -y, vertical x-z plane,
  gravity (0, 0, -9.81). MuJoCo refuses a moving body of zero rotational inertia (mjMINVAL), so
  each point mass carries 1e-10 kg m^2 (a 3 kg sphere of 0.009 mm radius): at most 1e-9 of the
  mass matrix's smallest entry (M22 = m2 l2^2 = 0.125 kg m^2). With armature and damping set to
  0 this model's dynamics equal the URDF's (tests/test_two_engines.py).

  The motors (assumed, typical of a small geared arm): a brushless DC motor per joint through a
  100:1 harmonic drive.
  - Armature = rotor inertia x ratio^2: joint 1 a 100-150 W class motor, rotor 1.2e-5 kg m^2,
    gives 0.12 kg m^2 (10-15 % of M11 = 0.83-1.20 kg m^2 along the arm's motions); joint 2 a
    smaller motor, rotor 5e-6 kg m^2, gives 0.05 kg m^2 (40 % of M22 = 0.125 kg m^2: the
    rotor dominates a light distal link, as on real arms).
  - The ratio fits the torques: the chapter-VII runs need up to 34 N m on joint 1 and 8.5 N m
    on joint 2; 100:1 at ~70 % efficiency turns a 0.5 N m and a 0.12 N m continuous motor torque
    into 35 N m and 8.4 N m. The motors' peak torques (ctrlrange, motor side) are 0.6 and
    0.2 N m: 60 and 20 N m at the joints (the gear is MuJoCo's actuator gear).
  - Damping (joint-side viscous friction of motor bearings and harmonic drive): 0.5 and
    0.2 N m s/rad, the order of what identification finds on such drives (Coulomb friction is
    left out: the issue here is armature and damping).
  tarek's plant.armature and plant.damping override these numbers after loading (a sweep
  varies them).
-->
<mujoco model="two_link_arm_geared">
  <compiler angle="radian"/>
  <option timestep="1e-4" integrator="RK4" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1">
      <joint name="joint1" type="hinge" axis="0 -1 0" armature="0.12" damping="0.5"/>
      <inertial pos="0.375 0 0" mass="3" diaginertia="1e-10 1e-10 1e-10"/>
      <body name="link2" pos="0.375 0 0">
        <joint name="joint2" type="hinge" axis="0 -1 0" armature="0.05" damping="0.2"/>
        <inertial pos="0.25 0 0" mass="2" diaginertia="1e-10 1e-10 1e-10"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="joint1" gear="100" ctrllimited="true" ctrlrange="-0.6 0.6"/>
    <motor name="motor2" joint="joint2" gear="100" ctrllimited="true" ctrlrange="-0.2 0.2"/>
  </actuator>
</mujoco>
