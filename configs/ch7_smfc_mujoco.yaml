# Section 7.2.2's SMFC (ch7_smfc.yaml: gains from Table 7.1's mass errors, designed on the URDF's
# arm) against a plant tarek did not write: MuJoCo stepping urdf/two_link_arm_geared.xml, the
# same arm driven through 100:1 geared motors with rotor inertia (armature 0.12 / 0.05 kg m^2)
# and joint damping (0.5 / 0.2 N m s/rad) that neither the URDF nor the controller's model has,
# motor torque limits (60 / 20 N m at the joints, MuJoCo's ctrlrange) and MuJoCo's own RK4.
# The pipeline is unchanged; the whole loop is one compiled call (docs/mujoco.md).
description: "Section 7.2.2's SMFC against MuJoCo: the geared two-link arm (unmodelled armature and damping, motor limits), 10 kHz"
extends: ch7_smfc.yaml
plant:
  engine: mujoco
  model: urdf/two_link_arm_geared.xml
  integrator: RK4
